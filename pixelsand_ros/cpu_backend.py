"""The compiled CPU backend: the reference's step, compiled with numba and
run on the cores it is given (cpu_kernels.py has the rules).

The state lives in the same arrays as the reference's (ArrayCanvas), so
loading, edits and read-backs are the reference's own; the step writes the
new state into a second set of arrays and swaps.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.ndimage import maximum_filter1d

from . import cpu_kernels as K
from .config import SimConfig
from .forces import FAMILIES
from .model import SPEED_CODE_MAX, clamp_target, rest_speed2, step_dt
from .numpy_backend import ArrayCanvas, explosion_box
from .settling import forces_key, leaves_settled, neutral, settled_under
from .step_params import StepParams

#: bytes a step reads and writes a pixel outside the rings (which stay in cache): colour, speed and
#: move in and out (2 × 20), the occupancy and rest flags in and out (4), the intent and source maps (2)
BYTES_PER_CELL_STEP = 46
#: fewest pixels a band of rows gets a thread for
MIN_BAND_PIXELS = 16384
#: a particle's cost in a step against an empty pixel's (balancing the bands)
PARTICLE_COST = 5
#: rows around an unsettled particle that a step may change (a particle's pushes reach a row, the
#: supports it reads another)
SETTLE_REACH = 2


def available_threads() -> int:
    """Cores this process may run on (its affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:    # not Linux
        return os.cpu_count() or 1


def as_words(a: np.ndarray) -> np.ndarray:
    """The last axis of an array (RGBA8 pixels, pairs of 32-bit speeds or moves) as one word
    (uint32, uint64), the same memory."""
    return a.view(np.uint32 if a.dtype == np.uint8 else np.uint64)[..., 0]


class CompiledBackend(ArrayCanvas):
    """State as numpy arrays; each step one compiled sweep over them, in bands of rows on threads.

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
        self.codes = cfg.precision == "rgba8"
        used = {family.name for family, _ in self.families}
        self.kernel = K.step_kernel(self.codes, cfg.sliding, cfg.resting,
                                    *(family.name in used for family in FAMILIES))
        self.zero = self.vel.dtype.type(0)
        ms = cfg.max_speed
        f32 = np.float32(ms)
        #: max_speed, max², clamp target, step length, rest speed², px/s → codes
        self.k = np.array([f32, f32 * f32, clamp_target(ms), step_dt(ms), rest_speed2(ms),
                           np.float32(SPEED_CODE_MAX / ms)], np.float32)
        self.field_stack = (np.stack(self.fields) if self.fields else np.zeros((0, 1, 1, 4), np.float32))
        self._packs = {family.name: family.pack((), self.codes) for family in FAMILIES}
        # the new state, swapped with the current one after each step
        self.color_out = np.zeros_like(self.color)
        self.vel_out, self.move_out = np.zeros_like(self.vel), np.zeros_like(self.move)
        self.rest_out, self.filled_out = np.zeros_like(self.prev_rest), np.zeros_like(self.prev_filled)
        self._pool: ThreadPoolExecutor | None = None
        self.set_threads(threads)
        # rows left out (see _row_modes): whether each row has unsettled particles (this step, the next)
        h = cfg.height
        self.busy, self.busy_out = np.ones(h, np.uint8), np.zeros(h, np.uint8)
        self._reasons = (np.ones(h, bool), np.ones(h, bool))     # had a reason to run, one and two steps ago
        self._ran_before = np.ones(h, bool)
        self._held_still = np.zeros(h, bool)    # ran under a zero uniform force since the last nonzero one
        self._settled_under = None
        self.active_rows = h
        self.idle_rows = 0

    def set_threads(self, threads: int) -> None:
        """Run on ``threads`` threads (0: every core this process may use), one band of rows each."""
        self.threads = max(1, threads or available_threads())
        w, h = self.cfg.width, self.cfg.height
        # a band a thread, but none smaller than it is worth a thread's hand-off (≈50 µs a step)
        bands = max(1, min(self.threads, h, w * h // MIN_BAND_PIXELS))
        # per band, 4-row rings: forces' speed, move and intent; gathered speed, source, moved flags
        v, m = np.zeros((bands, 4, w, 2), self.vel.dtype), np.zeros((bands, 4, w, 2), self.move.dtype)
        nv = np.zeros_like(v)
        self.rings = (v, as_words(v), m, as_words(m), np.zeros((bands, 4, w), np.uint8), nv, as_words(nv),
                      np.zeros((bands, 4, w), np.uint8), np.zeros((bands, 4, w), np.uint8),
                      np.zeros((bands, w), np.uint8), np.zeros((bands, w), np.int64),   # movers; a list of columns
                      np.zeros((bands, 4, w), np.int64), np.zeros((bands, 4, w), np.int64),  # particles; arrivals
                      np.zeros((bands, 2, 4), np.int64))                                       # their counts
        self.gone_bands = np.zeros(bands, np.int64)
        self.band_rows = np.array([k * h // bands for k in range(bands + 1)], np.int64)   # where each band starts
        self.row_grains = np.zeros(h, np.int64)
        if self._pool is not None:
            self._pool.shutdown()
        self._pool = ThreadPoolExecutor(bands - 1, thread_name_prefix="pixelsand-band") if bands > 1 else None

    def memory_bytes(self) -> int:
        return super().memory_bytes() + sum(a.nbytes for a in (
            self.color_out, self.vel_out, self.move_out, self.rest_out, self.filled_out, self.prev_filled,
            self.prev_rest, self.field_stack, *self.rings))

    def run(self, steps: list[StepParams]) -> None:
        idle = True
        for p in steps:
            idle = not self.step(p) and idle
        self.idle = idle

    # -- edits: what they touch runs for the next two steps (see _row_modes) --------------------
    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        super().load(rgba, speed)
        self._touch_all()

    def shift(self, dx: int, dy: int) -> None:
        super().shift(dx, dy)
        self._touch_all()

    def stamp(self, rgba: np.ndarray, x: int, y: int, speed: np.ndarray) -> int:
        placed = super().stamp(rgba, x, y, speed)
        self.busy[max(0, y):max(0, y + rgba.shape[0])] = 1
        return placed

    def _touch_all(self) -> None:
        self.busy[:] = 1
        self._reasons = (np.ones_like(self.busy, bool), np.ones_like(self.busy, bool))

    def active_fraction(self) -> float:
        """Share of the rows the last step ran."""
        return self.active_rows / self.cfg.height

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def step(self, p: StepParams) -> bool:
        """One step; whether it changed anything (or could have)."""
        for e in p.explosions:
            self._explode(e)
        modes = self._row_modes(p)
        if self.idle_rows == len(modes):
            return False    # every row settled or empty, in both buffers: nothing to do, nothing to swap
        packs = dict(self._packs)
        for family, _ in self.families:
            packs[family.name] = family.pack(p.forces[family.name], self.codes)
        args = (self.band_rows, modes, self.color, as_words(self.color), self.vel, as_words(self.vel), self.move,
                as_words(self.move), self.prev_filled, self.prev_rest, self.k, np.asarray(p.gravity, self.vel.dtype),
                np.array(p.borders, np.int64), np.array((p.transfer_ratio, p.bounce), np.float32), p.salt,
                p.scan_order, *packs["color_sort"], *packs["accelerate"], self.field_stack, *packs["field"],
                *packs["pin"], self.zero, *self.rings, as_words(self.color_out), as_words(self.vel_out),
                as_words(self.move_out), self.filled_out, self.rest_out, self.intent, self.delete, self.busy_out,
                self.row_grains, self.gone_bands)
        others = [self._pool.submit(self.kernel, b, *args) for b in range(1, len(self.gone_bands))]
        self.kernel(0, *args)
        for band in others:
            band.result()
        self.gone += int(self.gone_bands.sum())
        self.color, self.color_out = self.color_out, self.color
        self.vel, self.vel_out = self.vel_out, self.vel
        self.move, self.move_out = self.move_out, self.move
        self.prev_filled, self.filled_out = self.filled_out, self.prev_filled
        self.prev_rest, self.rest_out = self.rest_out, self.prev_rest
        self.busy, self.busy_out = self.busy_out, self.busy
        self._balance(modes)
        return True

    def _balance(self, modes: np.ndarray) -> None:
        """Band edges for the next step, so that each band has about the same work: a row costs
        its width (rows left out next to nothing) and each particle in it more again."""
        bands = len(self.gone_bands)
        if bands == 1:
            return
        cost = np.where(modes == K.RUN, self.cfg.width + PARTICLE_COST * self.row_grains, 1.0)
        edges = np.searchsorted(np.cumsum(cost), cost.sum() * np.arange(1, bands) / bands)
        self.band_rows[1:-1] = np.clip(edges, np.arange(1, bands), self.cfg.height - np.arange(bands - 1, 0, -1))

    def _row_modes(self, p: StepParams) -> np.ndarray:
        """What this step does with each row (cpu_kernels.SKIP, COPY, RUN).

        A row can change only if a particle that is not resting lies within two rows of it (one
        moves at most a pixel a step and only one that is not resting moves, pushes or takes away
        a support; a support is read a row away), or the forces a settled region depends on
        change (settling.forces_key). A row runs while that holds and for two steps after (the
        occupancy sliding reads is a step old); then it is copied to the other buffer once, then
        left alone. A step whose uniform force is zero (8-bit: no gravity code this step) keeps
        resting particles still whatever holds them, so the rows it ran run again at the next
        step with a uniform force, which tells whether they are held."""
        if not self.cfg.skip_idle:
            self.idle_rows, self.active_rows = 0, self.cfg.height
            return np.full(self.cfg.height, K.RUN, np.uint8)
        key = forces_key(p)
        steady = leaves_settled(key, self._settled_under)
        self._settled_under = settled_under(key, self._settled_under)
        if steady:
            reason = maximum_filter1d(self.busy, 2 * SETTLE_REACH + 1, mode="constant") > 0
        else:
            reason = np.ones(self.cfg.height, bool)
        uniform = not neutral(key[0])
        run = reason | self._reasons[0] | self._reasons[1] | (self._held_still & uniform)
        self._held_still = (self._held_still | run) if not uniform else (self._held_still & ~run)
        modes = np.where(run, K.RUN, np.where(self._ran_before, K.COPY, K.SKIP)).astype(np.uint8)
        self._reasons = (reason, self._reasons[0])
        self._ran_before = run
        self.idle_rows = int(np.count_nonzero(modes == K.SKIP))
        self.active_rows = int(np.count_nonzero(run))
        return modes

    def _explode(self, e) -> None:
        """The reference's bounding box, then the compiled update inside it."""
        x0, y0, x1, y1 = explosion_box(e, *self.color.shape[:2])
        if x0 >= x1 or y0 >= y1:
            return
        K.explode(self.color, self.vel, self.prev_rest,
                  np.array((e.x, e.y, e.strength, e.radius, x0, y0, x1, y1), np.float64), self.k, self.codes)
        self.busy[y0:y1] = 1     # what it pushes no longer rests


__all__ = ["CompiledBackend", "available_threads"]
