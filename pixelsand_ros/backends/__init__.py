"""The backends behind one interface (:class:`Backend`): OpenGL compute
(``gl``), the step compiled for the CPU (``cpu``) and the numpy reference
(``reference``), what the two array backends share (``canvas``) and what may
be left out of a step (``settling``); :func:`choose` and :func:`make` pick
and build one, once :func:`check_memory` has found room for it. A backend's
module is imported only when it is made, so the library runs without
moderngl's EGL or numba where those are missing."""

from .choice import Choice, automatic, check_memory, choose, compile_in_background, compiled_ready, fallback, make
from .interface import Backend, Explosion, State, StepBatch, StepParams

__all__ = ["Backend", "Choice", "Explosion", "State", "StepBatch", "StepParams", "automatic", "check_memory", "choose",
           "compile_in_background", "compiled_ready", "fallback", "make"]
