"""The first start as a user has it: process start to the node's first frame,
with an empty compile cache (a new install, every `colcon build`) and with a
warm one, and the longest gap between frames after the first (the hand-over
from the backend that runs while the CPU step compiles falls in it).

Three times for each start, from the process's start: ``node_up_s``, when the node
logs that it runs (it publishes from its next tick to any subscriber it has found);
``first_stamp_s``, the stamp of the first frame received (when the node published
it); ``first_frame_s``, when it arrived. The node builds frames only for subscribers
it knows, so the last two wait for DDS discovery too: with Fast DDS, a participant that
starts while a subscriber's runs (as here: the subscriber starts just before the node)
is often found only at the subscriber's next participant announcement, every 3 s by
default, not at its own announcements (docs/ROS.md "The first frame at a viewer").

    .venv/bin/python benchmarks/first_frame.py [--runs 3] [--seconds 20] [--scene default]
                                               [--old-tree /path/to/an/older/checkout]

``--old-tree`` runs that checkout's node instead (its ``pixelsand_ros.node``
or ``pixelsand_ros.ros.node``), to compare before and after in one run.
Prints one JSON object. Needs the ROS wheels (make installs them).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_harness import ROS_ENV, Client, stats, stop_node  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

NODE = Path(sys.executable).with_name("pixelsand_node")
#: the node's name in these runs (its topics, and its log lines' tag)
NAME = "firstframe"


def node_command(old_tree: str | None, scene: str) -> list[str]:
    args = ["--ros-args", "-p", f"scene:={scene}", "-r", f"__node:={NAME}"]
    if old_tree is None:
        return [str(NODE), *args]
    code = (f"import sys; sys.path.insert(0, {old_tree!r})\n"
            "try:\n    from pixelsand_ros.ros.node import main\n"
            "except ImportError:\n    from pixelsand_ros.node import main\n"
            "sys.exit(main())")
    return [sys.executable, "-c", code, *args]


def one_start(command: list[str], cache: str, seconds: float, cwd: str | None = None) -> dict:
    """Start the node with this compile cache (in ``cwd``); time to the first frame, and frame gaps after it."""
    client = Client(f"{NAME}_client")
    client.subscribe(Image, f"/{NAME}/image", "image", depth=50)
    client.subscribe(DiagnosticStatus, f"/{NAME}/stats", "stats")
    env = {**os.environ, **ROS_ENV, "NUMBA_CACHE_DIR": cache}
    started, wall_start = time.monotonic(), time.time()
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
    try:
        client.wait_for(lambda: client.received["image"], 120, "the first frame")
        first = client.received["image"][0][0] - started
        client.spin_for(seconds)
    finally:
        client.close()
        status, _, log = stop_node(proc)
    arrivals = [t for t, _ in client.received["image"]]
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
    worst = max(range(len(gaps)), key=gaps.__getitem__)
    last = client.received["stats"][-1][1] if client.received["stats"] else None
    handover = next((float(m.group(1)) for m in [re.search(r"on cpu after ([\d.]+) s", log)] if m), None)
    up = re.search(rf"\[(\d+\.\d+)\] \[{NAME}\]: pixelsand: \d+x\d+", log)    # (the start line's wall time)
    stamp = client.received["image"][0][1].header.stamp
    return {"node_up_s": round(float(up.group(1)) - wall_start, 3) if up else None,
            "first_stamp_s": round(stamp.sec + stamp.nanosec * 1e-9 - wall_start, 3),
            "first_frame_s": round(first, 3), "frames": len(arrivals),
            "fps_after_first": round((len(arrivals) - 1) / (arrivals[-1] - arrivals[0]), 2),
            "max_gap_ms": round(1e3 * gaps[worst], 1), "max_gap_at_s": round(arrivals[worst] - started, 2),
            "handover_after_s": handover, "backend_at_end": last.hardware_id if last else None,
            "compiling_at_end": stats(last).get("compiling") if last else None, "exit": status}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=20.0, help="how long to watch after the first frame")
    parser.add_argument("--scene", default="default")
    parser.add_argument("--old-tree", help="a checkout whose node to run instead")
    args = parser.parse_args()
    command = node_command(args.old_tree, args.scene)
    # (an older tree's compiling children ran `python -m`, which imports the working directory's package first)
    start = functools.partial(one_start, command, cwd=args.old_tree)
    if args.old_tree:    # (the node's background compile starts children: they must import that tree too)
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (args.old_tree, os.environ.get("PYTHONPATH")) if p)
    result = {"scene": args.scene, "tree": args.old_tree or str(Path(__file__).resolve().parents[1])}
    with tempfile.TemporaryDirectory() as warm_cache:
        fill = [sys.executable, "-m", "pixelsand_ros.cli", "warm", "--scenes", args.scene, "--json"]
        subprocess.run(fill, env={**os.environ, "NUMBA_CACHE_DIR": warm_cache,
                                  **({"PYTHONPATH": args.old_tree} if args.old_tree else {})},
                       capture_output=True, check=args.old_tree is None, cwd=args.old_tree)
        if args.old_tree:    # (an older tree has no warm command: a start that compiles fills the cache)
            start(warm_cache, 30.0)
        for mode in ("cold", "warm"):
            runs = []
            for _ in range(args.runs):
                if mode == "cold":
                    with tempfile.TemporaryDirectory() as cold_cache:
                        runs.append(start(cold_cache, args.seconds))
                else:
                    runs.append(start(warm_cache, args.seconds))
                print(mode, runs[-1], file=sys.stderr, flush=True)
            ups = [r["node_up_s"] for r in runs if r["node_up_s"] is not None]    # (an old tree may log otherwise)
            result[mode] = {"node_up_s_median": statistics.median(ups) if ups else None,
                            "first_frame_s_median": statistics.median(r["first_frame_s"] for r in runs),
                            "max_gap_ms_worst": max(r["max_gap_ms"] for r in runs), "runs": runs}
    result["cold_over_warm"] = round(result["cold"]["first_frame_s_median"] /
                                     result["warm"]["first_frame_s_median"], 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
