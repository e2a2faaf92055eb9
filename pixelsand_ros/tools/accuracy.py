"""Error against run time: reference cases with exact answers, run over the
settings that trade accuracy for time (``pixelsand accuracy``).

A particle's position is its pixel centre plus its sub-pixel move
accumulator, so it can be compared with the continuous answer to a fraction
of a pixel. Run time is wall time per simulated second, including one image
readback per frame as a display would do.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import numpy as np

from ..config import BACKENDS
from .invariants import tracked, unique_colours
from ..simulation import SimConfig, Simulation

TIMES = (0.25, 0.5, 0.75, 1.0)       # simulated seconds at which errors are measured
MAX_SPEEDS = (120.0, 240.0, 480.0, 960.0)
PRECISIONS = ("float", "rgba8")
STEPS_PER_FRAME = (1, 8, 64)
DEFAULT = {"precision": "float", "max_speed": 240.0}   # the library's defaults
#: documented bound on the position error of the default setting after 1 s (px),
#: held by the test suite for every case that has an exact position
DEFAULT_POSITION_BOUND_PX = 1.0
#: and on its velocity error (px/s), for every case
DEFAULT_VELOCITY_BOUND = 2.0
#: the default setting's position error after 1 s in free fall and in flight (px): float rounding
BALLISTIC_POSITION_BOUND_PX = 0.01


@dataclass(frozen=True)
class Setting:
    """One point of the sweep."""

    precision: str
    max_speed: float
    steps_per_frame: int
    backend: str

    @property
    def label(self) -> str:
        return f"{self.backend} {self.precision} v{self.max_speed:g} spf{self.steps_per_frame}"


@dataclass(frozen=True)
class Case:
    """Particles with initial speeds on an empty canvas, and their exact motion.

    ``exact`` maps a time t to (positions, velocities), each Nx2 in px and px/s,
    in the order of the particles' initial positions (row-major); positions
    may be None where the model has no exact position (after collisions).
    """

    name: str
    description: str
    width: int
    height: int
    start: np.ndarray                 # Nx2 pixel indices (x, y)
    speed: np.ndarray                 # Nx2 px/s
    exact: Callable[[float], tuple[np.ndarray | None, np.ndarray]]
    gravity: tuple[float, float] = (0.0, 0.0)
    transfer_ratio: float = 0.4
    explosion: tuple[float, float, float, float] | None = None
    times: tuple[float, ...] = TIMES


def _row_major(pts: np.ndarray) -> np.ndarray:
    """Unique (x, y) points in row-major order: the order unique_colours numbers them."""
    pts = np.unique(np.asarray(pts, np.int64), axis=0)
    return pts[np.lexsort((pts[:, 0], pts[:, 1]))]


def _grid(xs: Iterable[int], ys: Iterable[int]) -> np.ndarray:
    return _row_major([(x, y) for y in ys for x in xs])


def _centres(start: np.ndarray) -> np.ndarray:
    return start.astype(np.float64) + 0.5


def free_fall() -> Case:
    start = _grid(range(6, 60, 9), range(8, 40, 8))
    g = 200.0
    c = _centres(start)
    return Case("free_fall", "sparse cloud falling from rest, g = 200 px/s²", 64, 170, start,
                np.zeros_like(c), lambda t: (c + [0.0, g * t * t / 2], np.tile([0.0, g * t], (len(c), 1))),
                gravity=(0.0, g))


def projectile() -> Case:
    start = _grid(range(10, 40, 10), range(130, 160, 10))
    v0, g = np.array([60.0, -120.0]), np.array([0.0, 200.0])
    c = _centres(start)
    return Case("projectile", "thrown at (60, -120) px/s under g = 200 px/s²", 160, 200, start,
                np.tile(v0, (len(c), 1)), lambda t: (c + v0 * t + g * t * t / 2, np.tile(v0 + g * t, (len(c), 1))),
                gravity=(0.0, 200.0))


def drift() -> Case:
    start = _grid(range(4, 20, 8), range(6, 60, 9))
    a = np.array([150.0, 0.0])
    c = _centres(start)
    return Case("drift", "drift from rest under a constant wind of 150 px/s²", 120, 64, start,
                np.zeros_like(c), lambda t: (c + a * t * t / 2, np.tile(a * t, (len(c), 1))),
                gravity=(150.0, 0.0))


def explosion() -> Case:
    cx = cy = 128.0
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    radii = np.where(np.arange(24) % 2 == 0, 10.0, 22.0)
    start = _row_major(np.stack([np.floor(cx + radii * np.cos(angles)), np.floor(cy + radii * np.sin(angles))], -1))
    strength, radius = 100.0, 50.0
    c = _centres(start)
    d = np.hypot(*(c - [cx, cy]).T)
    v0 = ((1 - d / radius) * strength)[:, None] * (c - [cx, cy]) / d[:, None]
    return Case("explosion", "radial flight after an explosion (strength 100 px/s, radius 50 px)", 256, 256,
                start, np.zeros_like(c), lambda t: (c + v0 * t, v0), explosion=(cx, cy, strength, radius))


def collision() -> Case:
    """A moves into B at rest; blocked moves pass transfer_ratio of the speed,
    again and again while A is faster, which the ratio alone predicts."""
    start = np.array([[20, 4], [30, 4]], np.int64)
    v, r = 100.0, 0.4
    a, b = v, 0.0
    while a > b:
        t = r * a
        a, b = a - t, b + t
    final = np.array([[a, 0.0], [b, 0.0]])
    return Case("collision", f"head-on: A at {v:g} px/s into B at rest, transfer ratio {r:g}", 140, 8, start,
                np.array([[v, 0.0], [0.0, 0.0]]), lambda t: (None, final), transfer_ratio=r, times=(1.0,))


CASES: dict[str, Callable[[], Case]] = {f.__name__: f for f in (free_fall, projectile, drift, explosion, collision)}


def settings(quick: bool = False, backends: Iterable[str] = BACKENDS) -> list[Setting]:
    """The sweep. The reference (slow, and with the same error as the others) runs one frame size."""
    if quick:
        return [Setting(p, 240.0, 8, b) for p in PRECISIONS for b in backends]
    out = []
    for precision, max_speed in itertools.product(PRECISIONS, MAX_SPEEDS):
        for backend in backends:
            for spf in (STEPS_PER_FRAME if backend != "numpy" else (8,)):
                out.append(Setting(precision, max_speed, spf, backend))
    return out


@dataclass
class Result:
    case: str
    setting: Setting
    seconds_per_sim_second: float
    pos_rms: float | None
    pos_max: float | None
    vel_rms: float
    vel_max: float
    pos_at_1s_max: float | None
    pareto: bool = False
    lost: int = 0

    def row(self) -> dict:
        d = asdict(self)
        d["setting"] = asdict(self.setting)
        return d


def _measure(sim: Simulation, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions (pixel centre + move) and speeds of the n tracked particles, by id."""
    _, xs, ys = tracked(sim.read_image())
    move, speed = sim.read_move(), sim.read_speed()
    pos = np.stack([xs + 0.5 + move[ys, xs, 0], ys + 0.5 + move[ys, xs, 1]], -1).astype(np.float64)
    return pos[:n], speed[ys, xs].astype(np.float64)[:n]


