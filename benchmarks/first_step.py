"""Process start to the first finished GL step, measured from outside the
process (interpreter start, imports, EGL context, shader compile, one step
of the default scene, a readback to wait for it).

    .venv/bin/python benchmarks/first_step.py [--runs 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

CODE = ("from pixelsand_ros.simulation import Simulation\n"
        "from pixelsand_ros.scenes import default_scene\n"
        "scene = default_scene()\n"
        "sim = Simulation(scene.config)\n"
        "sim.load_image(scene.initial_image())\n"
        "sim.step()\n"
        "sim.particle_count()\n"
        "print('done', flush=True)\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    times = []
    for _ in range(args.runs):
        t = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
        assert "done" in out.stdout, out.stderr
        times.append(time.perf_counter() - t)
    print(f"process start to first finished step: median {statistics.median(times):.3f} s over {args.runs} runs")


if __name__ == "__main__":
    main()
