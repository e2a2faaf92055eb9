"""The node's start against hostile scene files and arguments (issue #22): a start it cannot make
fails with one line and a non-zero status, never a traceback; SIGINT at any moment of the start
(importing, reading the scene, compiling, stepping) ends it with status 0."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")

from ..hostile_inputs import BY_NAME, CASES, named_file, sampled  # noqa: E402
from ..ros_harness import NODE_EXE, ROS_ENV, start_node, stop_node, wait_exit  # noqa: E402
from ..marks import fast_only  # noqa: E402


def _one_line(out: str) -> str:
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("pixelsand_node: error: ") and "Traceback" not in out, out
    return lines[0]


@pytest.mark.parametrize("name", sampled([c.name for c in CASES]))
def test_a_hostile_scene_file_fails_the_start_with_one_line(hostile_files, name):
    case, path = BY_NAME[name], hostile_files[name]
    status, out = wait_exit(start_node(f"scene:={path}", name="hostile"))
    assert status == 1, out
    assert named_file(case, path) in _one_line(out)


@pytest.fixture(scope="module")
def truncated_png(tmp_path_factory) -> Path:
    from pixelsand_ros.images import builtin, write_png
    folder = tmp_path_factory.mktemp("png")
    write_png(folder / "whole.png", builtin("logo", 64, 48))
    (folder / "cut.png").write_bytes((folder / "whole.png").read_bytes()[:80])
    return folder / "cut.png"


@pytest.mark.parametrize("params,word", [
    (("gravity:=[]",), "gravity: an empty value"), (("borders:=[]",), "borders: an empty value"),
    (("use_sim_time:=7",), "use_sim_time"), (("image:=TRUNCATED",), "truncated"),
    (("seed:=99999999999999999999999",), "seed"), (("width:=1e400",), "width"),
    (("width:=8192", "height:=8192", "max_memory:=0.5"), "canvas needs about"),
])
def test_a_parameter_the_node_cannot_take_fails_the_start_with_one_line(params, word, truncated_png):
    params = tuple(p.replace("TRUNCATED", str(truncated_png)) for p in params)
    status, out = wait_exit(start_node(*params, name="badparam"))
    assert status == 1, out
    assert word in _one_line(out)


def test_a_scene_whose_image_will_not_decode_names_the_scene_key(truncated_png, tmp_path):
    scene = tmp_path / "cut_scene.yaml"
    scene.write_text(f"canvas: {{width: 64, height: 48}}\nimage: {truncated_png}\n")
    status, out = wait_exit(start_node(f"scene:={scene}", name="badimage"))
    assert status == 1, out
    assert f"scene {scene}: image:" in _one_line(out) and "parameter image" not in out


@pytest.mark.parametrize("args,word", [
    (["-p", "rate:="], "parameter override rule: '-p rate:='"), (["-r", "nonsense"], "remap rule"),
    (["--params-file", "/nonexistent/params.yaml"], "/nonexistent/params.yaml"),
    (["--params-file", "MALFORMED"], "params file"),
])
def test_arguments_rcl_refuses_fail_the_start_with_one_line(args, word, tmp_path):
    (tmp_path / "bad.yaml").write_text("/**:\n  ros__parameters:\n    rate: [\n")
    args = [str(tmp_path / "bad.yaml") if a == "MALFORMED" else a for a in args]
    proc = subprocess.Popen([str(NODE_EXE), "--ros-args", *args], env={**os.environ, **ROS_ENV},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    status, out = wait_exit(proc)
    assert status == 2, out
    line = _one_line(out)
    assert "the ROS arguments" in line and word in line, line


def _compilers(cache: str) -> list[int]:
    """Processes whose environment names this compile cache (the node and its compile child)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if cache.encode() in Path(f"/proc/{pid}/environ").read_bytes():
                found.append(int(pid))
        except OSError:
            pass
    return found


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: CPU seconds of its own after which the interpreter has surely started and runs the package
INTERPRETER_STARTED_CPU_S = 0.1


@pytest.mark.parametrize("delay", fast_only([0.0, 0.2, 0.5, 0.9, 1.5, 2.4, 4.0], {0.0, 0.9}))
def test_sigint_at_any_moment_of_a_cold_start_exits_zero_and_leaves_nothing_behind(delay, tmp_path):
    """Importing, reading the scene, making GL, compiling the CPU step in a child (an empty
    compile cache), stepping: SIGINT ends the node with status 0 and no traceback, and the
    compile child goes with it. (The first ~30 ms are the interpreter's own start: before any of
    the package's code runs, Python's default handler is in place: ``delay`` counts from when
    the process has used 0.1 s of CPU, which a busy machine does not shift.)"""
    cache = str(tmp_path / "numba")
    proc = subprocess.Popen([str(NODE_EXE), "--ros-args", "-p", "width:=48", "-p", "height:=32", "-r",
                             "__node:=interrupted"], env={**os.environ, **ROS_ENV, "NUMBA_CACHE_DIR": cache},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    while proc.poll() is None and _cpu_seconds(proc.pid) < INTERPRETER_STARTED_CPU_S:
        time.sleep(0.005)
    time.sleep(delay)
    # Ended by itself with status 0, not killed at the timeout: the node waits at most SHUTDOWN_GRACE_S for a
    # start or step in progress (test_node.py's huge step checks that it does not wait longer). No window on
    # the wall time it takes: under load the process's teardown after the node is done was seen to take 3-6 s
    # (Mesa's shader-cache thread still writing after the main thread had exited).
    status, _, out = stop_node(proc, signal.SIGINT, timeout=10)
    assert status == 0 and "Traceback" not in out, out
    end = time.monotonic() + 5
    while _compilers(cache) and time.monotonic() < end:
        time.sleep(0.1)
    assert not _compilers(cache)
