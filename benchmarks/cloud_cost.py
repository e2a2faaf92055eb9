"""What ~/cloud and ~/map cost a frame: the canvas read back, a point per particle placed in the
world frame, and the messages built, as the node's WorldPublisher does, against the frame budget.

    .venv/bin/python benchmarks/cloud_cost.py [--particles 50000] [--rate 30] [--repeats 30]

A canvas of 640×480 (the default scene at twice its size) holding about ``--particles`` grains
in a turned world (origin yaw 0.5 rad), on the CPU backend. Prints one JSON object: median
milliseconds of the read-back, of ~/cloud's points and message, of ~/map's grid and message, and
each as a share of the frame budget (1/rate). Issue #27's target: ~/cloud at 30 Hz of 50,000
particles at most 10 % of the budget.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from builtin_interfaces.msg import Time

from pixelsand_ros.ros.world_topics import WorldPublisher
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.world import World


class _Publisher:
    def get_subscription_count(self) -> int:
        return 1

    def publish(self, msg) -> None:
        self.last = msg


class _Node:
    def create_publisher(self, *_args):
        return _Publisher()


def _median_ms(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return round(statistics.median(times), 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--particles", type=int, default=50_000)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    w, h = 640, 480
    rgba = np.zeros((h, w, 4), np.uint8)
    picked = np.random.default_rng(1).choice(w * h, size=min(args.particles, w * h), replace=False)
    rgba.reshape(-1, 4)[picked] = (200, 160, 90, 255)
    with Simulation(SimConfig(width=w, height=h, backend="cpu", gravity=(0.0, 0.0))) as sim:
        sim.load_image(rgba)
        world = World("map", 0.01, (1.0, -2.0, 0.5), w, h)
        counters = {"readback_cloud": 0, "readback_map": 0}
        topics = WorldPublisher(_Node(), sim, None, counters, lambda: world)
        stamp = Time()
        read = _median_ms(sim.read_image, args.repeats)
        cloud = _median_ms(lambda: topics._cloud(rgba, world, stamp), args.repeats)
        grid = _median_ms(lambda: topics._map(rgba, world, stamp), args.repeats)
        budget = 1e3 / args.rate
        print(json.dumps({"canvas": f"{w}x{h}", "particles": int(sim.particle_count()), "rate_hz": args.rate,
                          "readback_ms": read, "cloud_ms": cloud, "map_ms": grid,
                          "cloud_share_of_budget": round((read + cloud) / budget, 4),
                          "map_share_of_budget": round((read + grid) / budget, 4),
                          "both_share_of_budget": round((read + cloud + grid) / budget, 4),
                          "target_cloud_share": 0.10}))


if __name__ == "__main__":
    main()
