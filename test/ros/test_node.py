"""The node through its executable, driven by a real rclpy client: frames,
inputs, services, parameters, bad input, QoS and readback economy."""

from __future__ import annotations

import math
import struct
import time
import zlib

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import AccelStamped, PointStamped  # noqa: E402
from sensor_msgs.msg import Image, Imu  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ..ros_harness import Client, image_array, set_parameter, start_node, stats, stop_node  # noqa: E402
from pixelsand_ros.images.codec import decode_image  # noqa: E402
from pixelsand_ros.images import builtin, fit_to_canvas, read_png, write_png  # noqa: E402

W, H, RATE, MAX_SPEED = 160, 120, 15.0, 240.0
STEPS_PER_FRAME = int(MAX_SPEED / RATE)
NODE = "/pixelsand"


@pytest.fixture(scope="module")
def node():
    proc = start_node(f"width:={W}", f"height:={H}", f"rate:={RATE}", "seed:=1")
    yield proc
    status, _, out = stop_node(proc)
    assert status == 0, out


@pytest.fixture(scope="module")
def client(node):
    c = Client()
    c.subscribe(Image, f"{NODE}/image", "image")
    c.subscribe(DiagnosticStatus, f"{NODE}/stats", "stats", depth=10)
    c.wait_for(lambda: c.received["image"], 30, "the first frame")
    yield c
    c.close()


def latest_stats(c: Client) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 15, "stats")
    return stats(c.received["stats"][-1][1])


def next_frame(c: Client, key: str = "image"):
    c.received[key].clear()
    c.wait_for(lambda: c.received[key], 15, f"a frame on {key}")
    return c.received[key][-1][1]


def pause(c: Client, on: bool = True) -> None:
    assert c.call(SetBool, f"{NODE}/pause", SetBool.Request(data=on)).success


def set_param(c: Client, name: str, value) -> tuple[bool, str]:
    return set_parameter(c, NODE, name, value)


def test_frames_at_rate_with_monotonic_stamps(client):
    pause(client, False)
    client.received["image"].clear()
    client.wait_for(lambda: len(client.received["image"]) >= 20, 30, "20 frames")
    frames = client.received["image"]
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in frames]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    # never faster than the rate (a busy machine can only make it slower)
    assert np.median(np.diff(stamps)) >= 0.8 / RATE
    msg = frames[-1][1]
    assert (msg.width, msg.height, msg.encoding, msg.step, msg.is_bigendian) == (W, H, "rgba8", W * 4, 0)
    assert msg.header.frame_id == "pixelsand"
    assert len(msg.data) == H * W * 4
    # the picture changes under gravity
    assert not np.array_equal(image_array(frames[0][1]), image_array(msg))


def test_speed_map_is_finite_and_bounded(client):
    client.subscribe(Image, f"{NODE}/speed", "speed")
    msg = next_frame(client, "speed")
    v = image_array(msg)
    assert msg.encoding == "32FC2" and msg.step == W * 8 and v.shape == (H, W, 2)
    assert np.isfinite(v).all() and np.abs(v).max() <= MAX_SPEED
    assert np.abs(v).max() > 0


def test_speed_color_is_rgba8(client):
    client.subscribe(Image, f"{NODE}/speed_color", "speed_color")
    msg = next_frame(client, "speed_color")
    assert msg.encoding == "rgba8" and (msg.width, msg.height) == (W, H)
    # zero speed is 0.5 → 128 in r and g
    img = image_array(msg)
    assert (img[..., 3] == 255).all() and np.median(img[..., 0]) in (127, 128)
    client.unsubscribe("speed_color")


@pytest.mark.parametrize("encoding,channels", [("mono8", 1), ("bgr8", 3), ("rgb8", 3)])
def test_other_encodings(client, encoding, channels):
    pause(client)
    rgba = image_array(next_frame(client))
    assert set_param(client, "encoding", encoding)[0]
    msg = next_frame(client)
    img = image_array(msg)
    assert msg.encoding == encoding and msg.step == W * channels and img.shape == (H, W, channels)
    if encoding == "bgr8":
        np.testing.assert_array_equal(img, rgba[..., 2::-1])
    elif encoding == "rgb8":
        np.testing.assert_array_equal(img, rgba[..., :3])
    else:
        assert ((img[..., 0] > 0) == (rgba[..., 3] > 0)).all()
    assert set_param(client, "encoding", "rgba8")[0]
    pause(client, False)


