"""The compiled CPU backend: the reference's step, compiled with numba and
run on the cores it is given (``forcing.py`` has the force phase, which
runs the force families' rules, ``sweep.py`` the rest of the step).

The state lives in the same arrays as the reference's (ArrayCanvas), so
loading, edits and read-backs are the reference's own; the step writes the
new state into a second set of arrays and swaps.
"""

from __future__ import annotations

import hashlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from scipy.ndimage import maximum_filter1d

from ...compiled import Floats, Rgba8
from ...config import SimConfig
from ...forces import StepClock, active_families
from ...model import clamp_target, rest_speed2, step_dt
from ..canvas import ArrayCanvas, explosion_box
from ..interface import Backend, Explosion, StepParams
from ..settling import forces_key, leaves_settled, neutral, settled_under
from . import forcing as F
from . import sweep as S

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


def sample_step(cfg: SimConfig) -> StepParams:
    """A step's inputs for ``cfg``, of the types a real step's have (their values do not matter)."""
    dtype = np.int32 if cfg.precision == "rgba8" else np.float32
    clock = StepClock(t=0.0, dt=float(step_dt(cfg.max_speed)), steps=0, width=cfg.width, height=cfg.height,
                      max_speed=cfg.max_speed, rgba8=cfg.precision == "rgba8",
                      increment=lambda accel, key: np.zeros(2, dtype))
    return StepParams(scan_order=0, gravity=np.zeros(2, dtype),
                      forces={family.name: family.records(members, clock)
                              for family, members in active_families(cfg.forces)})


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


