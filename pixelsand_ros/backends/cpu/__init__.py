"""The compiled CPU backend (numba): :class:`CompiledBackend`, the cores it
runs on and what a cell-step of it moves through memory."""

from .backend import BYTES_PER_CELL_STEP, CompiledBackend, available_threads

__all__ = ["BYTES_PER_CELL_STEP", "CompiledBackend", "available_threads"]
