"""The canvas in a robot's world (world.py): pixels and metres both ways for any origin, and
~/cloud's points lying on ~/map's cells as RViz places a map (MapMetaData: the origin is the pose
of cell (0, 0)'s outer corner, cells row by row from the bottom)."""

import math

import numpy as np
import pytest

from pixelsand_ros.world import CLOUD_DTYPE, OCCUPIED, World, cloud_points, occupancy

ORIGINS = [(0.0, 0.0, 0.0), (1.5, -2.0, 0.3), (-4.0, 7.0, math.pi / 2), (0.25, 0.5, -2.6)]


@pytest.mark.parametrize("origin", ORIGINS)
def test_pixels_and_metres_round_trip(origin):
    world = World("map", 0.05, origin, 64, 48)
    for px, py in ((0.0, 0.0), (64.0, 48.0), (12.25, 40.5)):
        assert np.allclose(world.to_pixels(*world.to_world(px, py)), (px, py))
    assert np.allclose(world.to_world(0.0, 48.0), origin[:2])    # the bottom-left corner is the origin


def test_a_vector_of_the_frame_turns_with_the_canvas_and_flips_to_image_y():
    level = World("map", 0.1, (0.0, 0.0, 0.0), 10, 10)
    assert np.allclose(level.vector_to_pixels(0.0, -9.81), (0.0, 98.1))      # world down: image down
    turned = World("map", 0.1, (3.0, 3.0, math.pi / 2), 10, 10)              # canvas x along world y
    assert np.allclose(turned.vector_to_pixels(0.0, 1.0), (10.0, 0.0))
    assert np.allclose(turned.vector_to_pixels(1.0, 0.0), (0.0, 10.0))       # world x: canvas down


def _cell_centre_from_map(world: World, col: int, row: int) -> tuple[float, float]:
    """Where RViz draws the centre of cell (col, row) of a map with this metadata: from the
    quaternion, as a display would read it."""
    (ox, oy, _), (_, _, qz, qw) = world.map_origin()
    yaw = 2 * math.atan2(qz, qw)
    u, v = (col + 0.5) * world.resolution, (row + 0.5) * world.resolution
    return ox + math.cos(yaw) * u - math.sin(yaw) * v, oy + math.sin(yaw) * u + math.cos(yaw) * v


@pytest.mark.parametrize("origin", ORIGINS)
def test_every_cloud_point_lies_on_its_own_map_cell(origin):
    world = World("odom", 0.2, origin, 9, 7)
    rgba = np.zeros((7, 9, 4), np.uint8)
    rgba[0, 0], rgba[6, 8], rgba[3, 5] = (255, 0, 0, 255), (0, 255, 0, 255), (1, 2, 3, 255)
    points, grid = cloud_points(world, rgba), occupancy(rgba).reshape(7, 9)
    rows, cols = np.nonzero(rgba[..., 3])
    for point, row, col in zip(points, rows, cols):
        map_row = 6 - row                                        # map rows run bottom-up
        assert grid[map_row, col] == OCCUPIED
        assert np.allclose((point["x"], point["y"]), _cell_centre_from_map(world, col, map_row), atol=1e-5)
    assert (grid == OCCUPIED).sum() == 3


def test_cloud_colours_pack_as_rviz_reads_them():
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[1, 0] = (0x12, 0x34, 0x56, 255)
    (point,) = cloud_points(World("map", 1.0, (0.0, 0.0, 0.0), 2, 2), rgba)
    assert point.dtype == CLOUD_DTYPE and CLOUD_DTYPE.itemsize == 16
    assert np.array([point["rgb"]], np.float32).view(np.uint32)[0] == 0x123456
    assert (point["x"], point["y"], point["z"]) == (0.5, 0.5, 0.0)


@pytest.mark.parametrize("frame,resolution,origin,word", [
    ("", 0.1, (0, 0, 0), "frame"), ("a\0b", 0.1, (0, 0, 0), "NUL"), ("map", 0.0, (0, 0, 0), "resolution"),
    ("map", math.nan, (0, 0, 0), "resolution"), ("map", 0.1, (0, 0), "three numbers"),
    ("map", 0.1, (0, math.inf, 0), "origin\\[1\\]"), ("map", 0.1, (0, 0, 1e9), "yaw")])
def test_a_bad_placement_is_refused_saying_what_is_accepted(frame, resolution, origin, word):
    with pytest.raises(ValueError, match=word):
        World(frame, resolution, origin, 8, 8)
