"""The compiled CPU backend: the reference's step, compiled with numba and
run on the cores it is given (cpu_kernels.py has the rules).

The state lives in the same arrays as the reference's (ArrayCanvas), so
loading, edits and read-backs are the reference's own; the step writes the
new state into a second set of arrays and swaps.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .config import SimConfig
from .forces import FAMILIES
from .model import SPEED_CODE_MAX, clamp_target, rest_speed2, step_dt
from .numpy_backend import ArrayCanvas
from .step_params import StepParams

#: numba's threading layer: workqueue's workers sleep between parallel regions (OpenMP's spin,
#: taking the CPU from llvmpipe's and rclpy's threads). Must be set before the first parallel call.
THREADING_LAYER = "workqueue"
os.environ.setdefault("NUMBA_THREADING_LAYER", THREADING_LAYER)

import numba  # noqa: E402  (after the threading layer is chosen)

from . import cpu_kernels as K  # noqa: E402


def available_threads() -> int:
    """Cores this process may run on (its affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:    # not Linux
        return os.cpu_count() or 1


class CompiledBackend(ArrayCanvas):
    """State as numpy arrays; each step three compiled passes over them.

    Parameters
    ----------
    cfg
        The configuration; its precision, sliding, rest rule and force
        families pick the compiled variant.
    threads
        Worker threads (0: every core this process may use).
    """

    name = "cpu"

    def __init__(self, cfg: SimConfig, threads: int = 0):
        super().__init__(cfg, intent_dtype=np.uint8)
        h, w = cfg.height, cfg.width
        self.threads = min(threads or available_threads(), numba.config.NUMBA_NUM_THREADS)
        self.codes = cfg.precision == "rgba8"
        used = {family.name for family, _ in self.families}
        self.kernels = K.step_kernels(self.codes, cfg.sliding, cfg.resting,
                                      *(family.name in used for family in FAMILIES))
        self.zero = self.vel.dtype.type(0)
        ms = cfg.max_speed
        f32 = np.float32(ms)
        #: max_speed, max², clamp target, step length, rest speed², px/s → codes
        self.k = np.array([f32, f32 * f32, clamp_target(ms), step_dt(ms), rest_speed2(ms),
                           np.float32(SPEED_CODE_MAX / ms)], np.float32)
        self.field_stack = (np.stack(self.fields) if self.fields else np.zeros((0, 1, 1, 4), np.float32))
        # scratch of a step: forces' speed, move and intent; gathered speed; the new state
        self.v1, self.m1, self.nv = (self.arith.empty_state(h, w) for _ in range(3))
        self.color_out = np.zeros_like(self.color)
        self.vel_out, self.move_out = self.arith.empty_state(h, w), self.arith.empty_state(h, w)
        self.rest_out, self.filled_out = np.zeros((h, w), bool), np.zeros((h, w), bool)
        self.gone_rows = np.zeros(h, np.int64)
        self._packs = {family.name: family.pack((), self.codes) for family in FAMILIES}

    def memory_bytes(self) -> int:
        return super().memory_bytes() + sum(a.nbytes for a in (
            self.v1, self.m1, self.nv, self.color_out, self.vel_out, self.move_out, self.rest_out,
            self.filled_out, self.prev_filled, self.prev_rest, self.field_stack))

    def run(self, steps: list[StepParams]) -> None:
        numba.set_num_threads(self.threads)    # per calling thread in numba
        for p in steps:
            self.step(p)

    def step(self, p: StepParams) -> None:
        for e in p.explosions:
            self._explode(e)
        packs = dict(self._packs)
        for family, _ in self.families:
            packs[family.name] = family.pack(p.forces[family.name], self.codes)
        forces_pass, gather_pass, move_pass = self.kernels
        g = np.asarray(p.gravity, self.vel.dtype)
        ratio_bounce = np.array((p.transfer_ratio, p.bounce), np.float32)
        forces_pass(self.color, self.vel, self.move, self.prev_filled, self.prev_rest, self.k, g,
                    np.array(p.borders, np.int64), ratio_bounce, p.salt,
                    *packs["color_sort"], *packs["accelerate"], self.field_stack, *packs["field"], *packs["pin"],
                    self.zero, self.v1, self.m1, self.intent, self.rest_out, self.filled_out)
        gather_pass(self.color, self.v1, self.intent, self.k, ratio_bounce, p.scan_order, self.zero,
                    self.nv, self.delete)
        move_pass(self.color, self.nv, self.m1, self.intent, self.delete, self.zero,
                  self.color_out, self.vel_out, self.move_out, self.gone_rows)
        self.gone += int(self.gone_rows.sum())
        self.color, self.color_out = self.color_out, self.color
        self.vel, self.vel_out = self.vel_out, self.vel
        self.move, self.move_out = self.move_out, self.move
        self.prev_filled, self.filled_out = self.filled_out, self.prev_filled
        self.prev_rest, self.rest_out = self.rest_out, self.prev_rest

    def _explode(self, e) -> None:
        """numpy_backend._explode's bounding box, then the compiled update inside it."""
        h, w = self.color.shape[:2]
        x0, x1 = max(0, int(math.floor(e.x - e.radius)) - 1), min(w, int(math.ceil(e.x + e.radius)) + 1)
        y0, y1 = max(0, int(math.floor(e.y - e.radius)) - 1), min(h, int(math.ceil(e.y + e.radius)) + 1)
        if x0 >= x1 or y0 >= y1:
            return
        K.explode(self.color, self.vel, self.prev_rest,
                  np.array((e.x, e.y, e.strength, e.radius, x0, y0, x1, y1), np.float64), self.k, self.codes)


__all__ = ["CompiledBackend", "available_threads"]
