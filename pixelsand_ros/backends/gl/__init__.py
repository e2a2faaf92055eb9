"""The OpenGL backend: :class:`GLBackend`, and the process's shared EGL
context (:func:`shared_context`) with its limits."""

from .backend import GLBackend, max_texture_size, release_shared_context, shared_context
from .context import GLUnavailableError

__all__ = ["GLBackend", "GLUnavailableError", "max_texture_size", "release_shared_context", "shared_context"]
