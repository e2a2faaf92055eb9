"""A headless OpenGL 4.3+ context through EGL, or a clear error."""

from __future__ import annotations

import moderngl

REQUIRED_GL = 430  # compute shaders and image load/store

INSTALL_HINT = ("Install an EGL driver with OpenGL 4.3: on Debian/Ubuntu "
                "`apt-get install libegl1 libgl1-mesa-dri` (Mesa llvmpipe works "
                "without a GPU).")


class GLUnavailableError(RuntimeError):
    """No usable OpenGL context could be created."""


def create_context() -> moderngl.Context:
    """Create a standalone EGL context with compute shaders.

    Raises
    ------
    GLUnavailableError
        With the reason and what to install.
    """
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=REQUIRED_GL)
    except Exception as exc:  # noqa: BLE001 - glcontext raises bare Exceptions
        raise GLUnavailableError(f"cannot create an OpenGL {REQUIRED_GL // 100}.{REQUIRED_GL % 100 // 10} "
                                 f"context through EGL ({exc}). {INSTALL_HINT}") from None
    if ctx.version_code < REQUIRED_GL:
        version = ctx.version_code
        ctx.release()
        raise GLUnavailableError(f"OpenGL {version} is too old, {REQUIRED_GL} is needed. {INSTALL_HINT}")
    return ctx
