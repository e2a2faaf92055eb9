"""Speed lines: trails on what is shown, never in the state."""

import numpy as np
import pytest

from pixelsand_ros.display import SpeedLines
from pixelsand_ros.tools.invariants import unique_colours
from pixelsand_ros.simulation import SimConfig, Simulation


def _mover():
    mask = np.zeros((8, 40), bool)
    mask[4, 2] = True
    speed = np.zeros((8, 40, 2), np.float32)
    speed[4, 2] = (200.0, 0.0)
    return unique_colours(mask), speed


def test_trails_follow_a_moving_particle_and_fade():
    img, speed = _mover()
    lines = SpeedLines(0.8)
    with Simulation(SimConfig(width=40, height=8, gravity=(0.0, 0.0), max_speed=240.0)) as sim:
        sim.load_image(img, speed)
        for _ in range(12):
            sim.step(2)
            shown = lines.apply(sim.read_image())
        state = sim.read_image()
    assert (state[..., 3] > 0).sum() == 1                      # the state holds one particle
    trail = shown[4, :, 3]
    x = int(np.nonzero(state[4, :, 3])[0][0])
    assert trail[x] == 255 and 0 < trail[x - 2] < 255          # behind it: a fading trail
    assert (np.diff(trail[:x + 1][trail[:x + 1] > 0].astype(int)) >= 0).all()   # older is fainter


def test_zero_fade_shows_the_canvas_as_it_is():
    img, _ = _mover()
    lines = SpeedLines(0.0)
    assert lines.apply(img) is not img and np.array_equal(lines.apply(img), img)


def test_bad_fade_is_refused():
    with pytest.raises(ValueError, match="speed_lines"):
        SpeedLines(1.5)
