"""Granular behaviour against the setting: the angle a heap settles at (SimConfig.repose_angle).

- ``block_heap``: a block of sand released at once on a floor, under gravity turned by a multiple
  of 90°, stepped until nothing moves and turned back so that it lies on the floor;
- ``poured_heap``: sand poured from a point (an emitter a few pixels wide) onto a floor;
- ``blasted_heap``: the released heap after an explosion in its flank;
- ``turned_differences``: isotropy's turned-gravity check at an angle of repose;
- ``ramp``: a wall sloped at a given angle with a layer of sand on it: how much of the sand it sheds;
- ``flank_angles``: the two flanks' slopes of a heap (straight-line fits to its free surface).

- ``silo``: a flat-bottomed bin, or a mass-flow hopper (walls HOPPER_DEG from the horizontal),
  emptying through an orifice, and ``beverloo_fit``, the exponent of its flow against the orifice
  width (Beverloo's law: 1.5 in 2D).

The tests bound the angles by the setting (±2°); ``pixelsand accuracy`` reports all of them.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from scipy import ndimage

from ..images import sand
from ..scenes import Emitter, Scene, SceneRunner
from ..simulation import SimConfig, Simulation
from .invariants import tracked, unique_colours
from .isotropy import block_image, estimate, turned

SIZE = 160                 # px: the square canvas of the heaps
BLOCK = (68, 92, 108, 158)  # x0, x1, y0, y1 of the block released, px (1200 grains), in the "down" frame
GRAVITY = 300.0            # px/s²
SETTLE_CHUNK = 240         # steps between two looks at whether anything still moves
MAX_STEPS = 240 * 60       # at most a minute of simulated time


def config(angle: float, seed: int, backend: str = "cpu", gravity=(0.0, GRAVITY), **more) -> SimConfig:
    """Sand with sliding, the rest rule and the angle of repose ``angle`` (0: sliding alone)."""
    return SimConfig(width=SIZE, height=SIZE, seed=seed, backend=backend, sliding=True, resting=True,
                     gravity=gravity, repose_angle=angle, **more)


def settle(sim: Simulation, before=None) -> int:
    """Step ``sim`` until a chunk of steps leaves the image as it was (``before`` runs first in each
    chunk: an emitter, say), at most MAX_STEPS; returns the steps taken."""
    image, steps = sim.read_image(), 0
    while steps < MAX_STEPS:
        if before is not None:
            before()
        sim.step(SETTLE_CHUNK)
        steps += SETTLE_CHUNK
        now = sim.read_image()
        if before is None and np.array_equal(now, image):
            break
        image = now
    return steps


def block_heap(angle: float, seed: int, quarter_turns: int = 0, backend: str = "cpu") -> np.ndarray:
    """The heap BLOCK makes under gravity turned by ``quarter_turns`` × 90° (counter-clockwise on
    screen: 1 points to +x), turned back so that it lies on the floor: HxW bool."""
    image, gravity = turned(block_image(SIZE, BLOCK), quarter_turns, GRAVITY)
    with Simulation(config(angle, seed, backend, gravity)) as sim:
        sim.load_image(image)
        settle(sim)
        filled = sim.read_image()[..., 3] > 0
    return np.rot90(filled, -quarter_turns)


def poured_heap(angle: float, seed: int, grains: int = 1200, backend: str = "cpu") -> np.ndarray:
    """The heap sand poured from a point 4 px wide near the top makes: HxW bool."""
    rate = 200.0
    emitter = Emitter(rect=(0.49, 0.02, 0.51, 0.04), rate=rate, stop=grains / rate)
    scene = Scene(name="pour", config=config(angle, seed, backend), image="builtin:empty", emitters=(emitter,))
    with Simulation(scene.config) as sim:
        sim.load_image(np.zeros((SIZE, SIZE, 4), np.uint8))
        runner = SceneRunner(scene, sim)
        frame = 1 / 30
        while runner.scene_time < emitter.stop:
            runner.advance(frame)
        settle(sim)
        filled = sim.read_image()[..., 3] > 0
    return filled


def blasted_heap(angle: float, seed: int, backend: str = "cpu") -> np.ndarray:
    """The released block's heap blown up in its left flank (strength 1500 px/s, radius 30 px) once
    it has settled, stepped until nothing moves again: HxW bool."""
    with Simulation(config(angle, seed, backend)) as sim:
        sim.load_image(block_image(SIZE, BLOCK))
        settle(sim)
        sim.explode(BLOCK[0] - 10.0, SIZE - 4.0, 1500.0, 30.0)
        settle(sim)
        return sim.read_image()[..., 3] > 0


def tilted_heap(angle: float, seed: int, tilt_deg: float, backend: str = "cpu") -> np.ndarray:
    """A block of 1200 grains released onto a wall floor perpendicular to gravity, gravity turned
    ``tilt_deg`` off "down" toward +x (not a multiple of 90°: off the grid's axes), the settled heap
    turned back so that gravity points down, cut at the floor: bool, rows above the floor."""
    n, tilt = TILT_SIZE, math.radians(tilt_deg)
    y, x = np.mgrid[0:n, 0:n] + 0.5 - n / 2
    along, across = x * math.sin(tilt) + y * math.cos(tilt), x * math.cos(tilt) - y * math.sin(tilt)
    floor = along >= 60
    block = (along >= -20) & (along < 30) & (np.abs(across) < 12)
    gravity = (GRAVITY * math.sin(tilt), GRAVITY * math.cos(tilt))
    filled = settled_among(floor, block, replace(config(angle, seed, backend, gravity, walls=True), width=n, height=n))

    def back(mask):
        return ndimage.rotate(mask.astype(np.uint8), -tilt_deg, reshape=False, order=0) > 0
    floor_row = int(np.median(np.argmax(back(floor)[:, n // 2 - 40:n // 2 + 40], axis=0)))
    return back(filled)[:floor_row]


def tilted_flanks(angle: float, tilt_deg: float) -> dict:
    """The two flanks of :func:`tilted_heap` over TILT_SEEDS seeds: the left one's and the right one's
    (the side gravity leans to) estimates, degrees."""
    flanks = [flank_angles(tilted_heap(angle, seed, tilt_deg)) for seed in range(TILT_SEEDS)]
    return {"left": _estimate_row([left for left, _ in flanks]), "right": _estimate_row([right for _, right in flanks])}


def turned_differences(angle: float, seeds: int) -> dict:
    """isotropy.turned_heaps at an angle of repose: per quarter turn, the mean |column height
    difference| between the released block's heap under turned gravity (turned back) and under
    gravity down, seed for seed, against the same between two seeds under gravity down (what chance
    alone makes), px."""
    down = [column_heights(block_heap(angle, s)) for s in range(2 * seeds)]
    out = {"two_seeds_px": _estimate_row([np.abs(a - b).mean() for a, b in zip(down[:seeds], down[seeds:])])}
    for q in (1, 2, 3):
        heaps = [column_heights(block_heap(angle, s, q)) for s in range(seeds)]
        out[f"turn_{90 * q}_px"] = _estimate_row([np.abs(a - b).mean() for a, b in zip(heaps, down[:seeds])])
    return out


def ramp_walls(slope_deg: float, foot: int = 0) -> np.ndarray:
    """A wall rising at ``slope_deg`` from the floor at column ``foot`` to the right side, filled
    below: HxW bool."""
    x = np.arange(SIZE)[None, :]
    y = np.arange(SIZE)[:, None]
    surface = SIZE - 1 - np.floor((x - foot) * math.tan(math.radians(slope_deg)))
    return y >= np.maximum(surface, SIZE // 4)


def ramp(angle: float, slope_deg: float, seed: int, depth: int = 3, backend: str = "cpu") -> float:
    """The share of the grains of a layer of sand ``depth`` px thick laid on the face of a wall ramp at
    ``slope_deg`` that end within a pixel of where they were laid (1: the ramp holds it; near 0: it sheds
    it), each grain told by its colour, so that the pile the shed sand makes at the foot is not counted as
    held."""
    walls = ramp_walls(slope_deg)
    below = np.roll(walls, -depth, axis=0)
    below[-depth:] = True
    layer = below & ~walls
    layer[:, : SIZE // 8] = False    # (the foot: sand there has nowhere to go)
    layer[:, walls[SIZE // 4 + depth]] = False    # (the ramp's flat top, where it meets the top of the bin)
    image = unique_colours(layer)
    with Simulation(config(angle, seed, backend, walls=True)) as sim:
        sim.load_image(image)
        sim.set_walls(walls)
        settle(sim)
        now = sim.read_image()
    (_, x0, y0), (_, x1, y1) = tracked(image), tracked(now)
    return float((np.maximum(np.abs(x1 - x0), np.abs(y1 - y0)) <= 1).mean())


def settled_among(walls: np.ndarray, sand_cells: np.ndarray, cfg: SimConfig) -> np.ndarray:
    """Sand on ``sand_cells`` let go among ``walls`` (HxW bool each) under ``cfg``, stepped until
    nothing moves: the cells it fills then."""
    image = np.zeros(sand_cells.shape + (4,), np.uint8)
    image[sand_cells] = (200, 180, 120, 255)
    with Simulation(cfg) as sim:
        sim.load_image(image)
        sim.set_walls(walls)
        settle(sim)
        return sim.read_image()[..., 3] > 0


def shed_heap(angle: float, seed: int, backend: str = "cpu") -> tuple[np.ndarray, np.ndarray]:
    """A layer of sand (WALL_LAYER) laid on the face of a wall WALL_STEEPER steeper than ``angle``,
    let go: the wall sheds it, and it piles against the wall's foot. The settled sand and the wall:
    HxW bool each."""
    walls = ramp_walls(min(angle + WALL_STEEPER, 70.0), foot=WALL_FOOT)
    thick, top = WALL_LAYER
    face = np.argmax(walls, axis=1)[:, None]    # a row's first wall column (0 in a row without one)
    x = np.arange(SIZE)[None, :]
    layer = (x < face) & (x >= face - thick) & (SIZE - np.arange(SIZE)[:, None] <= top)
    return settled_among(walls, layer, config(angle, seed, backend, walls=True)), walls


def shed_angle(heap: np.ndarray, walls: np.ndarray, kept: int = 3) -> float:
    """The slope of the sand a wall shed, degrees: a straight-line fit to its free surface between
    20 % and 80 % of its height where it meets the wall, over the columns where it lies more than
    ``kept`` px deep on the wall or the floor (the wall's steps may keep a grain or two)."""
    heights = column_heights(heap | walls)
    pile = heights - column_heights(walls) > kept
    contact = int(np.flatnonzero(pile).max())
    peak = heights[contact]
    x = np.arange(len(heights))
    on = pile & (x <= contact) & (heights >= 0.2 * peak) & (heights <= 0.8 * peak)
    return math.degrees(math.atan(abs(np.polyfit(x[on], heights[on], 1)[0])))


def column_heights(heap: np.ndarray) -> np.ndarray:
    """The free surface: each column's height above the floor (the top particle's), px."""
    h = heap.shape[0]
    filled = heap.any(axis=0)
    tops = np.argmax(heap, axis=0)
    return np.where(filled, h - tops, 0).astype(np.float64)


def flank_angles(heap: np.ndarray) -> tuple[float, float]:
    """The left and right flanks' slopes of the highest heap lying on the floor, degrees:
    straight-line fits to the free surface where it lies between 20 % and 80 % of the peak, from
    the summit down to where it first falls below 20 % (sand thrown farther is another heap)."""
    heights = column_heights(heap)
    peak = heights.max()
    x = np.arange(len(heights))
    summit = np.flatnonzero(heights >= 0.8 * peak)
    top = int(np.argmax(heights))
    low = np.flatnonzero(heights < 0.2 * peak)
    start = low[low < top].max(initial=-1)
    end = low[low > top].min(initial=len(heights))
    out = []
    for side in ((x > start) & (x < summit[0]), (x > summit[-1]) & (x < end)):
        on_flank = side & (heights >= 0.2 * peak) & (heights <= 0.8 * peak)
        if on_flank.sum() < 2:
            out.append(90.0)
            continue
        out.append(math.degrees(math.atan(abs(np.polyfit(x[on_flank], heights[on_flank], 1)[0]))))
    return out[0], out[1]


# -- the accuracy report's figures ---------------------------------------------------------------
ANGLES = (20.0, 30.0, 40.0)
RAMP_OFFSET = 6.0             # degrees: the ramps are this much steeper and shallower than the angle
WALL_STEEPER = 20.0           # degrees: the wall that sheds a layer laid on it is this much steeper
WALL_FOOT = 70                # px: the column it rises from
WALL_LAYER = (12, 110)        # px: the layer laid on its face, its thickness across and how high it reaches
TILTS = (0.0, 15.0, 30.0, 40.0, 45.0)    # degrees: gravity turned this far off the grid's axes (the tilted heaps)
TILT_SIZE = 240               # px: their square canvas (room for a heap on a floor across it)
TILT_SEEDS = 2                # seeds a tilt (what they show does not need more)
SILO = (80, 200, 120)         # width, height, the floor's row, px (a flat-bottomed bin above an open side)
SILO_TOP = 30                 # px: the top row of the sand a bin holds (down to its floor)
SILO_WIDTHS = (3, 4, 6, 8, 12)   # orifice widths, px (a grain is 1 px)
#: the hopper: walls this far from the horizontal (12° off the vertical, within the half-angles a hopper
#: empties in mass flow at: all its sand moves, none rests on its walls); a taller bin than the silo's
HOPPER_DEG = 78.0
HOPPER = (80, 300, 250)       # width, height, the floor's row, px (the walls meet the sides ~180 px up)
SILO_CHUNK = 60               # steps between two counts of what has passed (a quarter of a second)
INITIAL_SECONDS = 5           # the hourglass's initial flow: its mean over these first seconds


def _estimate_row(values) -> dict:
    return estimate(values).row()


def _timed(function, *args) -> tuple[object, float]:
    start = time.perf_counter()
    out = function(*args)
    return out, time.perf_counter() - start


def heap_figures(angle: float, seeds: int) -> dict:
    """For one angle: both flanks of poured, released and blasted heaps (every flank of every seed
    one sample), the slope of what a steeper wall sheds, the turned heaps, and the ramps' held
    shares, with the wall time a heap takes."""
    out = {"angle_deg": angle}
    for name, make in (("poured", poured_heap), ("released", block_heap), ("blasted", blasted_heap)):
        runs = [_timed(make, angle, seed) for seed in range(seeds)]
        out[name] = {**_estimate_row([a for heap, _ in runs for a in flank_angles(heap)]),
                     "seconds": round(float(np.median([t for _, t in runs])), 2)}
    out["shed"] = _estimate_row([shed_angle(*shed_heap(angle, seed)) for seed in range(seeds)])
    out["tilted"] = {f"{t:g}": tilted_flanks(angle, t) for t in TILTS}
    out["turned"] = _estimate_row([a for q in (1, 2, 3) for a in flank_angles(block_heap(angle, 0, q))])
    out["turned_differences"] = turned_differences(angle, max(2, seeds // 2))
    out["ramp_steeper_held"] = _estimate_row([ramp(angle, angle + RAMP_OFFSET, s) for s in range(min(seeds, 3))])
    out["ramp_shallower_held"] = _estimate_row([ramp(angle, angle - RAMP_OFFSET, s) for s in range(min(seeds, 3))])
    return out


def bin_walls(width: int, hopper_deg: float | None = None) -> np.ndarray:
    """The walls of a bin with an orifice ``width`` px wide in its floor: flat-bottomed (SILO), or a
    hopper (HOPPER) whose walls rise from the orifice's edges at ``hopper_deg`` from the horizontal
    to the canvas's sides; HxW bool."""
    w, h, floor = SILO if hopper_deg is None else HOPPER
    walls = np.zeros((h, w), bool)
    if hopper_deg is not None:    # outside the wedge: |x − centre| beyond its half-width at that height
        half = width / 2 + (floor - np.arange(h)[:, None]) / math.tan(math.radians(hopper_deg))
        walls[:floor] = (np.abs(np.arange(w) + 0.5 - w / 2) > half)[:floor]
    walls[floor:floor + 2] = True
    walls[floor:floor + 2, w // 2 - width // 2: w // 2 - width // 2 + width] = False
    return walls


def silo(width: int, angle: float = 30.0, seconds: float = 60.0, backend: str = "cpu",
         hopper_deg: float | None = None) -> dict:
    """A bin of sand (:func:`bin_walls`: flat-bottomed, or a hopper) emptying through an orifice
    ``width`` px wide in its floor onto an open bottom side: what has passed after each SILO_CHUNK
    steps, the mean flow (grains/s) between 10 % and 90 % emptied, and how far the flow over each
    second of that stretch strays from the mean (the largest |rate − mean| / mean); and the early
    flow, between 10 % and 30 % emptied (what the orifice lets through while the bin above it is
    full)."""
    w, h, floor = SILO if hopper_deg is None else HOPPER
    walls = bin_walls(width, hopper_deg)
    fill = np.zeros((h, w), bool)
    fill[SILO_TOP:floor, 1:w - 1] = True
    fill &= ~walls
    cfg = SimConfig(width=w, height=h, seed=1, backend=backend, sliding=True, resting=True, gravity=(0.0, GRAVITY),
                    repose_angle=angle, walls=True, borders=("closed", "closed", "closed", "open"))
    with Simulation(cfg) as sim:
        sim.load_image(sand(h, w, np.random.default_rng(0), fill))
        sim.set_walls(walls)
        total = int(fill.sum())
        passed = []
        for _ in range(int(seconds * cfg.max_speed / SILO_CHUNK)):
            sim.step(SILO_CHUNK)
            passed.append(total - int((sim.read_image()[:floor, :, 3] > 0).sum()))
            if passed[-1] >= 0.9 * total:
                break
    chunk_s = SILO_CHUNK / cfg.max_speed
    t = chunk_s * np.arange(1, len(passed) + 1)
    share = np.array(passed) / total
    window = (share >= 0.1) & (share <= 0.9)
    per_second = max(1, round(1 / chunk_s))
    rates = np.diff(np.array(passed)[window][::per_second]) / (per_second * chunk_s)
    mean = float(rates.mean()) if len(rates) else float("nan")
    early = (share >= 0.1) & (share <= 0.3)
    first = float(np.polyfit(t[early], share[early] * total, 1)[0]) if early.sum() >= 2 else float("nan")
    return {"width_px": width, "grains": total, "time_s": [round(float(x), 3) for x in t],
            "passed": passed, "flow_per_s": round(mean, 1), "early_flow_per_s": round(first, 1),
            "flow_spread": round(float(np.abs(rates - mean).max() / mean), 3) if len(rates) else None,
            "emptied_90_s": round(float(t[share >= 0.9][0]), 2) if (share >= 0.9).any() else None}


def beverloo_fit(widths, flows) -> dict:
    """Flow = C·(W − k)^b fitted to the orifice widths W (px, a grain being 1 px): for each k on a
    grid over [0, 2] px the straight-line fit of log flow on log(W − k); the k with the least residual, and b with
    its standard error (Beverloo's law in 2D: b = 1.5)."""
    widths, flows = np.asarray(widths, np.float64), np.asarray(flows, np.float64)
    best = None
    for k in np.arange(0.0, min(2.0, widths.min() - 0.5) + 1e-9, 0.05):
        x, y = np.log(widths - k), np.log(flows)
        (b, c), residual, *_ = np.polyfit(x, y, 1, full=True)
        residual = float(residual[0]) if len(residual) else 0.0
        if best is None or residual < best[0]:
            best = (residual, k, b, x, y)
    residual, k, b, x, y = best
    stderr = math.sqrt(residual / (len(x) - 2) / float(((x - x.mean()) ** 2).sum())) if len(x) > 2 else float("nan")
    return {"exponent": round(float(b), 3), "stderr": round(stderr, 3), "k": round(float(k), 2), "law": 1.5}


def measure(quick: bool = False) -> dict:
    """Every granular figure, for the accuracy report."""
    seeds = 2 if quick else 8
    widths = SILO_WIDTHS[::2] if quick else SILO_WIDTHS
    seconds = 30.0 if quick else 90.0
    silos = [silo(w, seconds=seconds) for w in widths]
    hoppers = [silo(w, seconds=seconds, hopper_deg=HOPPER_DEG) for w in widths]
    return {"heaps": [heap_figures(a, seeds) for a in ANGLES], "silo_angle_deg": 30.0, "silos": silos,
            "beverloo": beverloo_fit([s["width_px"] for s in silos], [s["early_flow_per_s"] for s in silos]),
            "hopper_deg": HOPPER_DEG, "hoppers": hoppers,
            "hopper_beverloo": beverloo_fit([s["width_px"] for s in hoppers], [s["flow_per_s"] for s in hoppers]),
            "hourglass": hourglass()}


def plot(figures: dict, path) -> None:
    """Measured angle against the setting, and the silos' and hoppers' discharge over time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (left, right, hoppers) = plt.subplots(1, 3, figsize=(15, 4.2))
    angles = [h["angle_deg"] for h in figures["heaps"]]
    left.plot([15, 45], [15, 45], color="0.7", lw=1, label="setting")
    for name, marker in (("poured", "o"), ("released", "s"), ("blasted", "D"), ("turned", "^"),
                         ("shed", "v")):
        left.errorbar(angles, [h[name]["mean"] for h in figures["heaps"]],
                      yerr=[h[name]["stderr"] for h in figures["heaps"]], fmt=marker, capsize=3, label=name)
    left.set(xlabel="repose_angle (deg)", ylabel="measured flank slope (deg)", title="Angle of repose")
    left.legend()
    for s in figures["silos"]:
        right.plot(s["time_s"], np.array(s["passed"]) / s["grains"], label=f"orifice {s['width_px']} px")
    glass = figures["hourglass"]
    right.plot(np.arange(1, len(glass["through"]) + 1), np.array(glass["through"]) / glass["grains"], "k--",
               label="the hourglass (its turn taken out)")
    right.set(xlabel="simulated time (s)", ylabel="share of the sand through",
              title=f"Discharge (silo: repose {figures['silo_angle_deg']:g}°)", ylim=(0, 1))
    right.axhspan(0.1, 0.9, color="0.93")
    right.legend(fontsize=8)
    for s in figures["hoppers"]:
        hoppers.plot(s["time_s"], np.array(s["passed"]) / s["grains"],
                     label=f"orifice {s['width_px']} px: {s['flow_per_s']:.0f}/s ±{100 * s['flow_spread']:.0f} %")
    hoppers.set(xlabel="simulated time (s)", ylabel="share of the sand through", ylim=(0, 1),
                title=f"Discharge (hopper, walls {figures['hopper_deg']:g}°: mass flow)")
    hoppers.axhspan(0.1, 0.9, color="0.93")
    hoppers.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def hourglass(seconds: float = 60.0, backend: str = "cpu") -> dict:
    """The shipped hourglass with its turn taken out (its pin force alone): its sand below the neck
    after each second; the flow (grains/s) over each second between 10 % and 90 % through (and
    75 %), its largest departure from their mean; the time to 99 % through against the time the
    flow of the first INITIAL_SECONDS would take (issue #29: at most 1.2 times)."""
    from ..images import GLASS_RGB
    from ..scenes import load_scene
    scene = load_scene("hourglass")
    pins = tuple(f for f in scene.config.forces if type(f).__name__ == "Pin")
    scene = replace(scene, named_forces=scene.named_forces[:len(pins)],
                    config=replace(scene.config, forces=pins, backend=backend))
    image = scene.initial_image()
    glass = (image[..., :3] == GLASS_RGB).all(-1) & (image[..., 3] > 0)
    neck = image.shape[0] // 2
    total = int(((image[..., 3] > 0) & ~glass)[:neck].sum())
    through = []
    with Simulation(scene.config) as sim:
        sim.load_image(image)
        runner = SceneRunner(scene, sim)
        while runner.scene_time < seconds and (not through or through[-1] < total):
            for _ in range(10):
                runner.advance(0.1)
            sand = (sim.read_image()[..., 3] > 0) & ~glass
            through.append(int(sand[neck:].sum()))
    share = np.array(through) / total
    flows = np.diff(np.concatenate([[0], through]))
    spreads = {}
    for top in (0.75, 0.9):    # (the flow over the seconds ending between 10 % and ``top`` through)
        window = (share >= 0.1) & (share <= top)
        spreads[top] = (float(flows[window].mean()), float(np.abs(flows[window] - flows[window].mean()).max()
                                                           / flows[window].mean()))
    initial = float(np.mean(flows[:INITIAL_SECONDS]))
    done = np.flatnonzero(share >= 0.99)
    return {"grains": total, "through": through, "flow_per_s": round(spreads[0.9][0], 1),
            "flow_spread": round(spreads[0.9][1], 3), "flow_spread_to_75": round(spreads[0.75][1], 3),
            "initial_flow_per_s": round(initial, 1), "time_99_s": float(done[0] + 1) if done.size else None,
            "time_at_initial_flow_s": round(total / initial, 1)}
