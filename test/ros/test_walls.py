"""~/walls through the node: a map in the world frame, latched as map_server publishes it, becomes
walls on the canvas (drawn in wall_color on ~/image, occupied on ~/map, never sand); sand under a
new wall moves off and is counted, none is lost; a new map replaces the old one; a bad map is
refused with the reason, counted, and changes nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from nav_msgs.msg import OccupancyGrid  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from pixelsand_ros.ros.world_topics import LATCHED  # noqa: E402
from pixelsand_ros.world import OCCUPIED  # noqa: E402
from ..ros_harness import Client, image_array, set_parameter, start_node, stats, stop_node  # noqa: E402

W, H, RES = 64, 48, 0.1
NODE = "/pixelsand"
COLOR = (200, 10, 20, 255)


@pytest.fixture(scope="module")
def client():
    proc = start_node(f"width:={W}", f"height:={H}", "rate:=15.0", "world_frame:=map", f"resolution:={RES}",
                      "image:=builtin:pour", f"wall_color:=[{', '.join(map(str, COLOR))}]")
    c = Client()
    c.subscribe(Image, f"{NODE}/image", "image")
    c.subscribe(OccupancyGrid, f"{NODE}/map", "map")
    c.subscribe(DiagnosticStatus, f"{NODE}/stats", "stats", depth=10)
    c.wait_for(lambda: c.received["image"] and c.received["map"], 30, "image and map")
    assert c.call(SetBool, f"{NODE}/pause", SetBool.Request(data=True)).success
    c.walls = c.node.create_publisher(OccupancyGrid, f"{NODE}/walls", LATCHED)
    yield c
    c.close()
    status, _, out = stop_node(proc)
    assert status == 0, out


def _map(cells: np.ndarray, resolution: float = 0.2, origin=(0.0, 0.0), yaw: float = 0.0,
         frame: str = "map") -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.info.height, msg.info.width = cells.shape
    msg.info.resolution = resolution
    msg.info.origin.position.x, msg.info.origin.position.y = origin
    msg.info.origin.orientation.z, msg.info.origin.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    msg.data = cells.astype(np.int8).reshape(-1).tolist()
    return msg


def _latest_stats(c: Client) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 15, "stats")
    return stats(c.received["stats"][-1][1])


def _send(c: Client, msg: OccupancyGrid, counter: str) -> dict:
    """Publish a map and wait until the node has counted it under ``counter`` (applied or refused)."""
    before = _latest_stats(c)[counter]
    c.walls.publish(msg)
    c.wait_for(lambda: _latest_stats(c)[counter] > before, 20, counter)
    return _latest_stats(c)


def _frame(c: Client) -> tuple[np.ndarray, np.ndarray]:
    """One frame by hand: the image and the map cells (rows top-down, as the image), of one tick."""
    c.received["image"].clear()
    c.received["map"].clear()
    assert c.call(Trigger, f"{NODE}/step", Trigger.Request()).success
    c.wait_for(lambda: c.received["image"] and c.received["map"], 15, "the stepped frame")
    image, grid = c.received["image"][-1][1], c.received["map"][-1][1]
    return image_array(image), np.array(grid.data, np.int8).reshape(H, W)[::-1]


def _canvas_walls(cells: np.ndarray, cell: float) -> np.ndarray:
    """The canvas pixels under the occupied cells of a level map at the canvas's origin."""
    rows, cols = np.mgrid[0:H, 0:W]
    i = np.floor((cols + 0.5) * RES / cell).astype(int)
    j = np.floor((H - rows - 0.5) * RES / cell).astype(int)
    inside = (i < cells.shape[1]) & (j < cells.shape[0])
    walls = np.zeros((H, W), bool)
    walls[inside] = cells[j[inside], i[inside]] >= 65
    return walls


def _particles(rgba: np.ndarray, walls: np.ndarray) -> int:
    return int(((rgba[..., 3] > 0) & ~walls).sum())