@pytest.mark.parametrize("name,encoding", [("move", "32FC2"), ("intent", "mono8"), ("delete", "mono8")])
def test_debug_maps_only_while_subscribed(client, name, encoding):
    before = latest_stats(client)["readback_debug"]
    client.spin_for(0.6)
    assert latest_stats(client)["readback_debug"] == before     # nobody listens: nothing read
    pause(client, False)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())   # the pour again: sand falls for a while
    client.subscribe(Image, f"{NODE}/debug/{name}", name)
    frames = client.received[name]
    # each frame's map is of its last step: the frame the reset publishes at once shows none, and a
    # starved tick may run none either, so a moving particle shows within a few frames, not at once
    moving = (lambda m: True) if encoding == "32FC2" else (lambda m: (image_array(m) != 8).any())
    client.wait_for(lambda: any(moving(m) for _, m in frames), 15, f"a frame on {name} with a step in it")
    client.unsubscribe(name)
    for _, msg in frames:
        data = image_array(msg)
        assert msg.encoding == encoding and data.shape[:2] == (H, W)
        if encoding == "32FC2":
            assert np.isfinite(data).all() and np.abs(data).max() <= 0.5 + 1e-6
        else:
            assert data.max() <= 9                              # a neighbour's index, 8 none, 9 leaving
    client.spin_for(0.6)


def test_speed_lines_on_the_image_only(client):
    assert set_param(client, "speed_lines", 0.9)[0]
    client.spin_for(1.0)
    shown = image_array(next_frame(client))
    assert ((shown[..., 3] > 0) & (shown[..., 3] < 255)).any()     # faded trail pixels on ~/image
    assert set_param(client, "speed_lines", 0.0)[0]
    client.spin_for(0.3)
    assert set(np.unique(image_array(next_frame(client))[..., 3])) <= {0, 255}


def test_reset_restores_initial_image_byte_for_byte(client):
    pause(client)
    assert client.call(Trigger, f"{NODE}/reset", Trigger.Request()).success
    frame = image_array(next_frame(client))
    np.testing.assert_array_equal(frame, builtin("pour", W, H, seed=1))
    pause(client, False)
    client.unsubscribe("speed")


def test_pause_freezes_and_step_advances_one_frame(client):
    pause(client)
    a = image_array(next_frame(client))
    client.spin_for(0.5)
    b = image_array(next_frame(client))
    np.testing.assert_array_equal(a, b)
    steps = latest_stats(client)["steps"]
    res = client.call(Trigger, f"{NODE}/step", Trigger.Request())
    assert res.success, res.message
    after = latest_stats(client)
    assert after["steps"] - steps == STEPS_PER_FRAME
    assert after["paused"] == 1
    pause(client, False)
    assert not client.call(Trigger, f"{NODE}/step", Trigger.Request()).success   # only while paused


def _wait_received(client, counter: str, before: float, resend=None) -> dict:
    """The stats once ``counter`` went past ``before``; ``resend`` (a publish) is called again meanwhile
    (~/imu is best effort, as sensors publish it: one message may be lost)."""
    end = time.monotonic() + 15
    while time.monotonic() < end:
        s = latest_stats(client)
        if s[counter] > before:
            return s
        if resend is not None:
            resend()
    raise AssertionError(f"{counter} never increased")


