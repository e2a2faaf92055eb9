"""What auto takes (backends/choice.py): GL on a hardware renderer, the CPU backend on a software
one or without GL, with the renderer named."""

import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

from pixelsand_ros import backends  # noqa: E402
from pixelsand_ros.config import SimConfig  # noqa: E402
from pixelsand_ros.simulation import GLUnavailableError  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402


class _Context:
    def __init__(self, renderer: str):
        self.info = {"GL_RENDERER": renderer}


@pytest.mark.parametrize("renderer,name", [("llvmpipe (LLVM 15.0.6, 256 bits)", "cpu"), ("softpipe", "cpu"),
                                           ("NVIDIA H100 PCIe/PCIe/SSE2", "gl"),
                                           ("AMD Radeon RX 7900 (radeonsi, navi31)", "gl")])
def test_auto_takes_gl_on_hardware_and_the_cpu_backend_on_software(monkeypatch, renderer, name):
    from pixelsand_ros.backends import gl as gl_backend
    monkeypatch.setattr(gl_backend, "shared_context", lambda: _Context(renderer))
    monkeypatch.setattr(gl_backend, "release_shared_context", lambda: None)
    backends.automatic.cache_clear()
    try:
        choice = backends.automatic()
        assert choice.name == name and renderer in choice.reason
        assert ("software" if name == "cpu" else "hardware") in choice.reason
    finally:
        backends.automatic.cache_clear()


def test_auto_without_gl_takes_the_cpu_backend(monkeypatch):
    from pixelsand_ros.backends import gl as gl_backend

    def no_context():
        raise GLUnavailableError("cannot create an OpenGL 4.3 context through EGL (no display). Install ...")
    monkeypatch.setattr(gl_backend, "shared_context", no_context)
    backends.automatic.cache_clear()
    try:
        choice = backends.automatic()
        assert choice.name == "cpu" and "no OpenGL context" in choice.reason
    finally:
        backends.automatic.cache_clear()


def test_auto_here_names_the_renderer():
    with Simulation(SimConfig(width=16, height=12)) as sim:
        assert sim.config.backend == "auto"
        assert sim.backend_name in ("gl", "cpu") and sim.backend_reason.startswith("auto: ")
        assert "GL renderer" in sim.backend_reason or "no OpenGL context" in sim.backend_reason