def run(case: Case, setting: Setting) -> Result:
    """Run one case at one setting; errors against the exact answer, and the run time."""
    mask = np.zeros((case.height, case.width), bool)
    mask[case.start[:, 1], case.start[:, 0]] = True
    speed = np.zeros((case.height, case.width, 2), np.float32)
    speed[case.start[:, 1], case.start[:, 0]] = case.speed
    # initial speeds above a small max_speed are clamped, as the model would
    mag = np.hypot(speed[..., 0], speed[..., 1])
    over = mag > setting.max_speed
    speed[over] *= (setting.max_speed / mag[over])[:, None] * (1 - 1e-6)
    cfg = SimConfig(width=case.width, height=case.height, max_speed=setting.max_speed,
                    precision=setting.precision, gravity=case.gravity, transfer_ratio=case.transfer_ratio,
                    seed=1, backend=setting.backend)
    pos_err, vel_err, pos_1s = [], [], None
    n = len(case.start)
    wall = 0.0
    with Simulation(cfg) as sim:
        sim.load_image(unique_colours(mask), speed)
        if case.explosion:
            sim.explode(*case.explosion)
        for t in case.times:
            target = round(t * setting.max_speed)
            started = time.perf_counter()
            while sim.steps < target:
                sim.step(min(setting.steps_per_frame, target - sim.steps))
                sim.read_image()          # what a display pays per frame
            wall += time.perf_counter() - started
            pos, vel = _measure(sim, n)
            lost = n - len(pos)
            exact_pos, exact_vel = case.exact(t)
            vel_err.append(np.hypot(*(vel - exact_vel[:len(vel)]).T))
            if exact_pos is not None:
                err = np.hypot(*(pos - exact_pos[:len(pos)]).T)
                pos_err.append(err)
                if t == 1.0:
                    pos_1s = float(err.max())
    pos_all = np.concatenate(pos_err) if pos_err else None
    vel_all = np.concatenate(vel_err)
    return Result(case.name, setting, wall / case.times[-1],
                  None if pos_all is None else float(np.sqrt((pos_all ** 2).mean())),
                  None if pos_all is None else float(pos_all.max()),
                  float(np.sqrt((vel_all ** 2).mean())), float(vel_all.max()), pos_1s, lost=lost)


