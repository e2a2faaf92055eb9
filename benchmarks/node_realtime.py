"""Real-time factor, frame rate and explosion latency of the node, measured
through ROS like a user would: start pixelsand_node on the default scene,
subscribe to ~/image, read the node's own ~/stats.

    .venv/bin/python benchmarks/node_realtime.py [--seconds 60] [--latency-samples 20] [--param resting=false]

Prints one JSON object. Needs the ROS wheels (make installs them).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_harness import Client, image_array, start_node, stats, stop_node  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402


def measure_realtime(client: Client, seconds: float) -> dict:
    client.received["stats"].clear()
    cpu0, wall0, images0 = time.process_time(), time.monotonic(), client.counts.get("image", 0)
    client.spin_for(seconds)
    elapsed = time.monotonic() - wall0
    client_cores, images = (time.process_time() - cpu0) / elapsed, client.counts.get("image", 0) - images0
    samples = [stats(m) for _, m in client.received["stats"]]
    first, last = samples[0], samples[-1]
    wall = client.received["stats"][-1][0] - client.received["stats"][0][0]
    rtfs = [s["real_time_factor"] for s in samples if s["real_time_factor"] > 0]
    cores = [s["cpu_cores"] for s in samples if "cpu_cores" in s]
    ticks = last["frames"] - first["frames"] + last["idle_frames"] - first["idle_frames"]
    return {"seconds": round(wall, 1),
            "real_time_factor": round((last["sim_time"] - first["sim_time"]) / wall, 3),
            "real_time_factor_min_1s": round(min(rtfs), 3),
            "fps": round(ticks / wall, 2),
            # ticks in which nothing could change (rest rule): no step ran, nothing was re-read
            "idle_share": round((last["idle_frames"] - first["idle_frames"]) / max(1.0, ticks), 3),
            "dropped_s": round(last["dropped_s"] - first["dropped_s"], 3),
            "active_fraction_median": round(statistics.median(s["active_fraction"] for s in samples), 3),
            # the node's own CPU (an older node has no such figure), and this process's: its subscribers
            "node_cpu_cores_median": round(statistics.median(cores), 3) if cores else None,
            "client_cpu_cores": round(client_cores, 3),
            # frames this process's ~/image subscriber took (against "fps", those the node published)
            "frames_received_per_s": round(images / elapsed, 2)}


def _blown_outward(v: np.ndarray, x: float, y: int) -> bool:
    """Whether the sand beside (x, y) moves away from it sideways, at 50 px/s
    on average: the blast's own mark, which motion left by an earlier blast
    elsewhere does not make."""
    x0, x1 = max(0, int(x) - 12), int(x) + 12
    win = v[y - 4:y + 4, x0:x1, 0]
    away = np.sign(np.arange(x0, x0 + win.shape[1]) + 0.5 - x)[None, :]
    moving = win != 0
    return bool(moving.any() and (win * away)[moving].mean() > 50)


def measure_latency(client: Client, samples: int, width: int, height: int) -> dict:
    """Publish an explosion on the floor layer; time to the first ~/speed
    frame in which the sand beside the centre is blown outward."""
    pub = client.node.create_publisher(PointStamped, "/pixelsand/explosion", 10)
    client.subscribe(Image, "/pixelsand/speed", "speed", depth=1)
    client.wait_for(lambda: pub.get_subscription_count() > 0 and client.received["speed"], 20, "connections")
    y = height - 4
    latencies = []
    for i in range(samples):
        x = width * (0.1 + 0.8 * (i % 9) / 8)
        client.spin_for(0.4)
        client.received["speed"].clear()
        msg = PointStamped()
        msg.point.x, msg.point.y, msg.point.z = x, float(y), 2000.0
        sent = time.monotonic()
        pub.publish(msg)
        seen = None
        while seen is None and time.monotonic() - sent < 3.0:
            client.executor.spin_once(timeout_sec=0.005)
            for t, m in client.received["speed"]:
                if t >= sent and _blown_outward(image_array(m), x, y):
                    seen = t
                    break
        if seen is not None:
            latencies.append((seen - sent) * 1e3)
    client.unsubscribe("speed")
    return {"samples": len(latencies), "latency_ms_median": round(statistics.median(latencies), 1),
            "latency_ms_max": round(max(latencies), 1)}


def node_arguments(parser: argparse.ArgumentParser) -> None:
    """The node's canvas and further parameters, as every node benchmark takes them."""
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="another node parameter, e.g. resting=false (sand never settles), backend=gl")


def node_params(args: argparse.Namespace) -> list[str]:
    """``node_arguments`` as start_node takes them (NAME:=VALUE; ':=' on the command line of a
    benchmark would read as a remap to rclpy)."""
    return [f"width:={args.width}", f"height:={args.height}"] + [p.replace("=", ":=", 1) for p in args.param]


def wait_compiled(client: Client, timeout: float = 180.0) -> None:
    """Until the node's ~/stats say no CPU step is compiling: a node that compiles runs on GL until it
    hands over, and that is not what a real-time figure is about (a cold cache is first_frame.py's)."""
    client.wait_for(lambda: client.received["stats"] and stats(client.received["stats"][-1][1])["compiling"] == 0,
                    timeout, "the CPU step compiled")


@contextmanager
def watched(params: list[str], client_name: str, stats_depth: int = 200) -> Iterator[Client]:
    """A node started with ``params`` (NAME:=VALUE), and a client subscribed to its ~/image (the newest
    frame kept, as a display does) and ~/stats that has seen its first frame and its step compiled;
    both ended on leaving."""
    proc = start_node(*params)
    client = Client(client_name)
    try:
        client.subscribe(Image, "/pixelsand/image", "image", depth=1, keep=1)
        client.subscribe(DiagnosticStatus, "/pixelsand/stats", "stats", depth=stats_depth)
        client.wait_for(lambda: client.received["image"], 60, "the first frame")
        wait_compiled(client)
        yield client
    finally:
        client.close()
        stop_node(proc)


def watched_node(args: argparse.Namespace, client_name: str, *params: str):
    """:func:`watched`, the node started with ``params`` and ``node_params(args)``."""
    return watched([*params, *node_params(args)], client_name)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--latency-samples", type=int, default=20)
    node_arguments(parser)
    args = parser.parse_args()
    with watched_node(args, "pixelsand_bench") as client:
        result = {"canvas": f"{args.width}x{args.height}", "rate": 30.0, "params": args.param,
                  "realtime": measure_realtime(client, args.seconds),
                  "explosion_latency": measure_latency(client, args.latency_samples, args.width, args.height)}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
