"""The compiled CPU backend: the reference's step, compiled with numba and
run on the cores it is given (``forcing.py`` has the force phase, which
runs the force families' rules, ``sweep.py`` the rest of the step,
``cells.py`` what a step may leave out, ``batch.py`` a batch of steps in
one call).

The state lives in the same arrays as the reference's (ArrayCanvas), so
loading, edits and read-backs are the reference's own; a step writes the
new state into a second set of arrays, and the pair is swapped after a batch
that ends on the other one.
"""

from __future__ import annotations

import hashlib
import os

import numba
import numpy as np

from ...compiled import Floats, Rgba8
from ...config import SimConfig
from ...forces import StepClock, active_families
from ..canvas import ArrayCanvas, explosion_box
from ..interface import Box, State, StepBatch
from ...materials import depth_table, leaning
from ..settling import forces_keys, leaves_settled, neutral, reach, settled_under, step_reach
from . import batch as B
from . import cells as C
from . import forcing as F
from . import kernels as K
from . import sweep as S

#: bytes a step reads and writes a pixel outside the rings (which stay in cache): colour, speed and
#: move in and out (2 × 20), the occupancy and rest flags in and out (4), the intent and source maps (2)
BYTES_PER_CELL_STEP = 46
#: fewest pixels a band of rows gets a thread for
MIN_BAND_PIXELS = 16384
#: run_batch's kernels as their types go (kernels.py: rows batch.BANDS and batch.SWEEP)
KERNELS_SAMPLE = np.zeros((2, 2), np.int64)


