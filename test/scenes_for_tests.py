"""Small scenes that stress the invariants, and a checker that tracks every
particle by a unique colour from one step to the next."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pixelsand_ros.materials import Material
from pixelsand_ros.tools.invariants import InvariantMonitor, unique_colours
from pixelsand_ros.simulation import SimConfig, Simulation


@dataclass
class Case:
    """A canvas, its config overrides, initial speeds and timed explosions."""

    name: str
    mask: np.ndarray
    config: dict = field(default_factory=dict)
    speed: np.ndarray | None = None
    explosions: dict = field(default_factory=dict)   # step -> [(x, y, strength, radius)]
    closed: bool = True
    walls: np.ndarray | None = None    # wall cells (SimConfig.walls), set after the load

    def shifted(self, steps: int) -> "Case":
        """The same case with its explosion schedule counted from ``steps`` on
        (for running it in chunks)."""
        return replace(self, explosions={k - steps: v for k, v in self.explosions.items()})

    def build(self, backend: str, precision: str, **extra) -> Simulation:
        h, w = self.mask.shape
        cfg = SimConfig(width=w, height=h, backend=backend, precision=precision,
                        **{"seed": 7, **self.config, **extra, **({"walls": True} if self.walls is not None else {})})
        sim = Simulation(cfg)
        sim.load_image(unique_colours(self.mask), self.speed)
        if self.walls is not None:
            sim.set_walls(self.walls)
        return sim


def _rows(h, w):
    return np.arange(h)[:, None] * np.ones((1, w), int), np.ones((h, 1), int) * np.arange(w)[None, :]


def dense_pile(w=48, h=40) -> Case:
    rng = np.random.default_rng(1)
    y, _ = _rows(h, w)
    return Case("dense_pile", (rng.random((h, w)) < 0.7) & (y >= h // 3), {"sliding": True})


def resting_pile(w=64, h=40) -> Case:
    """Loose sand that settles under the rest rule, is blown up at step 130 and settles again."""
    rng = np.random.default_rng(3)
    y, x = _rows(h, w)
    mask = (rng.random((h, w)) < 0.6) & (y >= h // 4) & (np.abs(x - w // 2) < w // 4)
    return Case("resting_pile", mask, {"sliding": True, "resting": True},
                explosions={130: [(w * 0.4, h * 0.9, 900.0, 14.0)]})


def streams(w=48, h=24) -> Case:
    """Two dense streams fired head-on (the original's walls-in-mid-air case)."""
    y, x = _rows(h, w)
    mask = (np.abs(y - h // 2) < 5) & ((x < w // 3) | (x >= w - w // 3))
    speed = np.zeros((h, w, 2), np.float32)
    speed[..., 0] = np.where(x < w // 2, 200.0, -200.0)
    return Case("streams", mask, {"gravity": (0.0, 0.0)}, speed)


def exploded_box(w=40, h=32) -> Case:
    return Case("exploded_box", np.ones((h, w), bool) & (_rows(h, w)[0] >= 4),
                {"gravity": (0.0, 120.0)}, explosions={3: [(w / 2, h * 0.6, 5000.0, 30.0)]})


def full_canvas(w=24, h=20) -> Case:
    return Case("full", np.ones((h, w), bool), explosions={0: [(w / 2, h / 2, 400.0, 12.0)]})


def empty_canvas(w=24, h=20) -> Case:
    return Case("empty", np.zeros((h, w), bool))


def one_by_one() -> Case:
    return Case("1x1", np.ones((1, 1), bool), explosions={0: [(0.0, 0.0, 1000.0, 5.0)]})


def one_by_n(n=40) -> Case:
    mask = np.zeros((1, n), bool)
    mask[0, ::3] = True
    return Case("1xN", mask, {"gravity": (150.0, 0.0)})


def n_by_one(n=40) -> Case:
    mask = np.zeros((n, 1), bool)
    mask[::2, 0] = True
    return Case("Nx1", mask)


def wall_at_max_speed(w=40, h=16) -> Case:
    """A one-pixel wall of particles hit by a block moving at max speed."""
    y, x = _rows(h, w)
    wall = x == w // 2
    block = (x >= 4) & (x < 14) & (y >= 3) & (y < h - 3)
    speed = np.zeros((h, w, 2), np.float32)
    speed[..., 0] = np.where(block, 239.9, 0.0)
    return Case("wall", wall | block, {"gravity": (0.0, 0.0)}, speed)


def borders_case(kind: str, w=32, h=28) -> Case:
    """Particles thrown at every side at max speed."""
    y, x = _rows(h, w)
    mask = (np.abs(x - w // 2) < 6) & (np.abs(y - h // 2) < 6)
    speed = np.zeros((h, w, 2), np.float32)
    speed[..., 0] = np.sign(x - w / 2 + 0.5) * 160.0
    speed[..., 1] = np.sign(y - h / 2 + 0.5) * 160.0
    return Case(f"borders_{kind}", mask, {"gravity": (0.0, 0.0), "borders": (kind,) * 4, "bounce": 0.8},
                speed, closed=kind != "open")


def wall_cells(w: int, h: int) -> np.ndarray:
    """Walls of every shape the rule meets: a shelf, a line on the diagonal (one pixel thick: sand
    must not slip between its cells), a shallow slope, a block and a one-pixel post."""
    y, x = _rows(h, w)
    walls = (y == h // 2) & (x >= 2) & (x < w // 2)
    walls |= (x + y == w + h // 3) & (y > h // 3) & (y < h - 2)
    walls |= (y == h - 4 - (x - w // 4) // 2) & (x > 3) & (x < w // 2)
    walls |= (x >= w // 2) & (x < w // 2 + 4) & (y >= 6) & (y < 10)
    walls[h // 4, w - 6] = True
    return walls


def walled_heap(w=64, h=48, **config) -> Case:
    """Sand falling onto walls of every shape (wall_cells), some of it set on by the walls (it
    moves off), blown up at step 120 and falling again."""
    rng = np.random.default_rng(4)
    y, x = _rows(h, w)
    mask = (rng.random((h, w)) < 0.7) & (y < h // 3) & (x > 4)
    return Case("walled_heap", mask, {"sliding": True, "resting": True, **config},
                explosions={120: [(w * 0.3, h * 0.45, 700.0, 12.0)]}, walls=wall_cells(w, h))


def reposing_pile(w=64, h=40, angle=25.0) -> Case:
    """resting_pile with an angle of repose, under gravity a little off "down" (its steps sideways
    go both ways), blown up and settling again."""
    case = resting_pile(w, h)
    return replace(case, name="reposing_pile", config={**case.config, "repose_angle": angle, "gravity": (-70.0, 290.0)})


def walled_reposing_heap(w=64, h=48) -> Case:
    """walled_heap with an angle of repose: its walls shed what is steeper than it."""
    return replace(walled_heap(w, h, repose_angle=33.0), name="walled_reposing_heap")


#: gravity turned 35° off "down" (toward +x), past the climbing cases' angle of repose
CLIMB_GRAVITY = (300.0 * float(np.sin(np.radians(35.0))), 300.0 * float(np.cos(np.radians(35.0))))


def climbing_pile(w=64, h=40) -> Case:
    """resting_pile with an angle of repose of 20° under gravity turned 35° off "down": on the side it
    leans to the threshold lies below the grid's axis, so sand climbs the grid's steps there."""
    case = resting_pile(w, h)
    return replace(case, name="climbing_pile", config={**case.config, "repose_angle": 20.0, "gravity": CLIMB_GRAVITY})


def diagonal_climbing_pile(w=64, h=40) -> Case:
    """climbing_pile under gravity along the grid's diagonal (|gx| = |gy|: every move it makes is
    diagonal, and a blocked one takes the rules of its major move)."""
    g = 300.0 / float(np.sqrt(2.0))
    return replace(climbing_pile(w, h), name="diagonal_climbing_pile",
                   config={**climbing_pile(w, h).config, "gravity": (g, g)})


def walled_climbing_heap(w=64, h=48) -> Case:
    """walled_heap as climbing_pile has it: sand climbing toward walls and between them."""
    return replace(walled_heap(w, h, repose_angle=20.0, gravity=CLIMB_GRAVITY), name="walled_climbing_heap")


def mixed_materials_pile(w=64, h=40) -> Case:
    """reposing_pile of two materials of opposite angles mixed at random (by colour: about half the
    colours unique_colours gives are in the box), 15° and 45°."""
    gravel = Material("gravel", 45.0, ((0, 0, 0), (255, 255, 127)))
    case = reposing_pile(w, h, angle=15.0)
    return replace(case, name="mixed_materials_pile", config={**case.config, "materials": (gravel,)})


INVARIANT_CASES = [dense_pile(), resting_pile(), streams(), exploded_box(), full_canvas(), empty_canvas(),
                   one_by_one(), one_by_n(), n_by_one(), wall_at_max_speed(),
                   borders_case("closed"), borders_case("bounce"), borders_case("open"), walled_heap(),
                   reposing_pile(), walled_reposing_heap(), mixed_materials_pile(), climbing_pile(),
                   diagonal_climbing_pile(), walled_climbing_heap()]


class InvariantChecker:
    """Asserts DESIGN.md §2's invariants after every step (through InvariantMonitor)."""

    def __init__(self, sim: Simulation, closed: bool):
        self.monitor = InvariantMonitor(sim, closed)

    def check(self, label: str) -> None:
        self.monitor.check()
        assert not self.monitor.failures, f"{label}: {self.monitor.failures}"


def run_case(case: Case, sim: Simulation, steps: int, checker: InvariantChecker | None = None) -> None:
    for i in range(steps):
        for e in case.explosions.get(i, []):
            sim.explode(*e)
        sim.step()
        if checker is not None:
            checker.check(f"{case.name} step {i}")
