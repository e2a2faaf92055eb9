"""~/bodies/NAME through the node: a footprint (geometry_msgs/PolygonStamped, pixels or metres in
world_frame) puts a body on the canvas that moves the sand under it off; footprints that follow move
it over the time between their stamps, and no published frame has sand inside it; the sand is never
lost; a body not renewed for body_timeout is taken away; bad footprints are refused and counted."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Point32, PolygonStamped  # noqa: E402
from scipy import ndimage  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from pixelsand_ros.bodies import rasterise  # noqa: E402
from ..ros_harness import Client, image_array, start_node, stats, stop_node  # noqa: E402

W, H, RES = 96, 64, 0.1
NODE = "/pixelsand"
#: the colour bodies are drawn in on ~/image (wall_color), no sand's colour
BODY = (1, 2, 3, 255)


@pytest.fixture(scope="module")
def client():
    proc = start_node(f"width:={W}", f"height:={H}", "rate:=15.0", "image:=builtin:heap", "world_frame:=map",
                      f"resolution:={RES}", "bodies:=[robot, arm]", "body_timeout:=1.5", "sliding:=true",
                      "resting:=true", f"wall_color:={list(BODY)}")
    c = Client()
    c.subscribe(Image, f"{NODE}/image", "image")
    c.subscribe(DiagnosticStatus, f"{NODE}/stats", "stats", depth=10)
    c.wait_for(lambda: c.received["image"], 30, "a frame")
    assert c.call(SetBool, f"{NODE}/pause", SetBool.Request(data=True)).success
    c.pubs = {name: c.node.create_publisher(PolygonStamped, f"{NODE}/bodies/{name}", 10) for name in ("robot", "arm")}
    c.wait_for(lambda: all(p.get_subscription_count() for p in c.pubs.values()), 10, "the footprint subscribers")
    yield c
    c.close()
    status, _, out = stop_node(proc)
    assert status == 0, out


def _footprint(points, frame: str = "", stamp: float = 0.0) -> PolygonStamped:
    msg = PolygonStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1) * 1e9))
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in points]
    return msg


def _latest_stats(c: Client) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 15, "stats")
    return stats(c.received["stats"][-1][1])


def _send(c: Client, name: str, msg: PolygonStamped, counter: str = "footprints_received") -> dict:
    before = _latest_stats(c)
    c.pubs[name].publish(msg)
    c.wait_for(lambda: _latest_stats(c)[counter] > before[counter], 15, counter)
    c.spin_for(0.2)    # (a tick: footprints are applied between two)
    return _latest_stats(c)


def _frame(c: Client) -> np.ndarray:
    c.received["image"].clear()
    assert c.call(Trigger, f"{NODE}/step", Trigger.Request()).success
    c.wait_for(lambda: c.received["image"], 15, "the stepped frame")
    return image_array(c.received["image"][-1][1])


def _sand(rgba: np.ndarray) -> np.ndarray:
    """Where a frame shows sand (not a body drawn in its colour)."""
    return (rgba[..., 3] > 0) & ~np.all(rgba == BODY, axis=-1)


def _inside(points, erode: int = 1) -> np.ndarray:
    """The pixels a footprint covers, eroded by ``erode`` px."""
    cover, box = rasterise(np.asarray(points, float), W, H)
    mask = np.zeros((H, W), bool)
    mask[box[1]:box[3], box[0]:box[2]] = cover
    return ndimage.binary_erosion(mask, iterations=erode) if erode else mask


def test_a_footprint_over_sand_moves_it_off_and_moving_ones_keep_it_out(client):
    count = int(_sand(_frame(client)).sum())
    square = np.array([[30, 40], [44, 40], [44, 63], [30, 63]], float)    # on the heap
    after = _send(client, "robot", _footprint(square, stamp=100.0))
    assert after["bodies"] >= 1 and after["displaced"] > 0
    rgba = _frame(client)
    assert not _sand(rgba)[_inside(square, 0)].any() and int(_sand(rgba).sum()) == count
    assert np.all(rgba[_inside(square, 0)] == BODY)            # the body is drawn where it stands
    for k in range(1, 9):    # 5 px a footprint, 0.1 s apart: 50 px/s to the right
        previous, square = square, square + [5.0, 0.0]
        _send(client, "robot", _footprint(square, stamp=100.0 + 0.1 * k))
        for _ in range(2):
            rgba = _frame(client)
            assert not _sand(rgba)[_inside(previous) & _inside(square)].any(), f"sand inside the moving body at {k}"
            assert int(_sand(rgba).sum()) == count, "sand was lost or made"
    assert np.all(rgba[_inside(square, 0)] == BODY) and not np.any(np.all(rgba[_inside(square - [40, 0], 0)] == BODY,
                                                                          axis=-1))    # drawn where it went


def test_a_footprint_in_the_world_frame_is_in_metres(client):
    before = _latest_stats(client)
    metres = [(0.5, 0.5), (1.5, 0.5), (1.0, 1.2)]    # a triangle near the canvas's bottom-left corner
    after = _send(client, "arm", _footprint(metres, frame="map", stamp=50.0))
    assert after["refused"] == before["refused"]
    _frame(client)
    pixels = [(x / RES, H - y / RES) for x, y in metres]
    rgba = _frame(client)
    assert not _sand(rgba)[_inside(pixels, 0)].any()


@pytest.mark.parametrize("points, frame, says", [
    ([(1, 1), (5, 1), (float("nan"), 5)], "", "finite"),
    ([(1, 1), (5, 1), (float("inf"), 5)], "", "finite"),
    ([], "", "0 points"),
    ([(1, 1), (5, 1)], "", "2 points"),
    ([(0, 0), (8, 8), (8, 0), (0, 8)], "", "crosses itself"),
    ([(1, 1), (5, 1), (5, 5)], "odom", "not the world frame"),
])
def test_a_bad_footprint_is_refused_and_counted(client, points, frame, says):
    before = _latest_stats(client)
    client.pubs["arm"].publish(_footprint(points, frame=frame))
    client.wait_for(lambda: _latest_stats(client)["refused"] > before["refused"], 15, "the refusal")
    assert _latest_stats(client)["footprints_received"] == before["footprints_received"] + 1


def test_a_footprint_of_a_million_vertices_is_refused_without_stalling(client):
    msg = PolygonStamped()
    msg.polygon.points = [Point32(x=float(i % 50), y=float(i // 50 % 50), z=0.0) for i in range(10**6)]
    before = _latest_stats(client)
    client.pubs["arm"].publish(msg)
    client.wait_for(lambda: _latest_stats(client)["refused"] > before["refused"], 60, "the refusal")
    _frame(client)    # and the node still steps


def test_a_body_not_renewed_is_taken_away(client):
    _send(client, "arm", _footprint([(60, 10), (70, 10), (65, 20)], stamp=200.0))
    client.wait_for(lambda: _latest_stats(client)["bodies"] == 0, 20, "every body timed out")
    assert _latest_stats(client)["bodies_timed_out"] >= 2


def test_footprints_faster_than_the_frames_are_counted_and_go_to_the_newest(client):
    """Two footprints between two ticks: the first is passed over (counted), the body goes to the
    second, and every footprint sent is received and accounted for."""
    before = _latest_stats(client)
    first = np.array([[60, 10], [70, 10], [70, 20], [60, 20]], float)
    for k, shift in enumerate((0.0, 4.0, 8.0)):     # paused: no tick between them
        client.pubs["arm"].publish(_footprint(first + [shift, 0.0], stamp=300.0 + 0.1 * k))
    client.wait_for(lambda: _latest_stats(client)["footprints_received"] >= before["footprints_received"] + 3, 15,
                    "the footprints")
    for _ in range(5):      # (a move, where a tick came between two of them, lasts at most their 0.2 s)
        rgba = _frame(client)
    s = _latest_stats(client)
    assert s["footprints_replaced"] >= before["footprints_replaced"] + 1
    assert np.all(rgba[_inside(first + [8.0, 0.0], 0)] == BODY)       # at the newest
