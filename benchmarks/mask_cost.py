"""What a step costs the CPU backend where almost nothing moves: a settled floor (the bench's sparse
workloads' ground) with one grain falling above it, at 1920×1080, with and without an angle of repose
(whose reach, 18 rows, the cell masks spread every busy cell over), on one thread and on all; against
a dense step of the same canvas timed in turns in the same process.

    .venv/bin/python benchmarks/mask_cost.py [--width 1920] [--height 1080] [--repeats 7]

Prints one JSON object: for each case the milliseconds a step (median of ``--repeats`` batches of 48
steps) and its share of the dense step's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools import bench

STEPS = 48


def per_step(sim: Simulation) -> float:
    started = time.perf_counter()
    sim.step(STEPS)
    return (time.perf_counter() - started) / STEPS


def case(width: int, height: int, threads: int, repose: float, repeats: int) -> dict:
    cfg = SimConfig(width=width, height=height, seed=1, backend="cpu", sliding=True, resting=True,
                    threads=threads, repose_angle=repose)
    floor = bench.falling_stream(width, height, ground=bench.SETTLED_GROUND)
    floor[: int(height * (1 - bench.SETTLED_GROUND)) - 1] = 0    # the ground alone
    floor[10, width // 3] = (200, 100, 50, 255)                  # and one grain above it
    dense_image, dense_speed = bench.dense_moving(width, height, 240.0)
    with Simulation(cfg) as idle, Simulation(cfg) as dense:
        idle.load_image(floor)
        idle.step(int(height * bench.SETTLED_GROUND) + 40)    # (the rest rule settles the ground a row a step)
        dense.load_image(dense_image, dense_speed)
        pairs = [(per_step(idle), per_step(dense)) for _ in range(repeats)]
    ms = statistics.median(a for a, _ in pairs) * 1e3
    return {"threads": threads, "repose_angle": repose, "ms_a_step": round(ms, 3),
            "share_of_dense": round(statistics.median(a / b for a, b in pairs), 4)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cases = [case(args.width, args.height, threads, repose, args.repeats) for threads in (1, 0) for repose in (0.0, 30.0)]
    print(json.dumps({"size": f"{args.width}x{args.height}", "cases": cases}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
