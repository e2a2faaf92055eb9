"""Where a step of the compiled CPU backend spends its time, stage by stage (issue #31 item 1): the
falling column and the dense scene, each step taken again and again from one frozen state, with the
sweep's stages switched on one after another.

    .venv/bin/python benchmarks/stage_costs.py [--rounds 3] [--threads 1]

A profiler cannot name the stages (LLVM inlines them into the sweep, whose code has no symbols), so
each variant is a copy of the package whose sweep leaves out the stages after a given one
(``STAGES``: each adds one to the one before), compiled into a cache of its own. Every variant times
``batch.run_batch`` on the same saved state (the frozen state is never turned over: each step reads
it and writes the other buffer), so that each adds its stage's work to the same inputs; a stage's
cost is its variant's time less the one before's. The figures are ms a step and ns a pixel of the
cells that run, medians over rounds that alternate the variants, each in a process of its own; the
last line is the ratio the issue sets a target for: a pixel of the column against a pixel of the
dense scene.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
SWEEP = Path("pixelsand_ros/backends/cpu/sweep.py")
#: the stages in the order they are switched on, each with the sweep's source it is the condition of
#: (text that must be in sweep.py: the copy replaces it with the same text under the condition)
STAGES = (
    ("rows", None),    # the pipeline's row sweeps: spans, listing, resets, fetching ahead
    ("finish", ("    todo, pending = finish_spans(",
                "    todo, pending = (row_grains, U0) if not STAGE_FINISH else finish_spans(")),
    ("gather", ("        if max(r0 - 1, 0) <= f - 1 < min(r1 + 1, h):",
                "        if STAGE_GATHER and max(r0 - 1, 0) <= f - 1 < min(r1 + 1, h):")),
    ("pushes", ("    for j in range(n):\n        x = picked[j]",
                "    for j in range(n if STAGE_PUSHES else 0):\n        x = picked[j]")),
    ("move", ("        if r0 <= f - 2 < r1:\n            gone += move_row(",
              "        if STAGE_MOVE and r0 <= f - 2 < r1:\n            gone += move_row(")),
)
WORKLOADS = ("falling column", "dense")
SIZE = (1920, 1080)


def variant_tree(stages: int, root: Path) -> Path:
    """A copy of the package whose sweep runs the first ``stages`` of STAGES."""
    tree = root / f"stages{stages}"
    shutil.copytree(HERE / "pixelsand_ros", tree / "pixelsand_ros",
                    ignore=shutil.ignore_patterns("__pycache__"))
    path = tree / SWEEP
    text = path.read_text()
    flags = "\n".join(f"STAGE_{name.upper()} = {i < stages}" for i, (name, _) in enumerate(STAGES)) + "\n"
    for name, edit in STAGES[1:]:
        if edit[0] not in text:
            raise SystemExit(f"stage_costs.py: sweep.py no longer has the text that stage {name!r} switches "
                             f"({edit[0]!r}): update STAGES")
        text = text.replace(edit[0], edit[1], 1)
    anchor = "\nclass Buffers("
    path.write_text(text.replace(anchor, "\n" + flags + anchor, 1))
    return tree


def state_file(workload: str, threads: int, root: Path) -> Path:
    return root / f"{workload.replace(' ', '_')}_{threads}.pkl"


def _simulation(workload: str, threads: int):
    from pixelsand_ros.config import SimConfig
    from pixelsand_ros.simulation import Simulation
    from pixelsand_ros.tools import bench
    w, h = SIZE
    cfg = SimConfig(width=w, height=h, seed=1, backend="cpu", sliding=True, resting=True, threads=threads)
    sim = Simulation(cfg)
    if workload == "falling column":    # as bench.sparse_cost has it, after its 48 timed steps
        sim.load_image(bench.falling_stream(w, h, ground=bench.SETTLED_GROUND))
        return sim, int(h * bench.SETTLED_GROUND) + 40 + 48
    sim.load_image(*bench.dense_moving(w, h, 240.0))
    return sim, 3


def _arrays(backend) -> dict:
    """Every array of the backend's state, masks and rings, by name."""
    out = {k: v for k, v in vars(backend).items() if isinstance(v, np.ndarray) and k != "_entries"}
    for record in ("rings", "cells"):
        out.update({f"{record}.{k}": v for k, v in getattr(backend, record)._asdict().items()
                    if isinstance(v, np.ndarray)})
    return out


