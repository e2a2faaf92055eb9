"""The compiled CPU backend (numba): :class:`CompiledBackend`, the cores it
runs on and what a cell-step of it moves through memory."""

import os

# numba's OpenMP workers (libgomp) otherwise spin for a while after each parallel loop, and a step
# runs many: that took about 0.45 of a core from the processes beside the node (a subscriber, the
# DDS threads) on a 2-core machine, for no faster step (docs/PERFORMANCE.md). Asleep they cost
# nothing. libgomp reads this when numba first starts its threads, after this import; a value the
# user set stands.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from .backend import BYTES_PER_CELL_STEP, CompiledBackend, available_threads

__all__ = ["BYTES_PER_CELL_STEP", "CompiledBackend", "available_threads"]
