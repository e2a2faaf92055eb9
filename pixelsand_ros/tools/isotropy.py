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
- ``turned_heap``: a block of sand poured under gravity turned by a multiple
  of 90° (or 45°) and, turned back, compared with the same block poured down:
  the same heap in distribution (column heights, slope) when nothing favours
  "down".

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


def estimate(values) -> Estimate:
    return Estimate(float(np.mean(values)), float(np.std(values, ddof=1) / math.sqrt(len(values))), len(values))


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
    return estimate(heap_offsets(seeds, backend))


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
    return estimate([lattice_closeness(NoiseWind(260.0, cell=40, seed=s).noise(320, 240), 40)
                      for s in range(seeds)])


TURN_SIZE = 128              # px: the square canvas of the turned pours
TURN_BLOCK = (44, 84, 8, 88)  # x0, x1, y0, y1 of the block poured, px (3200 grains), in the "down" frame
TURN_GRAVITY = 300.0         # px/s²
TURN_STEPS = 2400


def block_image(size: int, block: tuple[int, int, int, int]) -> np.ndarray:
    """A size² canvas with sand in ``block`` (x0, x1, y0, y1, px)."""
    x0, x1, y0, y1 = block
    image = np.zeros((size, size, 4), np.uint8)
    image[y0:y1, x0:x1] = (200, 180, 120, 255)
    return image


def turned(down: np.ndarray, quarter_turns: int, magnitude: float, diagonal: bool = False):
    """``down`` (a picture whose gravity points down) and gravity of ``magnitude`` px/s², both turned
    by ``quarter_turns`` × 90° counter-clockwise on screen (1 points gravity to +x), gravity a
    further 45° back toward "down" with ``diagonal``: (image, gravity)."""
    # np.rot90 turns the picture counter-clockwise as stored (row 0 on top): "down" (+y) goes to +x
    image = np.ascontiguousarray(np.rot90(down, quarter_turns))
    angle = math.pi / 2 - quarter_turns * math.pi / 2 - (math.pi / 4 if diagonal else 0.0)
    return image, (round(magnitude * math.cos(angle), 6), round(magnitude * math.sin(angle), 6))


def turned_heap(seed: int, quarter_turns: int = 0, backend: str = "cpu", diagonal: bool = False) -> np.ndarray:
    """The heap a block makes under gravity turned by ``quarter_turns`` × 90° (counter-clockwise on
    screen: 1 points to +x), with sliding and the rest rule, turned back so that it lies on the
    floor: HxW bool. ``diagonal``: gravity at 45° between "down" and the quarter turn's direction
    (the heap is then left as it lies)."""
    n = TURN_SIZE
    image, gravity = turned(block_image(n, TURN_BLOCK), quarter_turns, TURN_GRAVITY, diagonal)
    with Simulation(SimConfig(width=n, height=n, seed=seed, backend=backend, sliding=True, resting=True,
                              gravity=gravity)) as sim:
        sim.load_image(image)
        sim.step(TURN_STEPS)
        filled = sim.read_image()[..., 3] > 0
    return filled if diagonal else np.rot90(filled, -quarter_turns)


@dataclass(frozen=True)
class TurnedHeaps:
    """Heaps poured under gravity turned by a quarter turn, against heaps poured down.

    ``height_diff``: per seed, the mean |column height difference| between the turned heap
    (turned back) and the heap poured down; ``seed_diff``: the same between two heaps poured
    down with different seeds (what chance alone makes). ``slope_down``, ``slope_turned``: the
    angle of repose of the seeds' mean heaps, degrees.
    """

    quarter_turns: int
    height_diff: Estimate
    seed_diff: Estimate
    slope_down: float
    slope_turned: float

    def row(self) -> dict:
        return {"turn_deg": 90 * self.quarter_turns, "height_diff_px": self.height_diff.row(),
                "two_seeds_height_diff_px": self.seed_diff.row(), "slope_down_deg": round(self.slope_down, 2),
                "slope_turned_deg": round(self.slope_turned, 2)}


def turned_heaps(seeds: int = 8, turns=(1, 2, 3), backend: str = "cpu") -> list[TurnedHeaps]:
    """:class:`TurnedHeaps` for each of ``turns`` (quarter turns) over ``seeds`` seeds; the heaps poured
    down with seeds ``seeds``..2·``seeds``-1 give the two-seed differences."""
    down = [column_heights(turned_heap(s, 0, backend)) for s in range(2 * seeds)]
    mine, others = down[:seeds], down[seeds:]
    seed_diff = estimate([np.abs(a - b).mean() for a, b in zip(mine, others)])
    out = []
    for q in turns:
        turned = [column_heights(turned_heap(s, q, backend)) for s in range(seeds)]
        out.append(TurnedHeaps(q, estimate([np.abs(a - b).mean() for a, b in zip(turned, mine)]), seed_diff,
                               slope_degrees(np.mean(mine, axis=0)), slope_degrees(np.mean(turned, axis=0))))
    return out


def column_heights(heap: np.ndarray) -> np.ndarray:
    """Grains in each column of a heap lying on the floor."""
    return heap.sum(axis=0).astype(np.float64)


def slope_degrees(heights: np.ndarray) -> float:
    """The heap's angle of repose: the mean of its two flanks' slopes (a straight-line fit to the
    columns between 20 % and 80 % of its peak), in degrees."""
    peak = heights.max()
    x = np.arange(len(heights))
    top = int(np.argmax(heights))
    angles = []
    for side in (x < top, x > top):
        on_flank = side & (heights >= 0.2 * peak) & (heights <= 0.8 * peak)
        if on_flank.sum() >= 2:
            angles.append(math.degrees(math.atan(abs(np.polyfit(x[on_flank], heights[on_flank], 1)[0]))))
    return float(np.mean(angles)) if angles else 90.0


def measure(quick: bool = False, backends=BACKENDS) -> dict:
    """Every isotropy figure, for the accuracy report."""
    seeds = 100 if quick else 400
    heap_seeds = 4 if quick else 16
    return {"contested_win_share": {b: contested_win_share(seeds if b != "numpy" else seeds // 4, b).row()
                                    for b in backends},
            "heap_offset_px": {b: heap_offset(heap_seeds if b != "numpy" else 2, b).row() for b in backends},
            "lattice_closeness": dune_lattice_closeness().row(),
            "turned_heaps": [t.row() for t in turned_heaps(4 if quick else 8, (1,) if quick else (1, 2, 3))]}
