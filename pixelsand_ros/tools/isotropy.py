"""No favoured direction: measurements whose fair answer is known.

- ``contested_win_share``: two particles aim at one empty pixel from its
  upper-left and upper-right; over many seeds the upper-left one should win
  half the time (a gather scan that always runs clockwise gives it 3 in 4).
- ``heap_offset``: a column poured with sliding settles into a heap whose
  centroid should sit on the column's axis, mirrored conditions giving
  mirrored outcomes (a biased gather drifts the heap sideways).
- ``lattice_closeness``: the share of noise-wind valley pixels within 1 px of
  a line of the noise lattice against that share over the whole canvas (1:
  the tracks do not follow the lattice).

`pixelsand accuracy` reports them; the tests bound them by what chance allows
for the sample size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import BACKENDS
from ..forces import NoiseWind
from ..simulation import SimConfig, Simulation

CONTESTED_SPEED = 130.0      # px/s on each axis: one pixel diagonally in one step at max_speed 240
HEAP_SIZE = (120, 60)        # canvas (w, h) of the poured heap
HEAP_COLUMN = (50, 70)       # x range of the column, px: its axis is at x = 60
HEAP_STEPS = 1200


@dataclass(frozen=True)
class Estimate:
    """A mean over independent samples with its standard error."""

    mean: float
    stderr: float
    samples: int

    def row(self) -> dict:
        return {"mean": round(self.mean, 4), "stderr": round(self.stderr, 4), "samples": self.samples}


def contested_win_share(seeds: int, backend: str = "gl") -> Estimate:
    """Share of seeds in which the upper-left contender takes the contested pixel."""
    wins = 0
    for seed in range(seeds):
        with Simulation(SimConfig(width=8, height=4, gravity=(0.0, 0.0), seed=seed, backend=backend)) as sim:
            image = np.zeros((4, 8, 4), np.uint8)
            speed = np.zeros((4, 8, 2), np.float32)
            image[1, 3], speed[1, 3] = (255, 0, 0, 255), (CONTESTED_SPEED, CONTESTED_SPEED)
            image[1, 5], speed[1, 5] = (0, 255, 0, 255), (-CONTESTED_SPEED, CONTESTED_SPEED)
            sim.load_image(image, speed)
            sim.step(1)
            wins += int(sim.read_image()[2, 4, 0] == 255)
    share = wins / seeds
    return Estimate(share, math.sqrt(0.25 / seeds), seeds)    # the fair coin's standard error


def heap_offsets(seeds: int, backend: str = "gl") -> list[float]:
    """Centroid x of the settled heap minus the column's axis, px, one per seed."""
    w, h = HEAP_SIZE
    x0, x1 = HEAP_COLUMN
    out = []
    for seed in range(seeds):
        with Simulation(SimConfig(width=w, height=h, seed=seed, backend=backend, sliding=True)) as sim:
            image = np.zeros((h, w, 4), np.uint8)
            image[5:h - 5, x0:x1] = (200, 180, 120, 255)
            sim.load_image(image)
            sim.step(HEAP_STEPS)
            xs = np.nonzero(sim.read_image()[..., 3])[1] + 0.5
            out.append(float(xs.mean() - (x0 + x1) / 2))
    return out


def heap_offset(seeds: int, backend: str = "gl") -> Estimate:
    offsets = heap_offsets(seeds, backend)
    return Estimate(float(np.mean(offsets)), float(np.std(offsets, ddof=1) / math.sqrt(len(offsets))), seeds)


def lattice_closeness(noise: np.ndarray, cell: float) -> float:
    """Share of valley pixels (noise cut to 0) within 1 px of a lattice line,
    over that share of all pixels. 1: the valleys ignore the lattice."""
    h, w = noise.shape

    def near(length: int) -> np.ndarray:
        r = (np.arange(length) + 0.5) % cell
        return np.minimum(r, cell - r) <= 1.0

    grid = near(w)[None, :] | near(h)[:, None]
    valley = noise == 0
    return float((grid & valley).sum() / valley.sum() / grid.mean())


def dune_lattice_closeness(seeds: int = 8) -> Estimate:
    """lattice_closeness of the dune scene's noise wind (320x240, cell 40) over seeds."""
    values = [lattice_closeness(NoiseWind(260.0, cell=40, seed=s).noise(320, 240), 40) for s in range(seeds)]
    return Estimate(float(np.mean(values)), float(np.std(values, ddof=1) / math.sqrt(seeds)), seeds)


def measure(quick: bool = False, backends=BACKENDS) -> dict:
    """Every isotropy figure, for the accuracy report."""
    seeds = 100 if quick else 400
    heap_seeds = 4 if quick else 16
    return {"contested_win_share": {b: contested_win_share(seeds if b != "numpy" else seeds // 4, b).row()
                                    for b in backends},
            "heap_offset_px": {b: heap_offset(heap_seeds if b != "numpy" else 2, b).row() for b in backends},
            "lattice_closeness": dune_lattice_closeness().row()}
