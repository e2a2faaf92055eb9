"""Start, stop and start-up failure of the node process; ROS arguments;
simulated time."""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from ..ros_harness import ROOT_PARAMS, Client, first_frame, image_array, start_node, stats, stop_node, wait_exit  # noqa: E402
from ..marks import fast_only  # noqa: E402


@pytest.mark.parametrize("sig", fast_only([signal.SIGINT, signal.SIGTERM], {signal.SIGINT}), ids=["SIGINT", "SIGTERM"])
def test_signal_exits_zero_within_two_seconds(sig):
    with first_frame("width:=64", "height:=48") as (proc, _, _):
        status, seconds, out = stop_node(proc, sig)
    assert status == 0, out
    assert seconds < 2.0
    assert "Traceback" not in out


@pytest.mark.parametrize("params,env,word", fast_only([
    (("scene:=nowhere",), {}, "unknown scene"),
    (("width:=0",), {}, "width"),
    (("precision:=half",), {}, "precision"),
    (("image:=/nonexistent.png",), {}, "does not exist"),
    (("gravity:=[0.0, .nan]",), {}, "gravity"),
    (("backend:=gl",), {"LIBGL_DRIVERS_PATH": "/nonexistent"}, "libegl1 libgl1-mesa-dri"),
], {"unknown scene", "libegl1 libgl1-mesa-dri"}, key=lambda case: case[2], several=True))
def test_startup_error_is_one_clear_line(params, env, word, monkeypatch):
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    status, out = wait_exit(start_node(*params))
    errors = [line for line in out.splitlines() if line.startswith("pixelsand_node: error:")]
    assert status == 1, out
    assert len(errors) == 1 and word in errors[0], out
    assert "Traceback" not in out


def test_auto_backend_without_gl_runs_on_the_cpu_and_says_why(monkeypatch):
    """No usable GL driver: `backend: auto` (the default) runs on the compiled CPU backend (on the
    numpy reference first while the step compiles, where it is not cached yet), and the start-up
    line, ~/stats and /diagnostics name it and the reason."""
    monkeypatch.setenv("LIBGL_DRIVERS_PATH", "/nonexistent")
    with first_frame("width:=48", "height:=32") as (proc, client, frame):
        assert (frame.width, frame.height) == (48, 32)
        client.subscribe(DiagnosticStatus, "/pixelsand/stats", "stats")
        client.wait_for(lambda: client.received["stats"] and client.received["stats"][-1][1].hardware_id == "cpu",
                        180, "stats from the CPU backend")
        status = client.received["stats"][-1][1]
        assert "no OpenGL context" in status.message and "compiled CPU backend" in status.message
    status_code, _, out = stop_node(proc)
    assert status_code == 0, out
    line = next(line for line in out.splitlines() if "pixelsand: 48x32" in line)
    assert "no OpenGL context" in line, line
    assert " on cpu" in line or ("on numpy until it is ready" in line and "now on cpu" in out), out


@pytest.mark.slow
def test_a_cold_start_publishes_at_once_and_goes_over_to_the_cpu_backend_when_compiled(tmp_path, monkeypatch):
    """No compiled code cached (a new install): frames come from the first tick, on a backend that
    is ready at once, while a child process compiles; then the node goes on on the CPU backend and
    says so. Nothing here depends on how long the compile takes."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with first_frame("width:=64", "height:=48", "rate:=20.0", name="cold") as (proc, client, frame):
        client.subscribe(DiagnosticStatus, "/cold/stats", "stats")
        client.wait_for(lambda: client.received["stats"], 15, "stats")
        first = stats(client.received["stats"][0][1])
        assert first["compiling"] == 1 and client.received["stats"][0][1].hardware_id in ("gl", "numpy")
        client.wait_for(lambda: client.received["stats"][-1][1].hardware_id == "cpu", 400, "the CPU backend")
        last = client.received["stats"][-1][1]
        assert stats(last)["compiling"] == 0 and "on cpu after" in last.message
        frames = len(client.received["image"])
        client.wait_for(lambda: len(client.received["image"]) >= frames + 5, 15, "frames on the CPU backend")
    status, _, out = stop_node(proc)
    assert status == 0, out
    assert "compiling the CPU step for this feature set (first start)" in out
    assert "now on cpu" in out and "Traceback" not in out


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


@pytest.mark.slow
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


def _scene_file(tmp_path, text: str) -> str:
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return str(path)


def _centre_x(msg, of_emitted: bool = False) -> float:
    """Mean x of the scattered sand, or of the emitted (pure blue) particles."""
    img = image_array(msg)
    blue = (img[..., 0] == 0) & (img[..., 1] == 0) & (img[..., 2] == 255)
    return float(np.nonzero((img[..., 3] > 0) & (blue if of_emitted else ~blue))[1].mean())


def test_node_runs_the_scene_forces_and_emitters(tmp_path):
    path = _scene_file(tmp_path, "canvas: {width: 64, height: 48}\ngravity: [0.0, 0.0]\nimage: builtin:scatter\n"
                                 "forces: [{kind: accelerate, vector: [400.0, 0.0]}]\n"
                                 "emitters: [{rect: [0.0, 0.0, 0.2, 0.2], rate: 300, "
                                 "colors: [[0, 0, 255], [0, 0, 255]]}]\n")
    with first_frame(f"scene:={path}", name="forced") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/forced/stats", "stats")
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["sim_time"] > 1.5, 60,
                   "1.5 s simulated")
        assert stats(c.received["stats"][-1][1])["emitted"] > 0
        c.received["image"].clear()      # a frame published after those 1.5 s
        c.wait_for(lambda: c.received["image"], 30, "a later frame")
        later = c.received["image"][-1][1]
        assert _centre_x(later) > 0.75 * 64       # the scattered sand (centred at 32 at the start) is blown right
        assert _centre_x(later, of_emitted=True) > 0.2 * 64      # and so is what the emitter placed


def test_node_stops_stepping_when_settled_and_wakes_on_input(tmp_path):
    path = _scene_file(tmp_path, "canvas: {width: 64, height: 48}\nimage: builtin:heap\nsliding: true\n"
                                 "resting: true\n")
    with first_frame(f"scene:={path}", "rate:=30.0", name="settler") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/settler/stats", "stats")
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["idle"] == 1, 30, "idle")
        before = stats(c.received["stats"][-1][1])
        c.received["image"].clear()
        c.spin_for(2.5)
        after = stats(c.received["stats"][-1][1])
        assert after["idle"] == 1 and after["steps"] > before["steps"]          # time goes on...
        assert after["readback_image"] == before["readback_image"]               # ...with nothing re-read
        assert after["idle_frames"] - before["idle_frames"] >= 30
        assert 1 <= len(c.received["image"]) <= 5                                # republished about 1 Hz
        settled = image_array(c.received["image"][-1][1]).copy()
        boom = c.node.create_publisher(PointStamped, "/settler/explosion", 10)
        c.spin_for(0.5)
        msg = PointStamped()
        msg.point.x, msg.point.y, msg.point.z = 32.0, 46.0, 900.0
        boom.publish(msg)
        c.wait_for(lambda: stats(c.received["stats"][-1][1])["idle"] == 0, 5, "waking")
        c.wait_for(lambda: not np.array_equal(image_array(c.received["image"][-1][1]), settled), 5, "a new frame")
        assert stats(c.received["stats"][-1][1])["readback_image"] > after["readback_image"]