def test_a_map_becomes_walls_drawn_in_their_colour_and_occupied_on_the_map(client):
    start = _particles(_frame(client)[0], np.zeros((H, W), bool))
    cells = np.zeros((24, 32), np.int8)    # 0.2 m cells: 2×2 pixels each
    cells[4, 2:28] = 100                  # a floor 4 cells (8 px) above the bottom
    cells[10:20, 14] = 90
    cells[0, :] = -1                      # unknown: free
    after = _send(client, _map(cells), "walls_applied")
    walls = _canvas_walls(cells, 0.2)
    rgba, occupied = _frame(client)
    assert (rgba[walls] == COLOR).all(), "a wall is not drawn in wall_color"
    assert (occupied[walls] == OCCUPIED).all()
    assert ((rgba[..., 3] > 0) == (occupied == OCCUPIED)).all()
    assert _particles(rgba, walls) == start, "sand was lost or duplicated"
    assert after["walls_received"] >= 1


def test_a_new_map_replaces_the_old_and_moves_the_sand_it_covers(client):
    rgba, _ = _frame(client)
    sand = (rgba[..., 3] > 0) & ~(rgba == COLOR).all(axis=-1)
    cells = np.zeros((24, 32), np.int8)
    ys, xs = np.nonzero(sand[::-1][::2, ::2])    # a cell over sand, in map rows (bottom-up)
    cells[ys[0], xs[0]] = 100
    before = _latest_stats(client)
    after = _send(client, _map(cells), "walls_applied")
    assert after["displaced"] > before["displaced"]
    rgba, occupied = _frame(client)
    walls = _canvas_walls(cells, 0.2)
    assert _particles(rgba, walls) == int(sand.sum()), "sand was lost or duplicated"
    assert (rgba[walls] == COLOR).all() and int((occupied == OCCUPIED).sum()) == sand.sum() + walls.sum()
    old_floor = _canvas_walls(np.pad(np.full((1, 26), 100, np.int8), ((4, 19), (2, 4))), 0.2)
    assert not (rgba[old_floor & ~walls] == COLOR).all(axis=-1).any(), "the old walls are still drawn"


@pytest.mark.parametrize("change, says", [
    (dict(frame="odom"), "not the world frame"),
    (dict(frame=""), "not the world frame"),
    (dict(resolution=float("nan")), "map resolution"),
    (dict(resolution=0.0), "map resolution"),
    (dict(origin=(float("inf"), 0.0)), "origin.position.x"),
    (dict(claim=(100_000, 100_000)), "but width·height"),
    (dict(claim=(5, 5)), "but width·height"),
])
def test_a_bad_map_is_refused_and_changes_nothing(client, change, says):
    rgba_before, _ = _frame(client)
    cells = np.full((8, 8), 100, np.int8)
    msg = _map(cells, **{k: v for k, v in change.items() if k != "claim"})
    if "claim" in change:
        msg.info.width, msg.info.height = change["claim"]
    before = _latest_stats(client)
    after = _send(client, msg, "refused")
    assert after["walls_applied"] == before["walls_applied"]
    rgba, _ = _frame(client)
    drawn = (rgba == COLOR).all(axis=-1)
    assert (drawn == (rgba_before == COLOR).all(axis=-1)).all(), "the refused map changed the walls"
    assert int((rgba[..., 3] > 0).sum()) == int((rgba_before[..., 3] > 0).sum())


def test_wall_color_is_live_and_alpha_zero_hides_the_walls(client):
    cells = np.zeros((24, 32), np.int8)
    cells[20, 4:10] = 100
    _send(client, _map(cells), "walls_applied")
    walls = _canvas_walls(cells, 0.2)
    assert set_parameter(client, NODE, "wall_color", [0, 0, 0, 0])[0]
    rgba, occupied = _frame(client)
    assert not rgba[walls, 3].any() and (occupied[walls] == OCCUPIED).all()
    ok, reason = set_parameter(client, NODE, "wall_color", [1, 2, 300, 4])
    assert not ok and "[0, 255]" in reason
    assert set_parameter(client, NODE, "wall_color", list(COLOR))[0]
    rgba, _ = _frame(client)
    assert (rgba[walls] == COLOR).all()
