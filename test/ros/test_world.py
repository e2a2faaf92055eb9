"""The node placed in a frame (world_frame, resolution, origin): ~/cloud and ~/map in it, built
only while subscribed and stamped like the frame, overlaying cell for cell; explosions and forces
in metres from that frame, pixels from an empty one, and any other frame refused and counted."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import AccelStamped, PointStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid  # noqa: E402
from sensor_msgs.msg import Image, PointCloud2  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from pixelsand_ros.world import CLOUD_DTYPE, OCCUPIED  # noqa: E402
from ..ros_harness import Client, image_array, start_node, stats, stop_node  # noqa: E402

W, H, RES, ORIGIN = 96, 64, 0.05, (1.0, 2.0, 0.5)
NODE = "/pixelsand"


@pytest.fixture(scope="module")
def client():
    proc = start_node(f"width:={W}", f"height:={H}", "rate:=15.0", "world_frame:=map", f"resolution:={RES}",
                      f"origin:=[{ORIGIN[0]}, {ORIGIN[1]}, {ORIGIN[2]}]")
    c = Client()
    for msg_type, topic in ((Image, "image"), (PointCloud2, "cloud"), (OccupancyGrid, "map")):
        c.subscribe(msg_type, f"{NODE}/{topic}", topic)
    c.subscribe(DiagnosticStatus, f"{NODE}/stats", "stats", depth=10)
    c.wait_for(lambda: all(c.received[k] for k in ("image", "cloud", "map")), 30, "image, cloud and map")
    assert c.call(SetBool, f"{NODE}/pause", SetBool.Request(data=True)).success
    yield c
    c.close()
    status, _, out = stop_node(proc)
    assert status == 0, out


def _stepped(c: Client) -> tuple:
    """One frame by hand (paused): its image, cloud and map, all of that tick (matched by stamp: a
    paused node also publishes its last frame again once a second)."""
    for key in ("image", "cloud", "map"):
        c.received[key].clear()
    assert c.call(Trigger, f"{NODE}/step", Trigger.Request()).success

    def of_one_tick():
        stamps = [{(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in c.received[k]}
                  for k in ("image", "cloud", "map")]
        common = set(stamps[0]) & set(stamps[1]) & set(stamps[2])
        return tuple(s[max(common)] for s in stamps) if common else None

    c.wait_for(lambda: of_one_tick() is not None, 15, "the stepped frame on every topic")
    return of_one_tick()


def _latest_stats(c: Client) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 15, "stats")
    return stats(c.received["stats"][-1][1])


def _cell_centre(info, col: int, row: int) -> tuple[float, float]:
    """Where a map display draws cell (col, row)'s centre, from the map's own metadata."""
    q = info.origin.orientation
    yaw = 2 * math.atan2(q.z, q.w)
    u, v = (col + 0.5) * info.resolution, (row + 0.5) * info.resolution
    return (info.origin.position.x + math.cos(yaw) * u - math.sin(yaw) * v,
            info.origin.position.y + math.sin(yaw) * u + math.cos(yaw) * v)


def test_cloud_and_map_lie_in_the_world_frame_cell_for_cell_stamped_like_the_frame(client):
    image, cloud, grid = _stepped(client)
    assert cloud.header.stamp == image.header.stamp == grid.header.stamp
    assert cloud.header.frame_id == grid.header.frame_id == "map"
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "rgb"] and cloud.is_dense and cloud.point_step == 16
    rgba = image_array(image)
    rows, cols = np.nonzero(rgba[..., 3])
    points = np.frombuffer(bytes(cloud.data), CLOUD_DTYPE)
    assert cloud.width == len(points) == len(rows) > 0
    info = grid.info
    assert (info.width, info.height) == (W, H) and info.resolution == pytest.approx(RES)
    cells = np.array(grid.data, np.int8).reshape(H, W)
    assert (cells == OCCUPIED).sum() == len(rows)
    for point, row, col in list(zip(points, rows, cols))[::97]:
        assert cells[H - 1 - row, col] == OCCUPIED
        assert np.allclose((point["x"], point["y"]), _cell_centre(info, col, H - 1 - row), atol=1e-4)
        packed = np.array([point["rgb"]], np.float32).view(np.uint32)[0]
        assert packed == (int(rgba[row, col, 0]) << 16 | int(rgba[row, col, 1]) << 8 | int(rgba[row, col, 2]))


def test_cloud_and_map_are_read_back_only_while_subscribed(client):
    _stepped(client)
    before = _latest_stats(client)
    assert before["readback_cloud"] >= 1 and before["readback_map"] >= 1
    for key in ("cloud", "map"):
        client.unsubscribe(key)
    client.spin_for(0.5)
    client.received["image"].clear()
    assert client.call(Trigger, f"{NODE}/step", Trigger.Request()).success
    client.wait_for(lambda: client.received["image"], 15, "a frame")
    after = _latest_stats(client)
    assert (after["readback_cloud"], after["readback_map"]) == (before["readback_cloud"], before["readback_map"])
    client.subscribe(PointCloud2, f"{NODE}/cloud", "cloud")
    client.subscribe(OccupancyGrid, f"{NODE}/map", "map")


def _explosion(frame: str, x: float, y: float, z: float) -> PointStamped:
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = x, y, z
    return msg


def test_an_explosion_in_the_world_frame_is_in_metres_and_another_frame_is_refused(client):
    pub = client.node.create_publisher(PointStamped, f"{NODE}/explosion", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "the explosion subscriber")
    before = _latest_stats(client)
    # the canvas's centre in the frame: (W/2, H/2) px from the bottom-left corner, turned by yaw
    u, v = W / 2 * RES, H / 2 * RES
    cx = ORIGIN[0] + math.cos(ORIGIN[2]) * u - math.sin(ORIGIN[2]) * v
    cy = ORIGIN[1] + math.sin(ORIGIN[2]) * u + math.cos(ORIGIN[2]) * v
    pub.publish(_explosion("map", cx, cy, 5.0))            # 5 m/s: 100 px/s
    pub.publish(_explosion("odom", cx, cy, 5.0))           # no TF here: refused
    pub.publish(_explosion("map", cx + 1e4, cy, 5.0))      # far off the canvas: refused
    client.wait_for(lambda: _latest_stats(client)["explosions_received"] >= before["explosions_received"] + 1,
                    15, "the explosion in metres")
    after = _latest_stats(client)
    assert after["explosions_received"] == before["explosions_received"] + 1
    assert after["refused"] == before["refused"] + 2
    client.node.destroy_publisher(pub)


def test_a_force_in_the_world_frame_turns_with_the_canvas(client):
    pub = client.node.create_publisher(AccelStamped, f"{NODE}/force", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "the force subscriber")
    gravity = _latest_stats(client)
    msg = AccelStamped()
    msg.header.frame_id = "map"
    msg.accel.linear.x = 2.0                                # 2 m/s² along the frame's x
    pub.publish(msg)
    want_x, want_y = 2.0 * math.cos(ORIGIN[2]) / RES, 2.0 * math.sin(ORIGIN[2]) / RES   # image y is down
    client.wait_for(lambda: abs(_latest_stats(client)["gravity_x"] - (gravity["gravity_x"] + want_x)) < 1e-6,
                    15, "the force in px/s²")
    assert _latest_stats(client)["gravity_y"] == pytest.approx(gravity["gravity_y"] + want_y)
    msg.accel.linear.x = 0.0                                # zero clears it
    pub.publish(msg)
    client.wait_for(lambda: _latest_stats(client)["gravity_x"] == gravity["gravity_x"], 15, "the force cleared")
    client.node.destroy_publisher(pub)