def sample_batch(cfg: SimConfig) -> StepBatch:
    """A step's inputs for ``cfg``, of the types a real step's have (their values do not matter)."""
    dtype = np.int32 if cfg.precision == "rgba8" else np.float32
    clock = StepClock(t=0.0, dt=float(cfg.step_constants.dt), step=0, width=cfg.width, height=cfg.height,
                      max_speed=cfg.max_speed, rgba8=cfg.precision == "rgba8",
                      increment=lambda accel, key: np.zeros(2, dtype))
    return StepBatch(gravity=np.zeros((1, 2), dtype), scan_order=np.zeros(1, np.int64), salt=np.zeros(1, np.int64),
                     forces={family.name: [family.records(members, clock)]
                             for family, members in active_families(cfg.forces)},
                     explosions=(), borders=(0, 0, 0, 0), bounce=cfg.bounce, transfer_ratio=cfg.transfer_ratio)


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
        The configuration; its precision and force families are the types
        the step is compiled for.
    threads
        Worker threads (0: every core this process may use).
    """

    name = "cpu"

    def __init__(self, cfg: SimConfig, threads: int = 0):
        super().__init__(cfg, intent_dtype=np.uint8)
        self.rgba8 = cfg.precision == "rgba8"
        c = self.constants
        self.prec = (Rgba8(scale=c.code_scale, push_cap=c.push_cap) if self.rgba8 else
                     Floats(max2=c.max2, target=c.clamp_target, half_dt=c.half_dt, rest2=c.rest2))
        # a configuration with no force family has no force phase: the sweep adds gravity itself
        # (with an angle of repose, rules of another type: the sweep is compiled for it, with that rule)
        rules = S.ReposingRules if cfg.repose_angle else S.Rules
        self.rules = rules(sliding=cfg.sliding, resting=cfg.resting, gravity_in_sweep=not self.families,
                           holding=any("hold" in family.phases for family, _ in self.families),
                           walled=cfg.walls, walls=self.walls if cfg.walls else np.zeros((1, 1), bool),
                           depths=depth_table(cfg.repose_angle, cfg.materials))
        #: each family's static fields stacked (its pack's layers; none but a layered family's)
        self._layers = {family.name: np.stack(self.layers[family.name]) if family.layered
                        else np.zeros((0, 1, 1, 4), np.float32) for family, members in self.families}
        h, w = cfg.height, cfg.width
        #: the force phase's list of particles (each band its own rows), their speed after the forces,
        #: and those it holds still
        self.columns, self.counts = np.zeros((h, w) if self.families else (0, 0), np.int32), np.zeros(h, np.int64)
        self.forced = np.zeros((h, w, 2) if self.families else (0, 0, 2), self.vel.dtype)
        self.held = np.zeros((h, w) if self.rules.holding else (0, 0), bool)
        # the new state, swapped with the current one after a batch that ends on it
        self.color_out = np.zeros_like(self.color)
        self.vel_out, self.move_out = np.zeros_like(self.vel), np.zeros_like(self.move)
        self.rest_out, self.filled_out = np.zeros_like(self.prev_rest), np.zeros_like(self.prev_filled)
        self.cost = np.zeros(h, np.int64)
        #: what a step runs, copies or leaves out (cells.py); busy[0] goes with the current state
        self.cells = C.make_cells(w, h, reach(cfg))
        self._settled_under = None
        self._entries = None    # run_batch's kernels, once compiled
        self.set_threads(threads)

    def set_walls(self, mask: np.ndarray, box: Box | None = None) -> None:
        super().set_walls(mask, box)
        self._touch(box)

    def _touch(self, box: Box | None) -> None:
        """What changed in ``box`` (everything: None) runs for the next two steps."""
        if box is None:
            C.touch_all(self.cells)
        else:
            C.mark(self.cells.busy[0], *box)

    def set_threads(self, threads: int) -> None:
        """Run on ``threads`` threads (0: every core this process may use), one band of rows each."""
        self.threads = max(1, threads or available_threads())
        w, h = self.cfg.width, self.cfg.height
        # a band a thread, but none smaller than it is worth a thread's hand-off
        bands = max(1, min(self.threads, h, w * h // MIN_BAND_PIXELS))
        self.rings = self._rings(w, bands)
        self.band_rows = np.array([k * h // bands for k in range(bands + 1)], np.int64)   # where each band starts

    def _rings(self, w: int, bands: int) -> S.Rings:
        """Each band's rows in flight (sweep.Rings), the band first in every array."""
        speed, move = np.zeros((bands, 4, w, 2), self.vel.dtype), np.zeros((bands, 4, w, 2), self.move.dtype)
        pushed = np.zeros_like(speed)
        rows = (bands, 4, w)
        return S.Rings(speed=speed, speed_words=as_words(speed), move=move, move_words=as_words(move),
                       intent=np.full((bands, S.OFF_CANVAS + 1, w), S.NONE, np.uint8),    # (and the rows off it)
                       pushed=pushed, pushed_words=as_words(pushed),
                       source=np.zeros(rows, np.uint8), moved=np.zeros(rows, np.uint8),
                       grains=np.zeros(rows, np.int64), arrivals=np.zeros(rows, np.int64),
                       counts=np.zeros((bands, 2, 4), np.int64), movers=np.zeros((bands, w), np.uint8),
                       picked=np.zeros((bands, w), np.int64), hard=np.zeros((bands, w), np.uint8),
                       todo=np.zeros((bands, w), np.int64),
                       spans=np.zeros((bands, 4, 2, C.max_spans(w), 2), np.uint64),
                       nspans=np.zeros((bands, 4, 2), np.int64), dirty=np.tile(self.cells.valid, (bands, 4, 1)),
                       either=np.zeros((bands, C.words_per_row(w)), np.uint64))

    @property
    def bands(self) -> int:
        return len(self.band_rows) - 1

    def memory_bytes(self) -> int:
        return super().memory_bytes() + sum(a.nbytes for a in (
            self.color_out, self.vel_out, self.move_out, self.rest_out, self.filled_out, self.prev_filled,
            self.prev_rest, self.columns, self.counts, self.forced, self.held, *self._layers.values(),
            *self.rings, *(a for a in self.cells if isinstance(a, np.ndarray))))

    def run(self, steps: StepBatch) -> None:
        """The batch in one compiled call (batch.py); ``idle`` if it left every step out."""
        numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        side, ran, gone = B.run_batch(self._kernels(), *self._calls(steps))
        self.gone += int(gone)
        if side == 1:
            self._swap()
        self.idle = ran == 0

    def _swap(self) -> None:
        self.color, self.color_out = self.color_out, self.color
        self.vel, self.vel_out = self.vel_out, self.vel
        self.move, self.move_out = self.move_out, self.move
        self.prev_filled, self.filled_out = self.filled_out, self.prev_filled
        self.prev_rest, self.rest_out = self.rest_out, self.prev_rest
        self.cells.busy[[0, 1]] = self.cells.busy[[1, 0]]

    # -- edits: what they touch runs for the next two steps (cells.py) --------------------------
    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        super().load(rgba, speed)
        C.touch_all(self.cells)

    def shift(self, dx: int, dy: int) -> None:
        super().shift(dx, dy)
        C.touch_all(self.cells)

    def import_state(self, state: State, box: Box | None = None, changed: tuple | None = None) -> None:
        super().import_state(state, box, changed)
        if box is None or changed is None:
            self._touch(box)    # (it knows nothing of which cells have settled)
        else:                   # only what differs runs: the rest of both buffers still agrees
            C.mark_pixels(self.cells.busy[0], changed[0] + box[1], changed[1] + box[0])

    def stamp(self, rgba: np.ndarray, x: int, y: int, speed: np.ndarray) -> int:
        placed = super().stamp(rgba, x, y, speed)
        C.mark(self.cells.busy[0], x, y, min(x + rgba.shape[1], self.cfg.width), y + rgba.shape[0])
        return placed

    def active_fraction(self) -> float:
        """Share of the canvas the last step ran."""
        cells = np.unpackbits(self.cells.run.view(np.uint8), bitorder="little").sum()
        return float(min(1.0, cells * C.CHUNK / (self.cfg.width * self.cfg.height)))

    def close(self) -> None:
        """Nothing to release: numba's threads are the process's."""

    def _calls(self, steps: StepBatch) -> tuple:
        """The arguments of batch.run_batch after the side, for these steps."""
        src = self._buffers(self.color, self.vel, self.move, self.prev_filled, self.prev_rest)
        dst = self._buffers(self.color_out, self.vel_out, self.move_out, self.filled_out, self.rest_out)
        maps = S.Maps(intent=self.intent, source=self.delete, cost=self.cost)
        return (src, dst, self.forced, self.held, self.columns, self.counts, maps, self.rings, self.band_rows,
                self._steps(steps), self.prec, self.rules, self._forces(steps), self.cells, self._batch(steps))

    def entry_points(self, part: str | None = None) -> list[tuple]:
        """Every compiled function a step of this configuration needs compiled from Python, with the
        argument types it is compiled for: sweep_bands and the sweep, each on its own (kernels.py),
        then the batch (which calls the rest); ``part`` "bands", "sweep" or "batch": that one alone
        (each compiles without the others: warm.PARTS)."""
        parts = self.part_entry_points()
        return [parts[part]] if part else list(parts.values())

    def part_entry_points(self) -> dict[str, tuple]:
        """Each part of the step (warm.PARTS) as its compiled function with its argument types, in
        the order of run_batch's kernels, then the batch."""
        calls = self._calls(sample_batch(self.cfg))
        bands, sweep = self._kernel_types(calls)
        return {"bands": bands, "sweep": sweep,
                "batch": (B.run_batch, (numba.typeof(KERNELS_SAMPLE), *(numba.typeof(a) for a in calls)))}

    def _kernel_types(self, calls: tuple) -> list[tuple]:
        """sweep_bands and the sweep with their argument types, in the order of run_batch's kernels."""
        src, dst, forced, held, _, _, maps, rings, band_rows, steps, prec, rules, _, cells, _ = calls
        bands, sweep = B.kernel_types(KERNELS_SAMPLE[B.SWEEP], src, dst, forced, held, maps, rings, band_rows,
                                      steps, prec, rules, cells)
        return [(B.sweep_bands, bands), (S.sweep_band, sweep)]

    def _kernels(self) -> np.ndarray:
        """run_batch's kernels (kernels.py), compiled (or loaded) on first use."""
        if self._entries is None:
            self.prepare()
        return self._entries

    @staticmethod
    def entry_key(entry_points: list[tuple]) -> str:
        """The compiled code a configuration needs, as a key: a hash of the entry points' types."""
        text = "\n".join(f"{function.__name__}{signature}" for function, signature in entry_points)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def prepare(self) -> str:
        """Compile, or load from the disk cache, every compiled function a step of this
        configuration calls, so that no step waits for numba; returns their :meth:`entry_key`.
        Where this process has not compiled them, they are first compiled in child processes, the
        parts at once, where the disk cache can keep them (warm.compile_ahead): then only loaded."""
        entry_points = self.entry_points()
        if not all(signature in function.overloads for function, signature in entry_points):
            from .warm import compile_ahead    # (warm.py builds on this module)
            compile_ahead(self.cfg)
        self._entries = np.stack([K.entry(function, types) for function, types in entry_points[:2]])    # (compiled)
        self._compile(entry_points[2:])
        return self.entry_key(entry_points)

    def prepare_part(self, part: str) -> str:
        """Compile, or load, the functions of one part of the step (:meth:`entry_points`) in this
        process; their :meth:`entry_key`."""
        return self._compile(self.entry_points(part))

    def _compile(self, entry_points: list[tuple]) -> str:
        for function, signature in entry_points:
            function.compile(signature)
        return self.entry_key(entry_points)

    @staticmethod
    def _buffers(color, vel, move, filled, rest) -> S.Buffers:
        return S.Buffers(color=color, color32=as_words(color), speed=vel, speed_words=as_words(vel), move=move,
                         move_words=as_words(move), filled=filled, rest=rest)

    def _steps(self, steps: StepBatch) -> S.Steps:
        """The inputs of the batch's steps besides the force families (sweep.Steps)."""
        n = len(steps)
        gravity = np.ascontiguousarray(steps.gravity, self.vel.dtype)
        lean, tilted, first = leaning(self.cfg.repose_angle, self.cfg.materials, gravity)
        return S.Steps(gravity=gravity, scan=steps.scan_order,
                       salt=steps.salt, borders=np.tile(np.array(steps.borders, np.int64), (n, 1)),
                       ratio=np.full(n, steps.transfer_ratio, np.float32),
                       bounce=np.full(n, steps.bounce, np.float32), lean=lean, tilted=tilted, first=first)

    def _batch(self, steps: StepBatch) -> B.Batch:
        """The batch's explosions (on its first step, each with the box it reaches) and, for each
        step, whether its forces leave settled cells as they are (settling.py)."""
        h, w = self.color.shape[:2]
        explosions = steps.explosions
        blasts = S.Blasts(step=np.zeros(len(explosions), np.int64),
                          x=np.array([e.x for e in explosions], np.float64),
                          y=np.array([e.y for e in explosions], np.float64),
                          strength=np.array([e.strength for e in explosions], np.float64),
                          radius=np.array([e.radius for e in explosions], np.float64),
                          box=np.array([explosion_box(e, h, w) for e in explosions], np.int64).reshape(-1, 4))
        n = len(steps)
        steady, uniform = np.zeros(n, bool), np.zeros(n, bool)
        reach_now = np.tile(np.array([self.cells.rows, self.cells.across], np.int64), (n, 1))
        if self.cfg.skip_idle:
            for k, key in enumerate(forces_keys(steps, bool(self.cfg.repose_angle))):
                steady[k] = leaves_settled(key, self._settled_under)
                uniform[k] = not neutral(key[0])
                self._settled_under = settled_under(key, self._settled_under)
            steady &= self._reach_now(steps.gravity, reach_now)
        return B.Batch(explosions=blasts, steady=steady, uniform=uniform, reach=reach_now,
                       skipping=self.cfg.skip_idle)

    def _reach_now(self, gravity: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Each step's reach (rows, cells across: settling.step_reach) into ``out``; whether the masks can
        hold it (no farther across than cells.MAX_ACROSS: else the step runs everything)."""
        fits = np.ones(len(gravity), bool)
        if not self.cfg.repose_angle:    # (the reach is the configuration's)
            return fits
        for row in np.unique(gravity, axis=0):
            steps = (gravity == row).all(axis=1)
            rows, cols = step_reach(self.cfg, row)
            out[steps] = rows, -(-cols // C.CHUNK)
            fits[steps] = out[steps, 1] <= C.MAX_ACROSS
        return fits

    @property
    def pack_types(self) -> list[type]:
        """The record types of the forces the force phase is compiled for (forcing.py): none without
        force families (the sweep adds gravity, and no force phase is compiled)."""
        return [F.Uniform] + [family.Pack for family, _ in self.families] if self.families else []

    def _forces(self, steps: StepBatch) -> tuple:
        """The forces of the batch's steps as the force phase takes them: the uniform acceleration's
        pack, then each family's in use (forcing.py); none without families."""
        if not self.families:
            return ()
        uniform = F.Uniform(np.ascontiguousarray(steps.gravity, self.vel.dtype))
        return (uniform, *(family.pack(steps.forces[family.name], self.rgba8, self._layers[family.name])
                           for family, _ in self.families))


__all__ = ["CompiledBackend", "available_threads"]