def test_explosion_shows_in_next_frame(client):
    pause(client)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    before = latest_stats(client)["explosions_received"]
    pub = client.node.create_publisher(PointStamped, f"{NODE}/explosion", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "explosion subscriber")
    msg = PointStamped()
    msg.point.x, msg.point.y, msg.point.z = W / 2, H * 0.4, 2000.0
    pub.publish(msg)
    _wait_received(client, "explosions_received", before)
    client.subscribe(Image, f"{NODE}/speed", "speed")
    client.call(Trigger, f"{NODE}/step", Trigger.Request())
    v = image_array(next_frame(client, "speed"))
    near = v[int(H * 0.4) - 15:int(H * 0.4) + 15, W // 2 - 15:W // 2 + 15]
    assert np.abs(near[..., 0]).max() > 100        # pushed sideways, away from the centre
    assert np.abs(v[:, :20, 0]).max() == 0          # far away: untouched (falling straight)
    client.node.destroy_publisher(pub)
    pause(client, False)


def test_force_changes_the_drift(client):
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    pub = client.node.create_publisher(AccelStamped, f"{NODE}/force", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "force subscriber")
    client.subscribe(Image, f"{NODE}/speed", "speed")
    msg = AccelStamped()
    msg.accel.linear.x, msg.accel.linear.y = 400.0, -300.0    # sideways, cancels gravity
    pub.publish(msg)
    client.spin_for(0.4)      # the column drifts right; by 1 s it has come to rest against the wall
    v = image_array(next_frame(client, "speed"))
    moving = np.abs(v).sum(-1) > 0
    assert moving.any() and v[moving][:, 0].mean() > 20
    msg.accel.linear.x = msg.accel.linear.y = 0.0      # zero clears the force
    pub.publish(msg)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    client.spin_for(1.0)
    v = image_array(next_frame(client, "speed"))
    assert np.abs(v[..., 0]).max() < 1.0 and v[..., 1].max() > 50
    client.node.destroy_publisher(pub)


def _wait_gravity(c: Client, x: float, y: float) -> dict:
    end = time.monotonic() + 15
    while time.monotonic() < end:
        s = latest_stats(c)
        if math.isclose(s["gravity_x"], x, abs_tol=1e-6) and math.isclose(s["gravity_y"], y, rel_tol=1e-9):
            return s
    raise AssertionError(f"gravity never became ({x}, {y}): {s['gravity_x']}, {s['gravity_y']}")


@pytest.mark.slow
def test_imu_tilts_the_sand(client):
    """~/imu, once imu_scale is set: gravity is minus the measured acceleration along the axes
    imu_axes names; the robot rolled right (REP 103: +roll) makes the sand slide right."""
    pub = client.node.create_publisher(Imu, f"{NODE}/imu", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "imu subscriber")
    msg = Imu()
    msg.linear_acceleration.z = 9.81          # level, at rest: the reaction to gravity points up
    before = latest_stats(client)
    _wait_received(client, "imu_received", before["imu_received"], lambda: pub.publish(msg))
    _wait_gravity(client, 0.0, 300.0)          # imu_scale 0: off, gravity from the parameter
    assert set_param(client, "imu_scale", 20.0)[0]
    _wait_gravity(client, 0.0, 20.0 * 9.81)    # the reading that had arrived is taken at once
    roll = math.radians(30.0)                  # right side down: up is now towards the body's left (+y)
    msg.linear_acceleration.y, msg.linear_acceleration.z = 9.81 * math.sin(roll), 9.81 * math.cos(roll)
    pub.publish(msg)
    gx, gy = 20.0 * 9.81 * math.sin(roll), 20.0 * 9.81 * math.cos(roll)
    _wait_gravity(client, gx, gy)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    client.spin_for(0.4)
    v = image_array(next_frame(client, "speed"))
    moving = np.abs(v).sum(-1) > 0
    assert moving.any() and v[moving][:, 0].mean() > 10      # sliding right as it falls

    refused = latest_stats(client)["refused"]
    bad = Imu()
    bad.linear_acceleration.z = math.nan
    no_accel = Imu()
    no_accel.linear_acceleration.z = 9.81
    no_accel.linear_acceleration_covariance[0] = -1.0         # sensor_msgs/Imu: no estimate of this field
    huge = Imu()
    huge.linear_acceleration.y = 1e8                          # 2e9 px/s²: over the limit
    for m in (bad, no_accel, huge):
        refused = _wait_received(client, "refused", refused, lambda m=m: pub.publish(m))["refused"]
    _wait_gravity(client, gx, gy)                             # none of them changed gravity
    for axes in (["x", "-x"], ["q", "y"], ["y"]):
        ok, reason = set_param(client, "imu_axes", axes)
        assert not ok and "imu_axes" in reason, reason
    assert set_param(client, "imu_axes", ["y", "-z"])[0]      # the body's left is image right now
    _wait_gravity(client, -gx, gy)
    assert set_param(client, "imu_scale", 0.0)[0]
    _wait_gravity(client, 0.0, 300.0)
    assert set_param(client, "imu_axes", ["-y", "-z"])[0]
    client.node.destroy_publisher(pub)


def _image_msg(img: np.ndarray, encoding: str) -> Image:
    m = Image()
    m.height, m.width = img.shape[:2]
    m.encoding = encoding
    m.step = img.shape[1] * (img.shape[2] if img.ndim == 3 else 1)
    m.data = np.ascontiguousarray(img).tobytes()
    return m


def test_reset_image_loads_and_fits(client):
    pause(client)
    pub = client.node.create_publisher(Image, f"{NODE}/reset_image", 2)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "reset_image subscriber")
    rng = np.random.default_rng(3)
    small = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    small[:20] = 0
    pub.publish(_image_msg(small, "bgr8"))
    expected = fit_to_canvas(decode_image("bgr8", 80, 60, 240, small.tobytes(), 10**6), W, H)
    client.wait_for(lambda: any(np.array_equal(image_array(m), expected) for _, m in client.received["image"]),
                    10, "the new image")
    client.node.destroy_publisher(pub)
    pause(client, False)


