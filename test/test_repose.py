"""The angle of repose (SimConfig.repose_angle): heaps, poured or released at once, under gravity
turned every way, settle at the setting; walls steeper than it shed sand and shallower ones hold it;
bad settings are refused. (The three backends' agreement on it: test/backends/test_agreement.py's
reposing cases.)"""

import numpy as np
import pytest

from pixelsand_ros.config import SimConfig
from pixelsand_ros.model import REPOSE_WINDOW, repose_depths
from pixelsand_ros.scenes import parse_scene
from pixelsand_ros.tools import granular

pytestmark = pytest.mark.needs_numba
ANGLES = (20.0, 30.0, 40.0)
TOLERANCE = 2.0    # degrees (issue #29)


def test_depths_are_the_slope_in_integers():
    for angle in (15.0, 30.0, 45.0):
        depths = repose_depths(angle)
        assert len(depths) == REPOSE_WINDOW - 1
        assert list(depths) == sorted(depths)
        # the deepest pixel a surface at the angle may fall to within j pixels is a pixel above d_j
        slope = np.tan(np.radians(angle))
        assert all(d - 1 <= j * slope + 1e-9 < d for j, d in enumerate(depths, start=2))


@pytest.mark.parametrize("value", [10.0, 14.99, 45.5, -1.0, float("nan"), float("inf")])
def test_an_angle_out_of_range_is_refused_with_what_is_accepted(value):
    with pytest.raises(ValueError, match="repose_angle") as error:
        SimConfig(sliding=True, repose_angle=value)
    if np.isfinite(value):    # (a non-finite number is refused as every number setting refuses it)
        assert "0 (off)" in str(error.value) or "45" in str(error.value)


def test_an_angle_needs_sliding():
    with pytest.raises(ValueError, match="repose_angle 30 needs sliding"):
        SimConfig(repose_angle=30.0)
    assert SimConfig(sliding=True, repose_angle=30.0).repose_angle == 30.0
    assert SimConfig().repose_angle == 0.0


def test_a_scene_file_sets_it():
    scene = parse_scene({"name": "s", "sliding": True, "repose_angle": 33}, "test")
    assert scene.config.repose_angle == 33.0
    with pytest.raises(ValueError, match="repose_angle"):
        parse_scene({"name": "s", "sliding": True, "repose_angle": 50}, "test")


@pytest.mark.parametrize("angle", ANGLES)
def test_a_block_released_at_once_settles_at_the_angle_on_both_flanks(angle):
    for seed in range(2):
        left, right = granular.flank_angles(granular.block_heap(angle, seed))
        assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (seed, left, right)


@pytest.mark.parametrize("angle", ANGLES)
def test_sand_poured_from_a_point_settles_at_the_angle(angle):
    left, right = granular.flank_angles(granular.poured_heap(angle, seed=0))
    assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (left, right)


@pytest.mark.parametrize("quarter_turns", [1, 2, 3])
def test_the_angle_is_the_same_whichever_way_gravity_points(quarter_turns):
    for angle in (20.0, 40.0):
        left, right = granular.flank_angles(granular.block_heap(angle, 0, quarter_turns))
        assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (angle, left, right)


def test_without_the_angle_sand_holds_near_45_degrees_as_before():
    left, right = granular.flank_angles(granular.block_heap(0.0, 0))
    assert left > 42.0 and right > 42.0


@pytest.mark.parametrize("angle", ANGLES)
def test_a_wall_steeper_than_the_angle_sheds_sand_and_a_shallower_one_holds_it(angle):
    assert granular.ramp(angle, angle + 6.0, seed=0) < 0.6
    assert granular.ramp(angle, angle - 6.0, seed=0) > 0.95
    # without the rule, sand clings to a wall of any slope up to 45°
    assert granular.ramp(0.0, min(angle + 6.0, 42.0), seed=0) > 0.95
