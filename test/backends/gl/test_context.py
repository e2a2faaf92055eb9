"""The GL context (backends/gl/context.py): without EGL it says which packages to install."""

import pytest

from pixelsand_ros.backends.gl import context as gl_context


def test_no_gl_gives_install_hint(monkeypatch):
    def fail(**_):
        raise Exception("eglGetDisplay failed")
    monkeypatch.setattr(gl_context.moderngl, "create_standalone_context", fail)
    with pytest.raises(gl_context.GLUnavailableError, match="libegl1 libgl1-mesa-dri"):
        gl_context.create_context()