def save_state(workload: str, threads: int, path: Path) -> None:
    """Step the workload to where it is timed and save the backend's arrays and the next step's inputs."""
    sim, steps = _simulation(workload, threads)
    with sim:
        sim.step(steps)
        backend, seen = sim._backend, {}
        run = backend.run
        backend.run = lambda batch: (seen.setdefault("batch", batch), run(batch))
        settled = backend._settled_under
        arrays = {k: v.copy() for k, v in _arrays(backend).items()}
        sim.step(1)
    path.write_bytes(pickle.dumps({"batch": seen["batch"], "settled": settled, "arrays": arrays}))


def time_state(workload: str, threads: int, path: Path, repeats: int) -> dict:
    """ms a step from the saved state (median of 9 runs of ``repeats`` steps), and the share of the
    canvas its cells cover."""
    from pixelsand_ros.backends.cpu import batch as B
    saved = pickle.loads(path.read_bytes())
    sim, _ = _simulation(workload, threads)
    with sim:
        backend = sim._backend
        mine = _arrays(backend)
        for name, array in saved["arrays"].items():
            mine[name][...] = array
        backend._settled_under = saved["settled"]
        kernels, calls = backend._kernels(), backend._calls(saved["batch"])
        for _ in range(3):
            B.run_batch(kernels, *calls)
        runs = []
        for _ in range(9):
            start = time.perf_counter()
            for _ in range(repeats):
                B.run_batch(kernels, *calls)
            runs.append((time.perf_counter() - start) / repeats)
        return {"ms": 1e3 * statistics.median(runs), "share": backend.active_fraction()}


def _child(args: list[str], tree: Path, cache: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, __file__, *args], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--child", nargs=3, metavar=("WHAT", "WORKLOAD", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        what, workload, path = args.child
        if what == "save":
            save_state(workload, args.threads, Path(path))
            print("{}")
        else:
            print(json.dumps(time_state(workload, args.threads, Path(path), 20 if workload != "dense" else 4)))
        return
    with tempfile.TemporaryDirectory(prefix="stage_costs_") as tmp:
        root = Path(tmp)
        trees = [variant_tree(n, root) for n in range(1, len(STAGES) + 1)]
        for workload in WORKLOADS:
            _child(["--threads", str(args.threads), "--child", "save", workload,
                    str(state_file(workload, args.threads, root))], HERE, root / "cache")
        times = {(w, n): [] for w in WORKLOADS for n in range(len(trees))}
        share = {}
        for _ in range(args.rounds):
            for workload in WORKLOADS:
                for n, tree in enumerate(trees):
                    got = _child(["--threads", str(args.threads), "--child", "time", workload,
                                  str(state_file(workload, args.threads, root))], tree, root / f"cache{n}")
                    times[workload, n].append(got["ms"])
                    share[workload] = got["share"]
        report(times, share, args.threads)


def report(times: dict, share: dict, threads: int) -> None:
    pixels = SIZE[0] * SIZE[1]
    print(f"{SIZE[0]}x{SIZE[1]}, {threads} thread(s); ms a step (ns a pixel run), medians")
    print(f"{'stage':<10}" + "".join(f"{w:>28}" for w in WORKLOADS))
    per_pixel = {}
    for n, (name, _) in enumerate(STAGES):
        cells = []
        for workload in WORKLOADS:
            ms = statistics.median(times[workload, n]) - (statistics.median(times[workload, n - 1]) if n else 0.0)
            ns = 1e6 * ms / (share[workload] * pixels)
            cells.append(f"{ms:9.3f} ({ns:6.2f} ns)")
        print(f"{name:<10}" + "".join(f"{c:>28}" for c in cells))
    for workload in WORKLOADS:
        whole = statistics.median(times[workload, len(STAGES) - 1])
        per_pixel[workload] = 1e6 * whole / (share[workload] * pixels)
        print(f"{workload}: {whole:.3f} ms a step, {share[workload]:.4f} of the canvas run, "
              f"{per_pixel[workload]:.2f} ns a pixel run")
    print(f"a pixel of the column against one of the dense scene: "
          f"{per_pixel['falling column'] / per_pixel['dense']:.2f} (target <= 1.2)")


if __name__ == "__main__":
    main()
