"""Stiff and extreme cases, every invariant checked after every step
(``pixelsand stability``).

Each case says what the simulation did with its input: ran (and clamped what
it had to), or refused it with which error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..config import SimConfig
from ..materials import Material
from ..model import REPOSE_RANGE
from ..validate import MAX_SPEED_RANGE
from .invariants import INVARIANTS, InvariantMonitor, unique_colours
from ..simulation import Simulation


@dataclass(frozen=True)
class StabilityCase:
    """A canvas and inputs to run for ``steps`` steps (``quick_steps`` in the fast subset)."""

    name: str
    group: str
    description: str
    config: dict
    mask: Callable[[int, int], np.ndarray]
    steps: int
    quick_steps: int
    speed: Callable[[int, int], np.ndarray] | None = None
    explosions: dict[int, list] = field(default_factory=dict)   # step → [(x, y, strength, radius)]
    gravity_at: dict[int, tuple] = field(default_factory=dict)  # step → the gravity from then on (configure)
    check_every: int = 1
    frame: float | None = None            # run through advance(frame) instead of step(): the catch-up cap
    quick: bool = True                    # part of the fast subset
    closed: bool = True


def _dense(w, h):
    rng = np.random.default_rng(3)
    return (rng.random((h, w)) < 0.6) & (np.arange(h)[:, None] >= h // 3)


def _full(w, h):
    return np.ones((h, w), bool)


def _empty(w, h):
    return np.zeros((h, w), bool)


def _one(w, h):
    m = np.zeros((h, w), bool)
    m[h // 2, w // 2] = True
    return m


def _block(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return (np.abs(x - w // 2) < max(1, w // 5)) & (np.abs(y - h // 2) < max(1, h // 5))


def _top_particle(w, h):
    m = np.zeros((h, w), bool)
    m[2, w // 2] = True
    return m


def _sparse(w, h):
    m = np.zeros((h, w), bool)
    m[::3, ::5] = True
    return m


def _streams(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return (np.abs(y - h // 2) < h // 4) & ((x < w // 3) | (x >= w - w // 3))


def _streams_speed(max_speed):
    def speed(w, h):
        v = np.zeros((h, w, 2), np.float32)
        v[..., 0] = np.where(np.arange(w)[None, :] < w // 2, 1.0, -1.0) * max_speed * 0.999
        return v
    return speed


def _outward(max_speed):
    def speed(w, h):
        y, x = np.mgrid[0:h, 0:w]
        v = np.stack([np.sign(x - w / 2 + 0.5), np.sign(y - h / 2 + 0.5)], -1) * max_speed * 0.7
        return v.astype(np.float32)
    return speed


def _drift(px_per_step, max_speed):
    def speed(w, h):
        return np.full((h, w, 2), (px_per_step * max_speed, 0.0), np.float32)
    return speed


NO_GRAVITY = {"gravity": (0.0, 0.0)}


def _quarter_turn(i: int) -> tuple[float, float]:
    """Gravity of 300 px/s² turned by i quarter turns from "down"."""
    return ((0.0, 300.0), (300.0, 0.0), (0.0, -300.0), (-300.0, 0.0))[i % 4]

def _leaning(i: int, degrees: float = 20.0) -> tuple[float, float]:
    """Gravity of 300 px/s² turned ``degrees`` off "down" and off "right", one way and the other, by turns."""
    turn = math.radians((-degrees, degrees, 90.0 - degrees, 90.0 + degrees)[i % 4])
    return (300.0 * math.sin(turn), 300.0 * math.cos(turn))


CASES: list[StabilityCase] = [
    # -- stiff ---------------------------------------------------------------------
    StabilityCase("gravity 1e6, max_speed 50", "stiff", "20 000 px/s of gravity per step against a 50 px/s bound",
                  {"width": 64, "height": 64, "max_speed": 50.0, "gravity": (0.0, 1e6), "sliding": True},
                  _dense, 300, 60),
    StabilityCase("explosion 1e6, radius > canvas", "stiff", "strength 1e6 px/s, radius 1000 px, packed box",
                  {"width": 64, "height": 48}, _full, 200, 40, explosions={0: [(32.0, 24.0, 1e6, 1000.0)]}),
    StabilityCase("transfer ratio 0", "stiff", "dense streams head-on, no speed passed on",
                  {"width": 96, "height": 32, "transfer_ratio": 0.0, **NO_GRAVITY}, _streams, 300, 60,
                  speed=_streams_speed(240.0)),
    StabilityCase("transfer ratio 1", "stiff", "dense streams head-on, all speed passed on",
                  {"width": 96, "height": 32, "transfer_ratio": 1.0, **NO_GRAVITY}, _streams, 300, 60,
                  speed=_streams_speed(240.0)),
    StabilityCase("bounce 0", "stiff", "a block thrown at bounce walls that absorb everything",
                  {"width": 48, "height": 40, "borders": ("bounce",) * 4, "bounce": 0.0, **NO_GRAVITY}, _block,
                  300, 60, speed=_outward(240.0)),
    StabilityCase("bounce 1", "stiff", "a block thrown at perfectly elastic walls",
                  {"width": 48, "height": 40, "borders": ("bounce",) * 4, "bounce": 1.0, **NO_GRAVITY}, _block,
                  300, 60, speed=_outward(240.0)),
    StabilityCase("max_speed smallest", "stiff", f"max_speed {MAX_SPEED_RANGE[0]:g} px/s: one step is a second",
                  {"width": 48, "height": 48, "max_speed": MAX_SPEED_RANGE[0], "sliding": True}, _dense, 200, 40),
    StabilityCase("max_speed largest", "stiff", f"max_speed {MAX_SPEED_RANGE[1]:g} px/s, gravity 300 px/s²",
                  {"width": 48, "height": 48, "max_speed": MAX_SPEED_RANGE[1], "sliding": True}, _dense, 300, 60,
                  explosions={0: [(24.0, 30.0, 5e4, 20.0)]}),
    StabilityCase("rest rule, gravity 1e6", "stiff", "resting sand under 20 000 px/s of gravity per step, bound 50",
                  {"width": 64, "height": 64, "max_speed": 50.0, "gravity": (0.0, 1e6), "sliding": True,
                   "resting": True}, _dense, 300, 60),
    StabilityCase("rest rule, blast into settling sand", "stiff", "strength 1e5 px/s into a pile coming to rest",
                  {"width": 64, "height": 48, "sliding": True, "resting": True}, _dense, 400, 80,
                  explosions={40: [(32.0, 40.0, 1e5, 30.0)]}),
    StabilityCase("repose 15°, blast into settling sand", "stiff", "the shallowest angle of repose, a heap "
                  "blown up while it slumps", {"width": 96, "height": 48, "sliding": True, "resting": True,
                                               "repose_angle": REPOSE_RANGE[0]}, _dense, 600, 120,
                  explosions={60: [(48.0, 40.0, 1e5, 30.0)]}),
    StabilityCase("repose 45°, gravity 1e6", "stiff", "the steepest angle of repose under 20 000 px/s of gravity "
                  "per step, bound 50", {"width": 64, "height": 64, "max_speed": 50.0, "gravity": (0.0, 1e6),
                                         "sliding": True, "resting": True, "repose_angle": REPOSE_RANGE[1]},
                  _dense, 300, 60),
    StabilityCase("materials of opposite angles mixed", "stiff", "sand at 15° and gravel at 45° mixed at random "
                  "in one pile, blown up while it slumps",
                  {"width": 96, "height": 48, "sliding": True, "resting": True, "repose_angle": REPOSE_RANGE[0],
                   "materials": (Material("gravel", REPOSE_RANGE[1], ((0, 0, 0), (255, 255, 127))),)},
                  _dense, 600, 120, explosions={60: [(48.0, 40.0, 3000.0, 20.0)]}),
    StabilityCase("repose 30°, gravity turned every 0.1 s", "stiff", "a heap slumping at 30° while gravity "
                  "turns a quarter every 24 steps", {"width": 64, "height": 64, "sliding": True, "resting": True,
                                                      "repose_angle": 30.0}, _dense, 480, 120,
                  gravity_at={24 * i: _quarter_turn(i) for i in range(20)}),
    StabilityCase("repose 30°, gravity turned 20° off the axes every 0.1 s", "stiff", "a heap slumping at 30° "
                  "while gravity leans 20° one way and the other off \"down\" and \"right\" by turns (the tilted "
                  "thresholds)", {"width": 64, "height": 64, "sliding": True, "resting": True, "repose_angle": 30.0},
                  _dense, 480, 120, gravity_at={24 * i: _leaning(i) for i in range(20)}),
    StabilityCase("repose 15°, gravity turned 40° off the axes every 0.1 s", "stiff", "a heap slumping at 15° "
                  "while gravity leans 40° one way and the other off \"down\" and \"right\" by turns (past the "
                  "angle: sand climbs the grid's steps)", {"width": 64, "height": 64, "sliding": True, "resting": True,
                                                            "repose_angle": REPOSE_RANGE[0]},
                  _dense, 480, 120, gravity_at={24 * i: _leaning(i, 40.0) for i in range(20)}),
    StabilityCase("frame 100x too long", "stiff", "a 3.3 s frame at max_substeps_per_frame 16: capped, time dropped",
                  {"width": 64, "height": 48, "sliding": True}, _dense, 16, 16, frame=100 / 30),
    # -- extreme -----------------------------------------------------------------
    StabilityCase("1x1", "extreme", "one pixel, one particle, exploded", {"width": 1, "height": 1}, _full, 200, 40,
                  explosions={0: [(0.0, 0.0, 1e3, 5.0)]}),
    StabilityCase("1x4096", "extreme", "one row, sand pushed sideways", {"width": 4096, "height": 1,
                  "gravity": (300.0, 0.0)}, _sparse, 200, 30),
    StabilityCase("4096x1", "extreme", "one column, sand falling", {"width": 1, "height": 4096}, _sparse, 200, 30),
    StabilityCase("100% full", "extreme", "every pixel a particle, exploded under gravity",
                  {"width": 64, "height": 48}, _full, 200, 40, explosions={5: [(32.0, 24.0, 600.0, 20.0)]}),
    StabilityCase("empty", "extreme", "no particle at all", {"width": 64, "height": 48}, _empty, 200, 40),
    StabilityCase("single particle", "extreme", "one particle falling", {"width": 32, "height": 200}, _one, 400, 60),
    StabilityCase("borders closed", "extreme", "a block thrown at closed walls",
                  {"width": 48, "height": 40, **NO_GRAVITY}, _block, 300, 60, speed=_outward(240.0)),
    StabilityCase("borders open", "extreme", "a block thrown out through open sides",
                  {"width": 48, "height": 40, "borders": ("open",) * 4, **NO_GRAVITY}, _block, 300, 60,
                  speed=_outward(240.0), closed=False),
    StabilityCase("borders bounce", "extreme", "a block thrown at bounce walls (0.5)",
                  {"width": 48, "height": 40, "borders": ("bounce",) * 4, **NO_GRAVITY}, _block, 300, 60,
                  speed=_outward(240.0)),
    StabilityCase("streams head-on", "extreme", "two dense streams at max speed into each other",
                  {"width": 128, "height": 48, **NO_GRAVITY}, _streams, 300, 60, speed=_streams_speed(240.0)),
    StabilityCase("full box exploded", "extreme", "a packed box exploded from its centre",
                  {"width": 64, "height": 64, **NO_GRAVITY}, _full, 300, 60,
                  explosions={0: [(32.0, 32.0, 2000.0, 40.0)]}),
    StabilityCase("5000 explosions in a frame", "extreme", "5000 explosions queued for one step",
                  {"width": 128, "height": 96, "sliding": True}, _dense, 100, 20,
                  explosions={0: [(float(i * 37 % 128), float(i * 53 % 96), 500.0, 12.0) for i in range(5000)]}),
    StabilityCase("4096x4096 half full", "extreme", "a large canvas (checked on 20 steps)",
                  {"width": 4096, "height": 4096}, lambda w, h: _dense(w, h) & (np.arange(w)[None, :] % 2 == 0),
                  20, 2, quick=False),
    # -- precision -----------------------------------------------------------------
    StabilityCase("rgba8 sub-quantum gravity", "precision", "10 px/s² at max_speed 500: 0.005 speed codes a step",
                  {"width": 8, "height": 64, "max_speed": 500.0, "precision": "rgba8", "gravity": (0.0, 10.0)},
                  _top_particle, 1000, 1000),
    StabilityCase("float after 1e6 steps", "precision", "0.001 px a step for 10⁶ steps (checked every 1000)",
                  {"width": 1200, "height": 1, **NO_GRAVITY},
                  lambda w, h: np.arange(w)[None, :] == 50, 1_000_000, 20_000, speed=_drift(0.001, 240.0),
                  check_every=1000),
]

#: Inputs the simulation must refuse: (name, config, what must be in the error)
REFUSED = [
    ("max_speed below the smallest", {"max_speed": MAX_SPEED_RANGE[0] / 2}, "max_speed"),
    ("max_speed above the largest", {"max_speed": MAX_SPEED_RANGE[1] * 10}, "max_speed"),
    ("gravity 1e10", {"gravity": (0.0, 1e10)}, "gravity"),
    ("NaN gravity", {"gravity": (math.nan, 0.0)}, "gravity"),
    ("transfer ratio 1.5", {"transfer_ratio": 1.5}, "transfer_ratio"),
    ("bounce 2", {"bounce": 2.0}, "bounce"),
    ("repose angle 10°", {"sliding": True, "resting": True, "repose_angle": 10.0}, "repose_angle"),
    ("repose angle without sliding", {"resting": True, "repose_angle": 30.0}, "needs sliding"),
]


@dataclass
class Outcome:
    name: str
    group: str
    description: str
    handling: str
    steps: int = 0
    invariants: dict = field(default_factory=dict)
    worst_speed: float = 0.0
    max_speed: float = 0.0
    worst_move: float = 0.0
    notes: str = ""

    @property
    def passed(self) -> bool:
        return all(v == "pass" for v in self.invariants.values())


def run_case(case: StabilityCase, quick: bool = False) -> Outcome:
    cfg = SimConfig(**{"seed": 5, **case.config})
    steps = case.quick_steps if quick else case.steps
    with Simulation(cfg) as sim:
        mask = case.mask(cfg.width, cfg.height)
        speed = case.speed(cfg.width, cfg.height) if case.speed else None
        if speed is not None:
            speed = np.where(mask[..., None], speed, 0).astype(np.float32)
        sim.load_image(unique_colours(mask), speed)
        monitor = InvariantMonitor(sim, case.closed)
        notes = []
        if case.frame is not None:
            result = sim.advance(case.frame, max_substeps=steps)
            notes.append(f"ran {result.steps} steps of {case.frame * cfg.max_speed:.0f} asked, "
                         f"dropped {result.dropped_s:.3f} s")
            monitor.check()
        else:
            done = 0
            while done < steps:
                for e in case.explosions.get(done, []):
                    sim.explode(*e)
                if done in case.gravity_at:
                    sim.configure(gravity=case.gravity_at[done])
                # up to the next check, explosion or change of gravity in one call, so the steps run as one batch
                chunk = min(case.check_every - done % case.check_every, steps - done,
                            min((k - done for k in (*case.explosions, *case.gravity_at) if k > done), default=steps))
                sim.step(chunk)
                done += chunk
                if done % case.check_every == 0 or done == steps:
                    monitor.check()
        notes.extend(_case_notes(case, sim, mask, steps))
        clamped = monitor.worst_speed >= cfg.max_speed * 0.999
        handling = "ran; speeds clamped to max_speed" if clamped else "ran"
        return Outcome(case.name, case.group, case.description, handling, sim.steps, monitor.report(),
                       monitor.worst_speed, cfg.max_speed, monitor.worst_move, "; ".join(notes))


def _case_notes(case: StabilityCase, sim: Simulation, mask: np.ndarray, steps: int) -> list[str]:
    """What a case measures beyond the invariants."""
    if case.name == "rgba8 sub-quantum gravity":
        y0 = int(np.nonzero(mask)[0][0])
        y = int(np.nonzero(sim.read_image()[..., 3])[0][0])
        t = steps / sim.config.max_speed
        exact = 0.5 * sim.config.gravity[1] * t * t
        return [f"fell {y - y0} px in {t:g} s (exact {exact:.2f} px)"]
    if case.name == "float after 1e6 steps":
        x0 = int(np.nonzero(mask)[1][0]) + 0.5
        img = sim.read_image()
        x = int(np.nonzero(img[..., 3])[1][0])
        pos = x + 0.5 + float(sim.read_move()[0, x, 0])
        exact = x0 + float(np.float32(0.001 * 240.0) * np.float32(1 / 240.0)) * steps
        return [f"travelled {pos - x0:.4f} px, exact {exact - x0:.4f} px, drift {pos - exact:+.2e} px"]
    if not case.closed:
        return [f"{sim.particles_gone()} of {int(mask.sum())} left through open sides"]
    return []


def refused(name: str, changes: dict, word: str) -> Outcome:
    try:
        SimConfig(**changes)
    except ValueError as exc:
        ok = word in str(exc)
        return Outcome(name, "refused", f"SimConfig({', '.join(f'{k}={v!r}' for k, v in changes.items())})",
                       f"refused: {exc}", invariants={"refused with a clear error": "pass" if ok else "fail"})
    return Outcome(name, "refused", str(changes), "accepted", invariants={"refused with a clear error": "fail"})


def gl_limit_outcome() -> Outcome:
    """The largest canvas the GL context allows, its memory, and what is refused."""
    from ..backends.gl import max_texture_size
    side = max_texture_size()
    bytes_per_px = 4 * 2 + 16 * 2 + 1
    try:
        Simulation(SimConfig(width=side + 1, height=8, backend="gl"))
        verdict = "accepted"
    except ValueError as exc:
        verdict = f"refused: {exc}"
    with Simulation(SimConfig(width=side, height=4, backend="gl")) as sim:
        sim.load_image(unique_colours(_sparse(side, 4)))
        monitor = InvariantMonitor(sim)
        for _ in range(20):
            sim.step()
            monitor.check()
    return Outcome(f"largest side ({side})", "extreme",
                   f"GL_MAX_TEXTURE_SIZE {side}: ran {side}x4 for 20 steps; {side}x{side} would need "
                   f"{side * side * bytes_per_px / 2**30:.1f} GiB of GL memory in float mode",
                   f"{side + 1} wide {verdict}", 20, monitor.report(), monitor.worst_speed, sim.config.max_speed,
                   monitor.worst_move)


def run_all(quick: bool = False, progress: Callable[[int, int, str], None] | None = None) -> list[Outcome]:
    cases = [c for c in CASES if c.quick or not quick]
    total = len(cases) + len(REFUSED) + 1
    outcomes = []
    for i, case in enumerate(cases):
        if progress:
            progress(i, total, case.name)
        outcomes.append(run_case(case, quick))
    if progress:
        progress(len(cases), total, "largest canvas")
    outcomes.append(gl_limit_outcome())
    outcomes.extend(refused(*r) for r in REFUSED)
    if progress:
        progress(total, total, "done")
    return outcomes


def markdown(outcomes: list[Outcome]) -> str:
    """The report table: one row a case, one column an invariant."""
    head = "| group | case | what | handling | steps | " + " | ".join(INVARIANTS) + " | max \\|v\\| / bound | notes |"
    lines = [head, "|" + " --- |" * (len(INVARIANTS) + 7)]
    for o in outcomes:
        if o.group == "refused":
            cells = ["—"] * len(INVARIANTS)
            handling = ("✅ " if o.passed else "❌ ") + o.handling
        else:
            cells = ["✅" if o.invariants[k] == "pass" else "❌ " + o.invariants[k][6:] for k in INVARIANTS]
            handling = o.handling
        speed = f"{o.worst_speed:.4g} / {o.max_speed:g}" if o.max_speed else "—"
        lines.append(f"| {o.group} | {o.name} | {o.description} | {handling} | {o.steps} | "
                     + " | ".join(cells) + f" | {speed} | {o.notes} |")
    return "\n".join(lines)
