"""A change's cost on the CPU backend, measured against another tree of the package in the same run:
each measurement in a process of its own, the two trees alternating, medians over rounds, and the
ratio (this tree / the other) printed per workload.

    git worktree add /tmp/base HEAD~1
    python benchmarks/compare_trees.py --old-tree /tmp/base

Workloads: the dense scene at 512² and 1920×1080 (``bench.measure``), the falling column and the
scattered blasts over a settled full-HD floor (``bench.sparse_cost``'s cost share), and a 32×32
step's fixed cost (``bench.fixed_cost``), and process start to the first CPU step with an empty
compile cache (``bench.first_steps``: the compile). Both trees compile their own step first (their caches
are their own), so a compile never lands in a timing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

WORKLOADS = {
    "dense 512x512": ("measure", {"backend": "cpu", "width": 512, "height": 512, "precision": "float",
                                  "steps": 40, "repeats": 5}, "msteps"),
    "dense 1920x1080": ("measure", {"backend": "cpu", "width": 1920, "height": 1080, "precision": "float",
                                    "steps": 40, "repeats": 5}, "msteps"),
    "falling column (cost share)": ("sparse_cost", {"workload": "falling column"}, "cost_share"),
    "scattered blasts (cost share)": ("sparse_cost", {"workload": "scattered blasts"}, "cost_share"),
    "32x32 step (share of dense 512²)": ("fixed_cost", {}, "share"),
    "display frame, 1 thread (ms)": ("scene_frames", {"scene": "display", "threads": 1}, "mean_ms"),
    "display frame, 2 threads (ms)": ("scene_frames", {"scene": "display", "threads": 2}, "mean_ms"),
    # a middling canvas (504x304), whose state a step's caches may or may not hold
    "original frame, 1 thread (ms)": ("scene_frames", {"scene": "original", "threads": 1}, "mean_ms"),
    "first CPU step, cold cache (s)": ("first_steps", {"runs": 1}, "cpu_cold_cache_s"),
}


def run_in(tree: Path, function: str, kwargs: dict) -> dict:
    """``bench.<function>(**kwargs)`` in a new interpreter that imports the package from ``tree``."""
    code = ("import json, sys\nfrom pixelsand_ros.tools import bench\n"
            f"print(json.dumps(bench.{function}(**json.loads(sys.argv[1]))))")
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", code, json.dumps(kwargs)], capture_output=True, text=True, env=env,
                          cwd=tree)
    if done.returncode != 0:
        raise RuntimeError(f"{tree}: bench.{function} failed: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--old-tree", required=True, type=Path, help="the other tree (a git worktree)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", nargs="*", help="workload names to run (default: all)")
    args = parser.parse_args()
    trees = {"old": args.old_tree.resolve(), "new": HERE}
    names = args.only or list(WORKLOADS)
    results: dict = {name: {"old": [], "new": []} for name in names}
    for _ in range(args.rounds):
        for name in names:
            function, kwargs, key = WORKLOADS[name]
            for label, tree in trees.items():
                results[name][label].append(run_in(tree, function, kwargs)[key])
    rows = {}
    for name, runs in results.items():
        old, new = statistics.median(runs["old"]), statistics.median(runs["new"])
        rows[name] = {"old": old, "new": new, "new/old": round(new / old, 3), "runs": runs}
        print(f"{name:36s} old {old:10.4g}  new {new:10.4g}  new/old {new / old:6.3f}", flush=True)
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
