"""Which backend runs a simulation: the one named, or for ``auto`` the one
that is fastest here, and why."""

from __future__ import annotations

import functools
from dataclasses import dataclass

from .. import compiled
from . import memory
from ..config import SimConfig
from ..validate import MAX_SIDE
from .gl.context import GLUnavailableError
from .interface import Backend

#: GL renderers that run on the CPU (Mesa's): the compiled CPU backend is faster than them
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast")


@dataclass(frozen=True)
class Choice:
    """A backend's name and why it was picked."""

    name: str
    reason: str


@functools.lru_cache(maxsize=None)
def automatic() -> Choice:
    """GL where the renderer is a hardware one; the compiled CPU backend where
    it is software or no GL context can be made (the numpy reference if numba
    is missing too). Decided once a process: it makes a GL context to read the
    renderer, and gives it back when GL is not chosen (llvmpipe keeps threads)."""
    from .gl import release_shared_context, shared_context
    try:
        renderer = str(shared_context().info["GL_RENDERER"])
    except GLUnavailableError as exc:
        gl_reason = f"no OpenGL context ({str(exc).split(' (')[0]})"
        renderer = None
    else:
        if not any(name in renderer.lower() for name in SOFTWARE_RENDERERS):
            return Choice("gl", f"auto: GL renderer '{renderer}' is hardware")
        release_shared_context()
        gl_reason = f"GL renderer '{renderer}' is software"
    if compiled.numba is None:
        if renderer is not None:
            return Choice("gl", f"auto: {gl_reason}, but numba is not installed for the CPU backend")
        return Choice("numpy", f"auto: {gl_reason} and numba is not installed: the numpy reference")
    return Choice("cpu", f"auto: {gl_reason}: the compiled CPU backend")


def choose(cfg: SimConfig) -> Choice:
    """The backend a configuration runs on."""
    if cfg.backend == "auto":
        return automatic()
    return Choice(cfg.backend, "named in the configuration")


def fallback(cfg: SimConfig) -> Choice:
    """The backend that runs while the CPU step compiles: GL where a context can be made for this
    canvas, else the numpy reference (both are ready at once)."""
    from .gl import max_texture_size
    try:
        fits = max(cfg.width, cfg.height) <= min(MAX_SIDE, max_texture_size())
    except GLUnavailableError:
        fits = False
    return Choice("gl" if fits else "numpy", "ready at once")


def compiled_ready(cfg: SimConfig) -> bool:
    """Whether the compiled CPU step for ``cfg``'s configuration is cached already (no compiling)."""
    from .cpu.warm import ready
    return ready(cfg)


def compile_in_background(cfg: SimConfig, in_child: bool = True):
    """The CPU backend for ``cfg``, compiled while something else runs (``cpu.warm.Compilation``);
    ``in_child`` False: cached already, only loaded on a thread."""
    from .cpu.warm import Compilation
    return Compilation(cfg, in_child)


def make(cfg: SimConfig, choice: Choice) -> Backend:
    """The backend object (ValueError if the canvas is larger than it takes)."""
    if choice.name == "numpy":
        from .reference import NumpyBackend
        return NumpyBackend(cfg)
    if choice.name == "cpu":
        from .cpu import CompiledBackend
        return CompiledBackend(cfg, cfg.threads)
    from .gl import GLBackend, max_texture_size
    limit = min(MAX_SIDE, max_texture_size())
    if cfg.width > limit or cfg.height > limit:
        raise ValueError(f"width and height must be at most {limit} (GL_MAX_TEXTURE_SIZE of this "
                         f"context), got {cfg.width}x{cfg.height}")
    return GLBackend(cfg)


def check_memory(cfg: SimConfig, held: list[Choice]) -> None:
    """ValueError, before anything is allocated, unless the backends ``held`` at once (with the
    state handed over between two of them) fit in memory (:func:`memory.check`)."""
    if cfg.max_memory == 0 and cfg.width * cfg.height <= memory.PROBE_SIDE ** 2:
        return    # (a canvas this small takes a few tens of megabytes)
    needs = {choice.name: memory.estimate(cfg, lambda small, choice=choice: make(small, choice)) for choice in held}
    if len(held) > 1:
        needs["hand-over"] = memory.estimate(cfg, lambda small: make(small, Choice("numpy", "")))
    memory.check(cfg, needs)