def mark_pareto(results: list[Result]) -> None:
    """Mark, per case, the results no other result beats on both error and time.

    The error is the RMS position error, or the RMS velocity error where the
    case has no exact position.
    """
    for case in {r.case for r in results}:
        rows = [r for r in results if r.case == case]
        for r in rows:
            e = _error(r)
            r.pareto = not any(_error(o) <= e and o.seconds_per_sim_second <= r.seconds_per_sim_second
                               and (_error(o) < e or o.seconds_per_sim_second < r.seconds_per_sim_second)
                               for o in rows)


def _error(r: Result) -> float:
    return r.pos_rms if r.pos_rms is not None else r.vel_rms


def sweep(quick: bool = False, cases: Iterable[str] | None = None, backends=BACKENDS,
          progress: Callable[[int, int, str], None] | None = None) -> list[Result]:
    """Run every case at every setting (``quick``: the default setting on both precisions)."""
    chosen = [CASES[name]() for name in (cases or CASES)]
    plan = [(c, s) for c in chosen for s in settings(quick, backends)]
    results = []
    for i, (case, setting) in enumerate(plan):
        if progress:
            progress(i, len(plan), f"{case.name}: {setting.label}")
        results.append(run(case, setting))
    if progress:
        progress(len(plan), len(plan), "done")
    mark_pareto(results)
    return results


def default_result(results: list[Result], case: str, backend: str = "gl") -> Result | None:
    """The result of the default setting for a case."""
    for r in results:
        s = r.setting
        if (r.case == case and s.backend == backend and s.precision == DEFAULT["precision"]
                and s.max_speed == DEFAULT["max_speed"]):
            return r
    return None


# -- writing the report -----------------------------------------------------------
def _fmt(x: float | None, digits: int = 3) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def markdown_table(results: list[Result], case: str) -> str:
    rows = sorted((r for r in results if r.case == case), key=lambda r: r.seconds_per_sim_second)
    lines = ["| backend | precision | max_speed | steps/frame | s per sim s | pos RMS px | pos max px | "
             "vel RMS px/s | vel max px/s | Pareto |", "|" + " --- |" * 10]
    for r in rows:
        s = r.setting
        lines.append(f"| {s.backend} | {s.precision} | {s.max_speed:g} | {s.steps_per_frame} | "
                     f"{r.seconds_per_sim_second:.4f} | {_fmt(r.pos_rms)} | {_fmt(r.pos_max)} | "
                     f"{_fmt(r.vel_rms)} | {_fmt(r.vel_max)} | {'**yes**' if r.pareto else ''} |")
    return "\n".join(lines)


def pareto_line(results: list[Result], case: str) -> str:
    front = sorted((r for r in results if r.case == case and r.pareto), key=lambda r: r.seconds_per_sim_second)
    return "; ".join(f"{r.setting.label}: {_fmt(_error(r))} in {r.seconds_per_sim_second:.3g} s" for r in front)


def plot(results: list[Result], path) -> None:
    """Log-log error against run time, one panel per case, Pareto front drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = list(dict.fromkeys(r.case for r in results))
    cols = min(3, len(cases))
    fig, axes = plt.subplots(math.ceil(len(cases) / cols), cols, figsize=(5 * cols, 4 * math.ceil(len(cases) / cols)),
                             squeeze=False)
    styles = {("gl", "float"): ("tab:blue", "o"), ("gl", "rgba8"): ("tab:orange", "s"),
              ("cpu", "float"): ("tab:purple", "D"), ("cpu", "rgba8"): ("tab:brown", "P"),
              ("numpy", "float"): ("tab:green", "^"), ("numpy", "rgba8"): ("tab:red", "v")}
    for ax, case in zip(axes.flat, cases):
        rows = [r for r in results if r.case == case]
        for (backend, precision), (colour, marker) in styles.items():
            pts = [(r.seconds_per_sim_second, max(_error(r), 1e-6)) for r in rows
                   if r.setting.backend == backend and r.setting.precision == precision]
            if pts:
                ax.scatter(*zip(*pts), c=colour, marker=marker, label=f"{backend} {precision}", alpha=0.8)
        front = sorted((r.seconds_per_sim_second, max(_error(r), 1e-6)) for r in rows if r.pareto)
        ax.plot(*zip(*front), "k--", lw=1, label="Pareto front")
        for r in rows:
            if r.pareto:
                ax.annotate(f"v{r.setting.max_speed:g}", (r.seconds_per_sim_second, max(_error(r), 1e-6)),
                            fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("run time per simulated second (s)")
        ax.set_ylabel("RMS position error (px)" if rows[0].pos_rms is not None else "RMS velocity error (px/s)")
        ax.set_title(case)
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
