"""Hostile but realistic input against the node: values valid alone but not
together, unbounded work, bursts, huge images, and refusals that must be told
apart. Assertions are on counts and stamps, never on wall-clock rates."""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import AccelStamped, PointStamped  # noqa: E402
from rclpy._rclpy_pybind11 import RCLError  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.time import Time  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from rcl_interfaces.msg import Parameter as ParamMsg  # noqa: E402
from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402

from ..ros_harness import (Client, first_frame, get_parameter, parameter_value, set_parameter, start_node,  # noqa: E402
                           stats, stop_node, wait_exit)
from pixelsand_ros.images import write_png  # noqa: E402

W, H = 64, 48


def _stats(c: Client, key: str = "stats") -> dict:
    c.wait_for(lambda: c.received[key], 10, "stats")
    return stats(c.received[key][-1][1])


def _fresh_stats(c: Client, key: str = "stats") -> dict:
    c.received[key].clear()
    return _stats(c, key)


def _publisher(c: Client, msg_type, topic: str, depth: int = 10):
    pub = c.node.create_publisher(msg_type, topic, QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
    c.wait_for(lambda: pub.get_subscription_count() > 0, 10, f"a subscriber on {topic}")
    return pub


def _matched(c: Client, pub, msg) -> int:
    """Wait until the node's ~/explosion has matched ``pub``: a message sent every 0.2 s until one is
    taken, then until two reports agree (what was sent meanwhile is in); returns the explosions received
    then. The publisher seeing the subscription is not enough: discovery runs each way on its own, and
    what a writer sends before the reader has matched it that reader never hears of, neither received
    nor lost (a burst from a new depth-5 publisher came out short by what it sent first), so only what is
    sent after this counts."""
    c.wait_for(lambda: pub.get_subscription_count() > 0, 10, "the node's subscription")
    before, end = _fresh_stats(c)["explosions_received"], time.monotonic() + 30
    while _fresh_stats(c)["explosions_received"] == before:
        if time.monotonic() > end:
            raise AssertionError("the node took none of the explosions sent over 30 s")
        pub.publish(msg)
        c.spin_for(0.2)
    received, last = _fresh_stats(c)["explosions_received"], None
    while received != last:
        last, received = received, _fresh_stats(c)["explosions_received"]
    return received


def _publish_waiting(c: Client, pub, msg, timeout: float = 30.0) -> None:
    """``pub.publish(msg)``, waiting while a reliable KEEP_ALL writer's history is full: Fast DDS blocks
    a write for 100 ms there, then refuses it ("cannot publish data") until the reader has taken some
    (on a busy machine a burst can outrun the node); a publisher that floods has to wait as here."""
    end = time.monotonic() + timeout
    while True:
        try:
            pub.publish(msg)
            return
        except RCLError as exc:
            if "cannot publish data" not in str(exc) or time.monotonic() > end:
                raise
            c.spin_for(0.05)


def test_force_and_gravity_are_checked_together():
    with first_frame(f"width:={W}", f"height:={H}", name="sum") as (proc, c, _):
        c.subscribe(DiagnosticStatus, "/sum/stats", "stats")
        force = _publisher(c, AccelStamped, "/sum/force")
        msg = AccelStamped()
        msg.accel.linear.y = 1e9            # within ±1e9 alone; plus gravity's 300 it is not
        force.publish(msg)
        c.wait_for(lambda: _stats(c)["refused"] >= 1, 10, "the force refused")
        msg.accel.linear.y = 5e8            # accepted: 5e8 + 300
        force.publish(msg)
        c.spin_for(0.3)
        ok, reason = set_parameter(c, "/sum", "gravity", [0.0, 6e8])     # 6e8 + 5e8 > 1e9
        assert not ok and "plus ~/force" in reason, reason
        assert set_parameter(c, "/sum", "gravity", [0.0, 1e8])[0]
        c.received["image"].clear()
        c.wait_for(lambda: len(c.received["image"]) >= 3, 10, "frames after the refusals")
        assert proc.poll() is None and _fresh_stats(c)["errors"] == 0


@pytest.mark.slow
def test_a_tick_is_bounded_in_wall_time_and_sigint_still_ends_it_at_once():
    with first_frame("width:=320", "height:=240", "time_scale:=100.0", "max_substeps_per_frame:=1000000",
                     "image:=builtin:dense", "resting:=false", name="busy") as (proc, c, _):
        c.subscribe(DiagnosticStatus, "/busy/stats", "stats")
        c.wait_for(lambda: _stats(c)["ticks_cut"] >= 2, 30, "ticks cut at their budget")
        s = _stats(c)
        assert s["dropped_s"] > 0 and s["frames"] >= 2
        status, seconds, out = stop_node(proc, signal.SIGINT)
    assert status == 0, out
    assert seconds < 3.0, seconds        # 1 s on a quiet machine; room for a loaded one
    assert "Traceback" not in out


@pytest.mark.parametrize("first,second,delay", [
    (signal.SIGINT, signal.SIGINT, 0.05), (signal.SIGINT, signal.SIGTERM, 0.2),
    (signal.SIGTERM, signal.SIGINT, 0.1), (signal.SIGTERM, signal.SIGTERM, 0.3)],
    ids=["int-int", "int-term", "term-int", "term-term"])
def test_signals_during_shutdown_still_end_with_status_zero(first, second, delay):
    """launch and systemd send SIGINT then SIGTERM: the later ones land while the node shuts down,
    and once Python's exit had put the default handlers back they ended the process by the signal."""
    with first_frame(f"width:={W}", f"height:={H}", name="twice") as (proc, _, _):
        proc.send_signal(first)
        for _ in range(3):
            time.sleep(delay)
            if proc.poll() is None:
                proc.send_signal(second)
        out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "Traceback" not in out


def test_bursts_are_received_in_full_and_counters_add_up():
    with first_frame(f"width:={W}", f"height:={H}", "rate:=10.0", name="burst") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/burst/stats", "stats")
        boom = _publisher(c, PointStamped, "/burst/explosion", depth=1000)
        msg = PointStamped()
        for i in range(1000):
            msg.point.x, msg.point.y = float(i % W), float(i % H)
            boom.publish(msg)
        c.wait_for(lambda: _fresh_stats(c)["explosions_received"] == 1000, 30, "all 1000 received")

        def settled() -> bool:
            s = _fresh_stats(c)
            return s["explosions_queued"] == 0 and s["explosions_received"] == \
                s["explosions_applied"] + s["explosions_dropped"]
        c.wait_for(settled, 10, "received = applied + dropped")

        client = c.node.create_client(SetBool, "/burst/pause", qos_profile=QoSProfile(depth=200))
        c.wait_for(client.service_is_ready, 10, "the pause service")
        futures = [client.call_async(SetBool.Request(data=i % 2 == 1)) for i in range(100)]
        c.wait_for(lambda: all(f.done() for f in futures), 30, "100 answers")
        assert all(f.result().success for f in futures)


@pytest.mark.slow
def test_every_explosion_is_received_or_counted_lost():
    """~/explosion keeps every message (KEEP_ALL): a reliable KEEP_ALL publisher's 10,000 in a burst
    all arrive (a depth of 2000 took 792 of them); what a shallow publisher's history discards
    before the node takes it is counted in explosions_lost, so received + lost = sent."""
    with first_frame(f"width:={W}", f"height:={H}", "rate:=10.0", name="flood") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/flood/stats", "stats")
        every = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        boom = c.node.create_publisher(PointStamped, "/flood/explosion", every)
        msg = PointStamped()
        start = _matched(c, boom, msg)
        for i in range(10_000):
            msg.point.x, msg.point.y = float(i % W), float(i % H)
            _publish_waiting(c, boom, msg)
        c.wait_for(lambda: _fresh_stats(c)["explosions_received"] == start + 10_000, 120, "all 10,000 received")
        assert _stats(c)["explosions_lost"] == 0
        shallow = _publisher(c, PointStamped, "/flood/explosion", depth=5)
        start = _matched(c, shallow, msg)
        for _ in range(5_000):
            shallow.publish(msg)

        def accounted() -> bool:
            s = _fresh_stats(c)
            return s["explosions_received"] + s["explosions_lost"] == start + 5_000
        c.wait_for(accounted, 120, "received + lost = sent")
        assert _stats(c)["errors"] == 0


def test_frame_stamps_increase_through_image_loads_resets_and_explosions():
    """A load applied during a tick published its frame with a later time than the tick's own
    frame after it: stamps went back by a few ms (message_filters, rosbag2 and TF expect them
    to increase)."""
    with first_frame(f"width:={W}", f"height:={H}", "rate:=60.0", name="stamps") as (_, c, _):
        c.subscribe(Image, "/stamps/image", "frames", depth=1000)
        c.subscribe(DiagnosticStatus, "/stamps/stats", "stats")
        images = _publisher(c, Image, "/stamps/reset_image")
        boom = _publisher(c, PointStamped, "/stamps/explosion")
        reset = c.node.create_client(Trigger, "/stamps/reset")
        c.wait_for(reset.service_is_ready, 10, "the reset service")
        picture = np.zeros((H, W, 4), np.uint8)
        for i in range(40):
            picture[...] = 0
            picture[10 + i % 20:30, 5:60] = (200, 120, 60, 255)
            images.publish(Image(height=H, width=W, encoding="rgba8", step=W * 4, data=picture.tobytes()))
            boom.publish(PointStamped())
            if i % 5 == 0:
                reset.call_async(Trigger.Request())
            c.spin_for(0.1)
        c.wait_for(lambda: _fresh_stats(c)["images_loaded"] >= 20, 30, "the images loaded")
        stamps = [Time.from_msg(msg.header.stamp).nanoseconds for _, msg in c.received["frames"]]
    backwards = [(a, b) for a, b in zip(stamps, stamps[1:]) if b <= a]
    assert len(stamps) > 100 and not backwards, (len(stamps), backwards[:5])


def test_a_parameter_reply_is_the_truth_about_an_image_that_will_not_load(tmp_path):
    """An image that fails to decode fails its request before the reply: an atomic set of it with
    rate changes neither, a plain set of both reports each one's own outcome, and nothing is
    reverted afterwards (it used to reply success, then put image back)."""
    whole = np.zeros((48, 64, 4), np.uint8)
    whole[20:40, 10:50] = (200, 180, 90, 255)
    write_png(tmp_path / "whole.png", whole)
    (tmp_path / "cut.png").write_bytes((tmp_path / "whole.png").read_bytes()[:90])
    with first_frame(f"width:={W}", f"height:={H}", name="truth") as (proc, c, _):
        c.subscribe(DiagnosticStatus, "/truth/stats", "stats")
        cut = [ParamMsg(name="rate", value=parameter_value(20.0)),
               ParamMsg(name="image", value=parameter_value(str(tmp_path / "cut.png")))]
        atomic = c.call(SetParametersAtomically, "/truth/set_parameters_atomically",
                        SetParametersAtomically.Request(parameters=cut)).result
        assert not atomic.successful and "image" in atomic.reason and "truncated" in atomic.reason, atomic.reason
        assert get_parameter(c, "/truth", "rate") == 30.0
        plain = c.call(SetParameters, "/truth/set_parameters", SetParameters.Request(parameters=cut)).results
        assert [r.successful for r in plain] == [True, False], plain
        assert set_parameter(c, "/truth", "image", str(tmp_path / "whole.png")) == (True, "")
        c.wait_for(lambda: _fresh_stats(c)["images_loaded"] >= 1, 30, "the whole PNG loaded")
        c.spin_for(0.5)
        assert get_parameter(c, "/truth", "image") == str(tmp_path / "whole.png")
        assert get_parameter(c, "/truth", "rate") == 20.0
        assert _fresh_stats(c)["refused"] == 2 and proc.poll() is None


@pytest.mark.slow
def test_big_images_load_while_frames_keep_coming(tmp_path):
    big = np.zeros((3000, 4000, 4), np.uint8)
    big[1000:2000, 500:3500] = (90, 200, 120, 255)
    write_png(tmp_path / "big.png", big)
    with first_frame(f"width:={W}", f"height:={H}", name="loader") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/loader/stats", "stats", depth=50)
        assert set_parameter(c, "/loader", "image", str(tmp_path / "big.png")) == (True, "")   # decoded first
        c.wait_for(lambda: _fresh_stats(c)["images_loaded"] >= 1, 60, "the PNG loaded")
        pub = _publisher(c, Image, "/loader/reset_image", depth=2)
        pub.publish(Image(height=3000, width=4000, encoding="rgba8", step=16000, data=big.tobytes()))
        c.wait_for(lambda: _fresh_stats(c)["images_loaded"] >= 2, 60, "the message decoded")
        assert _stats(c)["ticks_while_loading"] >= 1     # (applied by a tick: decoded off the executor)
        c.received["image"].clear()
        c.wait_for(lambda: c.received["image"], 10, "a frame after it")
        frame = np.frombuffer(bytes(c.received["image"][-1][1].data), np.uint8).reshape(H, W, 4)
        assert frame[..., 3].any() and _stats(c)["errors"] == 0


@pytest.mark.slow
def test_different_refusals_are_each_logged():
    proc = start_node(f"width:={W}", f"height:={H}", name="warner")
    c = Client("warner_client")
    try:
        c.subscribe(Image, "/warner/image", "image")
        c.wait_for(lambda: c.received["image"], 30, "a frame")
        boom = _publisher(c, PointStamped, "/warner/explosion")
        for x in (math.nan, 1e7, 1e7 + 1, math.nan):      # two kinds, each sent twice
            msg = PointStamped()
            msg.point.x = x
            boom.publish(msg)
        ok, _ = set_parameter(c, "/warner", "bounce", 3.0)
        assert not ok
        c.spin_for(1.0)
    finally:
        c.close()
        _, _, out = stop_node(proc)
    warnings = [line for line in out.splitlines() if "refused" in line]
    assert sum("non-finite" in w for w in warnings) == 1, out          # throttled per kind...
    assert sum("far off" in w for w in warnings) == 1, out
    assert sum("parameter bounce" in w for w in warnings) == 1, out    # ...and rclpy's refusals too


@pytest.mark.parametrize("entry,word", [
    ("explosions: [{at: 1.0, x: 0.5, y: 0.5, strength: 100.0, radius: .nan}]", "explosions[0].radius"),
    ("explosions: [{at: 0.0, x: 0.5, y: 0.5, strength: 100.0, radius: 0.1, every: 1.0e-9}]", "every"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: 10, speed: [.nan, 0.0]}]", "emitters[0].speed"),
])
def test_a_bad_scene_entry_fails_at_start_with_one_line(tmp_path, entry, word):
    path = tmp_path / "bad.yaml"
    path.write_text(f"canvas: {{width: 40, height: 24}}\n{entry}\n")
    status, out = wait_exit(start_node(f"scene:={path}"))
    errors = [line for line in out.splitlines() if line.startswith("pixelsand_node: error:")]
    assert status == 1 and len(errors) == 1 and "bad.yaml" in errors[0] and word in errors[0], out
    assert "Traceback" not in out