class CompiledBackend(ArrayCanvas, Backend):
    """State as numpy arrays; each step one compiled sweep over them, in bands of rows on threads.

    Parameters
    ----------
    cfg
        The configuration; its precision and force families are the types
        the step is compiled for.
    threads
        Worker threads (0: every core this process may use).
    """

    name = "cpu"

    def __init__(self, cfg: SimConfig, threads: int = 0):
        super().__init__(cfg, intent_dtype=np.uint8)
        self.rgba8 = cfg.precision == "rgba8"
        ms = cfg.max_speed
        self.prec = (Rgba8(self.arith.scale, np.float32(2) * np.float32(ms)) if self.rgba8 else
                     Floats(np.float32(ms) * np.float32(ms), clamp_target(ms), self.arith.half_dt, rest_speed2(ms)))
        # a configuration with no force family has no force phase: the sweep adds gravity itself
        self.rules = S.Rules(cfg.sliding, cfg.resting, not self.families,
                             any("hold" in family.compiled_rules for family, _ in self.families))
        #: each family's static fields stacked (its pack's layers)
        self._layers = {family.name: np.stack(layers) if (layers := family.field_layers(members, cfg.width,
                                                                                        cfg.height, cfg.seed))
                        else np.zeros((0, 1, 1, 4), np.float32) for family, members in self.families}
        h, w = cfg.height, cfg.width
        #: the force phase's list of particles (each band its own rows), their speed after the forces,
        #: and those it holds still
        self.columns, self.counts = np.zeros((h, w) if self.families else (0, 0), np.int32), np.zeros(h, np.int64)
        self.forced = np.zeros((h, w, 2) if self.families else (0, 0, 2), self.vel.dtype)
        self.held = np.zeros((h, w) if self.rules.holding else (0, 0), bool)
        # the new state, swapped with the current one after each step
        self.color_out = np.zeros_like(self.color)
        self.vel_out, self.move_out = np.zeros_like(self.vel), np.zeros_like(self.move)
        self.rest_out, self.filled_out = np.zeros_like(self.prev_rest), np.zeros_like(self.prev_filled)
        self._pool: ThreadPoolExecutor | None = None
        self.set_threads(threads)
        # rows left out (see _row_modes): whether each row has unsettled particles (this step, the next)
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
        self.rings = [self._rings(w) for _ in range(bands)]
        self.band_rows = np.array([k * h // bands for k in range(bands + 1)], np.int64)   # where each band starts
        self.row_grains = np.zeros(h, np.int64)
        if self._pool is not None:
            self._pool.shutdown()
        self._pool = ThreadPoolExecutor(bands - 1, thread_name_prefix="pixelsand-band") if bands > 1 else None
        #: a band's sweep reads the rows its neighbours' force phases wrote: all wait here in between
        self._forces_done = threading.Barrier(bands)

    def _rings(self, w: int) -> S.Rings:
        """One band's rows in flight (sweep.Rings)."""
        speed, move = np.zeros((4, w, 2), self.vel.dtype), np.zeros((4, w, 2), self.move.dtype)
        pushed = np.zeros_like(speed)
        return S.Rings(speed, as_words(speed), move, as_words(move), np.zeros((4, w), np.uint8), pushed,
                       as_words(pushed), np.zeros((4, w), np.uint8), np.zeros((4, w), np.uint8),
                       np.zeros((4, w), np.int64), np.zeros((4, w), np.int64), np.zeros((2, 4), np.int64),
                       np.zeros(w, np.uint8), np.zeros(w, np.int64))

    @property
    def bands(self) -> int:
        return len(self.rings)

    def memory_bytes(self) -> int:
        return super().memory_bytes() + sum(a.nbytes for a in (
            self.color_out, self.vel_out, self.move_out, self.rest_out, self.filled_out, self.prev_filled,
            self.prev_rest, self.columns, self.counts, self.forced, self.held, *self._layers.values(),
            *(a for ring in self.rings for a in ring)))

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

    def import_state(self, state) -> None:
        super().import_state(state)
        self._touch_all()    # (it knows nothing of which rows have settled)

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
        forcing, sweep = self._calls([p], modes)

        def band(b: int) -> int:
            rows = self.band_rows[b], self.band_rows[b + 1]
            if forcing is not None:
                F.forces_band(*rows, *forcing)
                if self.bands > 1:
                    self._forces_done.wait()
            return S.sweep_band(*rows, *sweep(b))
        others = [self._pool.submit(band, b) for b in range(1, self.bands)]
        gone = band(0) + sum(job.result() for job in others)
        self.gone += int(gone)
        self.color, self.color_out = self.color_out, self.color
        self.vel, self.vel_out = self.vel_out, self.vel
        self.move, self.move_out = self.move_out, self.move
        self.prev_filled, self.filled_out = self.filled_out, self.prev_filled
        self.prev_rest, self.rest_out = self.rest_out, self.prev_rest
        self.busy, self.busy_out = self.busy_out, self.busy
        self._balance(modes)
        return True

    def _calls(self, steps: list[StepParams], modes: np.ndarray) -> tuple:
        """The arguments of the force phase (None without a force family) and of band b's sweep
        (a function of b), after the rows, for steps k = 0 ... of the batch."""
        src = self._buffers(self.color, self.vel, self.move, self.prev_filled, self.prev_rest)
        dst = self._buffers(self.color_out, self.vel_out, self.move_out, self.filled_out, self.rest_out)
        maps = S.Maps(self.intent, self.delete, self.busy_out, self.row_grains)
        inputs = self._steps(steps)
        forcing = ((0, src, self.forced, self.held, self.columns, self.counts, inputs, self.prec, self._forces(steps),
                    modes) if self.families else None)
        return forcing, lambda b: (0, src, dst, self.forced, self.held, maps, self.rings[b], inputs, self.prec,
                                   self.rules, modes)

    def entry_points(self) -> list[tuple]:
        """Every compiled function a step of this configuration calls, with the argument types it
        calls it with."""
        forcing, sweep = self._calls([sample_step(self.cfg)], np.zeros(self.cfg.height, np.uint8))
        calls = [(S.sweep_band, (0, 0, *sweep(0))),
                 (S.explode, self._explosion_args(Explosion(0, 0, 0, 1), 0, 0, 0, 0))]
        if forcing is not None:
            calls.append((F.forces_band, (0, 0, *forcing)))
        return [(function, tuple(numba.typeof(a) for a in args)) for function, args in calls]

    @staticmethod
    def entry_key(entry_points: list[tuple]) -> str:
        """The compiled code a configuration needs, as a key: a hash of the entry points' types."""
        text = "\n".join(f"{function.__name__}{signature}" for function, signature in entry_points)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def prepare(self) -> str:
        """Compile, or load from the disk cache, every compiled function a step of this
        configuration calls, so that no step waits for numba; returns their :meth:`entry_key`."""
        entry_points = self.entry_points()
        for function, signature in entry_points:
            function.compile(signature)
        return self.entry_key(entry_points)

    @staticmethod
    def _buffers(color, vel, move, filled, rest) -> S.Buffers:
        return S.Buffers(color, as_words(color), vel, as_words(vel), move, as_words(move), filled, rest)

    def _steps(self, steps: list[StepParams]) -> S.Steps:
        """The inputs of consecutive steps besides the force families (sweep.Steps)."""
        return S.Steps(np.array([p.gravity for p in steps], self.vel.dtype).reshape(-1, 2),
                       np.array([p.scan_order for p in steps], np.int64), np.array([p.salt for p in steps], np.int64),
                       np.array([p.borders for p in steps], np.int64).reshape(-1, 4),
                       np.array([p.transfer_ratio for p in steps], np.float32),
                       np.array([p.bounce for p in steps], np.float32))

    @property
    def pack_types(self) -> list[type]:
        """The record types of the forces the force phase is compiled for (forcing.py)."""
        return [F.Uniform] + [family.Pack for family, _ in self.families]

    def _forces(self, steps: list[StepParams]) -> tuple:
        """The forces of consecutive steps as the force phase takes them: the uniform acceleration's
        pack, then each family's in use (forcing.py)."""
        uniform = F.Uniform(np.array([p.gravity for p in steps], self.vel.dtype).reshape(-1, 2))
        return (uniform, *(family.pack([p.forces[family.name] for p in steps], self.rgba8, self._layers[family.name])
                           for family, _ in self.families))

    def _balance(self, modes: np.ndarray) -> None:
        """Band edges for the next step, so that each band has about the same work: a row costs
        its width (rows left out next to nothing) and each particle in it more again."""
        bands = self.bands
        if bands == 1:
            return
        cost = np.where(modes == F.RUN, self.cfg.width + PARTICLE_COST * self.row_grains, 1.0)
        edges = np.searchsorted(np.cumsum(cost), cost.sum() * np.arange(1, bands) / bands)
        self.band_rows[1:-1] = np.clip(edges, np.arange(1, bands), self.cfg.height - np.arange(bands - 1, 0, -1))

    def _row_modes(self, p: StepParams) -> np.ndarray:
        """What this step does with each row (forcing.SKIP, COPY, RUN).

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
            return np.full(self.cfg.height, F.RUN, np.uint8)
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
        modes = np.where(run, F.RUN, np.where(self._ran_before, F.COPY, F.SKIP)).astype(np.uint8)
        self._reasons = (reason, self._reasons[0])
        self._ran_before = run
        self.idle_rows = int(np.count_nonzero(modes == F.SKIP))
        self.active_rows = int(np.count_nonzero(run))
        return modes

    def _explosion_args(self, e: Explosion, x0: int, y0: int, x1: int, y1: int) -> tuple:
        return (self.color, self.vel, self.prev_rest, np.array((e.x, e.y, e.strength, e.radius, x0, y0, x1, y1),
                                                                np.float64), self.prec)

    def _explode(self, e) -> None:
        """The reference's bounding box, then the compiled update inside it."""
        x0, y0, x1, y1 = explosion_box(e, *self.color.shape[:2])
        if x0 >= x1 or y0 >= y1:
            return
        S.explode(*self._explosion_args(e, x0, y0, x1, y1))
        self.busy[y0:y1] = 1     # what it pushes no longer rests


__all__ = ["CompiledBackend", "available_threads"]
