"""Start, stop and start-up failure of the node process; ROS arguments;
simulated time."""

from __future__ import annotations

import signal
import time

import pytest
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image

from ros_harness import ROOT_PARAMS, Client, first_frame, start_node, stop_node, wait_exit


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_exits_zero_within_two_seconds(sig):
    with first_frame("width:=64", "height:=48") as (proc, _, _):
        status, seconds, out = stop_node(proc, sig)
    assert status == 0, out
    assert seconds < 2.0
    assert "Traceback" not in out


@pytest.mark.parametrize("params,env,word", [
    (("scene:=nowhere",), {}, "unknown scene"),
    (("width:=0",), {}, "width"),
    (("precision:=half",), {}, "precision"),
    (("image:=/nonexistent.png",), {}, "does not exist"),
    (("gravity:=[0.0, .nan]",), {}, "gravity"),
    ((), {"LIBGL_DRIVERS_PATH": "/nonexistent"}, "libegl1 libgl1-mesa-dri"),
])
def test_startup_error_is_one_clear_line(params, env, word, monkeypatch):
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    status, out = wait_exit(start_node(*params))
    errors = [line for line in out.splitlines() if line.startswith("pixelsand_node: error:")]
    assert status == 1, out
    assert len(errors) == 1 and word in errors[0], out
    assert "Traceback" not in out


def test_params_file_namespace_and_remap():
    args = ("--params-file", str(ROOT_PARAMS), "-r", "__ns:=/fx", "-p", "width:=48", "-p", "height:=32",
            "-r", "~/image:=/fx/canvas")
    with first_frame(name="sandbox", topic="/fx/canvas", extra_args=args) as (_, _, frame):
        assert (frame.width, frame.height) == (48, 32)


def test_use_sim_time_stamps_frames_from_clock():
    proc = start_node("width:=48", "height:=32", "use_sim_time:=true")
    c = Client()
    try:
        clock = c.node.create_publisher(Clock, "/clock", 10)
        c.subscribe(Image, "/pixelsand/image", "image")
        t = 1000.0
        end = time.monotonic() + 30
        while time.monotonic() < end and len(c.received["image"]) < 5:
            t += 0.01
            clock.publish(Clock(clock=Time(sec=int(t), nanosec=int((t % 1) * 1e9))))
            c.spin_for(0.01)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in c.received["image"]]
        assert len(stamps) >= 5
        assert all(1000.0 <= s <= t for s in stamps[1:])
        assert stamps == sorted(stamps)
    finally:
        c.close()
        assert stop_node(proc)[0] == 0


def test_scene_parameter_takes_a_name_or_a_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("canvas: {width: 40, height: 24}\nimage: builtin:heap\nborders: open\n")
    for scene, size in (("fireworks", (320, 240)), (str(path), (40, 24))):
        with first_frame(f"scene:={scene}", name="scened") as (_, _, frame):
            assert (frame.width, frame.height) == size


def test_bad_scene_file_is_one_clear_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("canvas: {width: 40, hieght: 24}\n")
    status, out = wait_exit(start_node(f"scene:={path}"))
    errors = [line for line in out.splitlines() if line.startswith("pixelsand_node: error:")]
    assert status == 1 and len(errors) == 1
    assert "bad.yaml" in errors[0] and "hieght" in errors[0] and "accepted: width, height" in errors[0]