def test_image_parameter_loads_a_png(client, tmp_path):
    pause(client)
    img = np.zeros((30, 40, 4), np.uint8)
    img[10:20, 5:35] = (200, 40, 40, 255)
    path = tmp_path / "red.png"
    write_png(path, img)
    ok, reason = set_param(client, "image", str(path))
    assert ok, reason
    expected = fit_to_canvas(read_png(path), W, H)      # decoded off the executor: on a later tick
    client.wait_for(lambda: any(np.array_equal(image_array(m), expected) for _, m in client.received["image"]),
                    15, "the PNG on the canvas")
    ok, _ = set_param(client, "image", "builtin:pour")
    assert ok
    pour = builtin("pour", W, H, seed=1)
    client.wait_for(lambda: any(np.array_equal(image_array(m), pour) for _, m in client.received["image"]),
                    15, "the built-in image back")
    pause(client, False)


def _bomb_png(path, w=60000, h=60000):
    """A tiny PNG whose header claims w×h pixels."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
                     + chunk(b"IEND", b""))


@pytest.mark.parametrize("name,value,word", [
    ("rate", 1000.0, ""), ("rate", "fast", ""), ("transfer_ratio", 1.5, ""),
    ("gravity", [0.0, math.nan], "gravity"), ("gravity", [1.0], "gravity"),
    ("borders", ["closed", "lava", "open", "open"], "borders"), ("bounce", -1.0, ""),
    ("encoding", "yuv422", "encoding"), ("width", 64, ""), ("precision", "rgba8", ""),
    ("image", "/nonexistent/file.png", "does not exist"), ("image", "builtin:nothing", "unknown"),
    ("image", "NOTAPNG", "not a readable image"), ("image", "BOMB", "pixels"),
    ("explosion_radius", 0.0, ""), ("time_scale", math.inf, ""),
])
def test_bad_parameter_is_refused_and_changes_nothing(client, tmp_path, name, value, word):
    if value == "NOTAPNG":
        value = str(tmp_path / "text.png")
        (tmp_path / "text.png").write_text("not an image")
    elif value == "BOMB":
        value = str(tmp_path / "bomb.png")
        _bomb_png(tmp_path / "bomb.png")
    pause(client)
    before = image_array(next_frame(client))
    ok, reason = set_param(client, name, value)
    assert not ok
    assert word in reason
    client.spin_for(0.3)
    np.testing.assert_array_equal(image_array(next_frame(client)), before)
    pause(client, False)


@pytest.mark.parametrize("kind", ["nan_point", "far_off", "inf_force", "short_data", "unknown_encoding",
                                  "zero_size", "bad_step"])
def test_bad_input_is_refused_canvas_untouched(client, kind):
    pause(client)
    before_img = image_array(next_frame(client))
    before = latest_stats(client)
    if kind in ("nan_point", "far_off"):
        pub = client.node.create_publisher(PointStamped, f"{NODE}/explosion", 10)
        msg = PointStamped()
        msg.point.x, msg.point.y = (math.nan, 5.0) if kind == "nan_point" else (1e6, 5.0)
    elif kind == "inf_force":
        pub = client.node.create_publisher(AccelStamped, f"{NODE}/force", 10)
        msg = AccelStamped()
        msg.accel.linear.x = math.inf
    else:
        pub = client.node.create_publisher(Image, f"{NODE}/reset_image", 2)
        msg = _image_msg(np.full((10, 10, 4), 255, np.uint8), "rgba8")
        if kind == "short_data":
            msg.data = bytes(10)
        elif kind == "unknown_encoding":
            msg.encoding = "yuv422"
        elif kind == "zero_size":
            msg.width = msg.height = 0
            msg.data = b""
        else:
            msg.step = 3
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "subscriber")
    pub.publish(msg)
    after = _wait_received(client, "refused", before["refused"])
    assert after["explosions_received"] == before["explosions_received"]   # nothing queued
    np.testing.assert_array_equal(image_array(next_frame(client)), before_img)
    client.node.destroy_publisher(pub)
    pause(client, False)
    next_frame(client)   # still publishing


def test_explosion_flood_does_not_stall_frames(client):
    pub = client.node.create_publisher(PointStamped, f"{NODE}/explosion", 1000)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "explosion subscriber")
    before = latest_stats(client)
    msg = PointStamped()
    for sent in range(3000):
        msg.point.x, msg.point.y = float(sent % W), float(sent % H)
        pub.publish(msg)
        if sent % 200 == 0:
            client.executor.spin_once(timeout_sec=0)
    client.received["image"].clear()
    client.wait_for(lambda: len(client.received["image"]) >= 5, 30, "frames after the flood")

    def quiet() -> bool:
        s = latest_stats(client)
        return s["explosions_queued"] == 0 and s["explosions_received"] - before["explosions_received"] > 0
    client.wait_for(quiet, 10, "the flood applied")
    s = latest_stats(client)
    assert s["explosions_received"] == s["explosions_applied"] + s["explosions_dropped"]
    assert s["frames"] > before["frames"] and s["errors"] == 0
    client.node.destroy_publisher(pub)


def test_best_effort_and_reliable_subscribers_both_receive(client):
    client.subscribe(Image, f"{NODE}/image", "be", reliable=False)
    client.subscribe(Image, f"{NODE}/image", "rel", reliable=True)
    client.wait_for(lambda: len(client.received["be"]) >= 3 and len(client.received["rel"]) >= 3, 10,
                    "frames on both QoS kinds")


def test_no_subscriber_means_no_readback(client):
    # the module's client subscribes to ~/image; ~/speed_color has no subscriber now
    client.unsubscribe("speed_color")
    client.spin_for(0.5)   # let the node see the unsubscription
    first = latest_stats(client)
    client.wait_for(lambda: latest_stats(client)["readback_image"] >= first["readback_image"] + 10, 30,
                    "ten more image readbacks")
    last = latest_stats(client)
    assert last["readback_speed_color"] == first["readback_speed_color"]
    client.subscribe(Image, f"{NODE}/speed_color", "speed_color")
    next_frame(client, "speed_color")
    assert latest_stats(client)["readback_speed_color"] > last["readback_speed_color"]
    client.unsubscribe("speed_color")
