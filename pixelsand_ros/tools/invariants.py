"""Checks of DESIGN.md §2's invariants between consecutive states.

Particles are told apart by colour, so a canvas under watch must give every
particle a unique colour (:func:`unique_colours`). The monitor records what it
sees instead of raising, so the stability report can say which invariant
failed and by how much; tests assert on :attr:`InvariantMonitor.failures`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

INVARIANTS = ("count", "colours", "finite", "speed_bound", "one_pixel", "no_tunnelling")
MOVE_LIMIT = 0.5 + 1e-6   # px: a move accumulator never holds more than half a pixel


def unique_colours(mask: np.ndarray) -> np.ndarray:
    """An image with one unique opaque colour per True pixel of ``mask`` (< 2**24 of them)."""
    h, w = mask.shape
    n = int(mask.sum())
    if n >= 2**24:
        raise ValueError(f"at most 2**24 - 1 particles can be told apart by colour, got {n}")
    img = np.zeros((h, w, 4), np.uint8)
    ids = np.arange(1, n + 1, dtype=np.uint32)
    img[mask, 0] = ids >> 16
    img[mask, 1] = (ids >> 8) & 255
    img[mask, 2] = ids & 255
    img[mask, 3] = 255
    return img


def tracked(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ids, x, y) of the particles, sorted by id."""
    filled = img[..., 3] > 0
    ys, xs = np.nonzero(filled)
    ids = ((img[..., 0].astype(np.int64) << 16) | (img[..., 1].astype(np.int64) << 8) | img[..., 2])[filled]
    order = np.argsort(ids, kind="stable")
    return ids[order], xs[order], ys[order]


@dataclass
class InvariantMonitor:
    """Watches a simulation step by step.

    Parameters
    ----------
    sim
        The simulation, loaded with :func:`unique_colours` particles.
    closed
        True when nothing may leave (no open sides): the count and the set of
        colours must stay exactly the same. With open sides, particles may only
        disappear, and ``count + particles_gone()`` stays the start count.
    """

    sim: object
    closed: bool = True
    failures: dict[str, str] = field(default_factory=dict)   # first failure of each invariant
    worst_speed: float = 0.0
    worst_move: float = 0.0
    worst_jump: int = 0
    checks: int = 0

    def __post_init__(self) -> None:
        self._prev = self.sim.read_image()
        self._ids, self._xs, self._ys = tracked(self._prev)
        self.start_count = len(self._ids)

    def _fail(self, name: str, detail: str) -> None:
        self.failures.setdefault(name, f"check {self.checks}: {detail}")

    def check(self) -> None:
        """Compare the current state with the previous one."""
        sim = self.sim
        self.checks += 1
        img, speed, move = sim.read_image(), sim.read_speed(), sim.read_move()
        if not (np.isfinite(speed).all() and np.isfinite(move).all()):
            self._fail("finite", "NaN or Inf in speed or move")
        mag = np.sqrt((speed.astype(np.float64) ** 2).sum(-1))
        self.worst_speed = max(self.worst_speed, float(np.nanmax(mag, initial=0.0)))
        self.worst_move = max(self.worst_move, float(np.nanmax(np.abs(move), initial=0.0)))
        if self.worst_speed > sim.config.max_speed:
            self._fail("speed_bound", f"|v| = {self.worst_speed:g} > max_speed {sim.config.max_speed:g}")
        if self.worst_move > MOVE_LIMIT:
            self._fail("finite", f"move accumulator {self.worst_move:g} px beyond half a pixel")
        filled = img[..., 3] > 0
        if speed[~filled].any():
            self._fail("finite", "speed left behind in an empty pixel")
        ids, xs, ys = tracked(img)
        self._check_count(ids, sim)
        self._check_moves(ids, xs, ys)
        self._prev, self._ids, self._xs, self._ys = img, ids, xs, ys

    def _check_count(self, ids: np.ndarray, sim) -> None:
        if len(np.unique(ids)) != len(ids):
            self._fail("colours", "a colour appears twice (a particle was duplicated)")
        if self.closed:
            if len(ids) != self.start_count:
                self._fail("count", f"{len(ids)} particles, started with {self.start_count}")
            elif not np.array_equal(ids, self._ids):
                self._fail("colours", "the set of colours changed")
        else:
            if len(ids) + sim.particles_gone() != self.start_count:
                self._fail("count", f"{len(ids)} here + {sim.particles_gone()} gone != {self.start_count}")
            if not np.isin(ids, self._ids).all():
                self._fail("colours", "a colour appeared")

    def _check_moves(self, ids: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> None:
        if not len(ids) or not len(self._ids):
            return
        before = np.minimum(np.searchsorted(self._ids, ids), len(self._ids) - 1)
        known = self._ids[before] == ids
        px, py = self._xs[before][known], self._ys[before][known]
        x, y = xs[known], ys[known]
        jump = int(max(np.abs(x - px).max(), np.abs(y - py).max()))
        self.worst_jump = max(self.worst_jump, jump)
        if jump > 1:
            self._fail("one_pixel", f"a particle moved {jump} px in one step")
        moved = (x != px) | (y != py)
        if (self._prev[y[moved], x[moved], 3] > 0).any():
            self._fail("no_tunnelling", "a particle entered a pixel that was occupied at the start of the step")

    def report(self) -> dict:
        return {name: ("fail: " + self.failures[name]) if name in self.failures else "pass"
                for name in INVARIANTS}
