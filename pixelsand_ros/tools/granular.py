"""Granular behaviour against the setting: the angle a heap settles at (SimConfig.repose_angle).

- ``block_heap``: a block of sand released at once on a floor, under gravity turned by a multiple
  of 90°, stepped until nothing moves and turned back so that it lies on the floor;
- ``poured_heap``: sand poured from a point (an emitter a few pixels wide) onto a floor;
- ``ramp``: a wall sloped at a given angle with a layer of sand on it: how much of the sand it sheds;
- ``flank_angles``: the two flanks' slopes of a heap (straight-line fits to its free surface).

The tests bound them by the setting (±2°); the accuracy report will show them.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenes import Emitter, Scene, SceneRunner
from ..simulation import SimConfig, Simulation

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
    x0, x1, y0, y1 = BLOCK
    down = np.zeros((SIZE, SIZE, 4), np.uint8)
    down[y0:y1, x0:x1] = (200, 180, 120, 255)
    image = np.ascontiguousarray(np.rot90(down, quarter_turns))
    turn = math.pi / 2 - quarter_turns * math.pi / 2
    gravity = (round(GRAVITY * math.cos(turn), 6), round(GRAVITY * math.sin(turn), 6))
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


def ramp_walls(slope_deg: float) -> np.ndarray:
    """A wall rising from the floor at ``slope_deg`` to the right side, filled below: HxW bool."""
    x = np.arange(SIZE)[None, :]
    y = np.arange(SIZE)[:, None]
    surface = SIZE - 1 - np.floor(x * math.tan(math.radians(slope_deg)))
    return y >= np.maximum(surface, SIZE // 4)


def ramp(angle: float, slope_deg: float, seed: int, depth: int = 3, backend: str = "cpu") -> float:
    """The share of a layer of sand ``depth`` px thick laid on a wall ramp at ``slope_deg`` that
    stays where it was laid (1: the ramp holds it; near 0: it sheds it)."""
    walls = ramp_walls(slope_deg)
    below = np.roll(walls, -depth, axis=0)
    below[-depth:] = True
    layer = below & ~walls
    layer[:, : SIZE // 8] = False    # (the foot: sand there has nowhere to go)
    image = np.zeros((SIZE, SIZE, 4), np.uint8)
    image[layer] = (200, 180, 120, 255)
    with Simulation(config(angle, seed, backend, walls=True)) as sim:
        sim.load_image(image)
        sim.set_walls(walls)
        settle(sim)
        stayed = sim.read_image()[..., 3] > 0
    return float((stayed & layer).sum() / layer.sum())


def column_heights(heap: np.ndarray) -> np.ndarray:
    """The free surface: each column's height above the floor (the top particle's), px."""
    h = heap.shape[0]
    filled = heap.any(axis=0)
    tops = np.argmax(heap, axis=0)
    return np.where(filled, h - tops, 0).astype(np.float64)


def flank_angles(heap: np.ndarray) -> tuple[float, float]:
    """The left and right flanks' slopes of a heap lying on the floor, degrees: straight-line fits
    to the free surface where it lies between 20 % and 80 % of the peak, outside the peak."""
    heights = column_heights(heap)
    peak = heights.max()
    x = np.arange(len(heights))
    summit = np.flatnonzero(heights >= 0.8 * peak)
    out = []
    for side in (x < summit[0], x > summit[-1]):
        on_flank = side & (heights >= 0.2 * peak) & (heights <= 0.8 * peak)
        if on_flank.sum() < 2:
            out.append(90.0)
            continue
        out.append(math.degrees(math.atan(abs(np.polyfit(x[on_flank], heights[on_flank], 1)[0]))))
    return out[0], out[1]
