"""Frame rate of the node while explosions pour in: the default scene first
with none, then with ``--per-second`` explosion messages a second on
~/explosion (spread over the canvas), each phase read from the node's own
~/stats, in one node.

    .venv/bin/python benchmarks/explosion_load.py [--per-second 100] [--seconds 20] [--depth 0] [--param backend=gl]

Prints one JSON object: frames/s and real-time factor in both phases, their
ratios, and how many explosions were received, applied, dropped and lost by
the middleware, and how many of those sent are in none of these once the node
has caught up (``unaccounted``: 0 is the guarantee). ``--depth`` is the
publisher's history (reliable; 0: KEEP_ALL). (A tick
steps for at most 0.8 of a frame period, so the frame rate holds while the
simulation falls behind: the real-time factor is what an overload shows in.)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from node_realtime import node_arguments, watched_node  # noqa: E402
from ros_harness import Client, stats  # noqa: E402

from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile  # noqa: E402


def phase(client: Client, seconds: float, pub=None, per_second: float = 0.0, size=(320, 240)) -> dict:
    """Frames/s and real-time factor over ``seconds``, publishing explosions at ``per_second``."""
    rng = np.random.default_rng(1)
    client.received["stats"].clear()
    client.wait_for(lambda: client.received["stats"], 10, "stats")
    start_wall, start = time.monotonic(), stats(client.received["stats"][-1][1])
    sent, next_at = 0, time.monotonic()
    while time.monotonic() - start_wall < seconds:
        if pub is not None and time.monotonic() >= next_at:
            msg = PointStamped()
            msg.point.x, msg.point.y = float(rng.uniform(0, size[0])), float(rng.uniform(0, size[1]))
            msg.point.z = 400.0
            pub.publish(msg)
            sent += 1
            next_at += 1.0 / per_second
        client.executor.spin_once(timeout_sec=0.002)
    end = stats(client.received["stats"][-1][1])
    wall = client.received["stats"][-1][0] - start_wall
    ticks = end["frames"] + end["idle_frames"] - start["frames"] - start["idle_frames"]
    return {"seconds": round(wall, 1), "sent": sent, "fps": round(ticks / wall, 2),
            "real_time_factor": round((end["sim_time"] - start["sim_time"]) / wall, 3),
            "explosions_received": int(end["explosions_received"] - start["explosions_received"]),
            "explosions_applied": int(end["explosions_applied"] - start["explosions_applied"]),
            "explosions_dropped": int(end["explosions_dropped"] - start["explosions_dropped"]),
            "dropped_s": round(end["dropped_s"] - start["dropped_s"], 3), "start": start}


def accounted(client: Client, phase_: dict, wait: float = 30.0) -> dict:
    """How many of the phase's explosions were received and lost once the node has caught up."""
    start = phase_.pop("start")

    def counts() -> tuple[int, int]:
        client.received["stats"].clear()
        client.wait_for(lambda: client.received["stats"], 10, "stats")
        s = stats(client.received["stats"][-1][1])
        return (int(s["explosions_received"] - start["explosions_received"]),
                int(s["explosions_lost"] - start["explosions_lost"]))
    end = time.monotonic() + wait
    received, lost = counts()
    while received + lost < phase_["sent"] and time.monotonic() < end:
        received, lost = counts()
    return {**phase_, "explosions_received": received, "explosions_lost": lost,
            "unaccounted": phase_["sent"] - received - lost}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-second", type=float, default=100.0)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--depth", type=int, default=0, help="the publisher's history depth (0: KEEP_ALL)")
    node_arguments(parser)
    args = parser.parse_args()
    with watched_node(args, "pixelsand_explosion_bench", "resting:=false") as client:
        history = (QoSProfile(history=HistoryPolicy.KEEP_ALL) if args.depth == 0
                   else QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth))
        pub = client.node.create_publisher(PointStamped, "/pixelsand/explosion", history)
        client.wait_for(lambda: pub.get_subscription_count() > 0, 30, "the explosion subscription")
        client.spin_for(2.0)
        quiet = phase(client, args.seconds)
        quiet.pop("start")
        loaded = accounted(client, phase(client, args.seconds, pub, args.per_second, (args.width, args.height)))
        result = {"canvas": f"{args.width}x{args.height}", "params": args.param, "per_second": args.per_second,
                  "publisher_depth": args.depth or "keep_all",
                  "without": quiet, "with": loaded, "fps_kept": round(loaded["fps"] / quiet["fps"], 3),
                  "real_time_factor_kept": round(loaded["real_time_factor"] / quiet["real_time_factor"], 3)}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