@pytest.mark.slow
def test_reset_bursts_are_all_answered():
    with first_frame(f"width:={W}", f"height:={H}", name="resets") as (_, c, _):
        client = c.node.create_client(Trigger, "/resets/reset", qos_profile=QoSProfile(depth=200))
        c.wait_for(client.service_is_ready, 10, "the reset service")
        started = time.monotonic()
        futures = [client.call_async(Trigger.Request()) for _ in range(100)]
        c.wait_for(lambda: all(f.done() for f in futures), 60, f"100 answers ({time.monotonic() - started:.1f} s)")
        assert all(f.result().success for f in futures)


@pytest.mark.slow
def test_sigint_during_a_single_huge_step_ends_the_process_within_a_second():
    """A 6000x6000 numpy step takes many seconds; the node leaves without waiting for it."""
    proc = start_node("width:=6000", "height:=6000", "backend:=numpy", "image:=builtin:dense", "resting:=false",
                      name="huge")
    for line in proc.stdout:            # started: the first tick's step begins right after this line
        if "pixelsand: 6000x6000" in line:
            break
    time.sleep(2.0)
    status, seconds, out = stop_node(proc, signal.SIGINT, timeout=30)
    assert status == 0, out
    assert seconds < 3.0, seconds        # about 0.8 s on a quiet machine
    assert "exiting without waiting" in out and "Traceback" not in out
