"""What moving bodies cost the library, on the load of ``world_realtime.py`` without ROS: the ``display``
scene at 1920×1080 with walls on, two 40×30 px bodies driven back and forth through its sand by
targets every 0.1 s (as the benchmark's footprints come at 10 Hz), on the CPU backend.

    .venv/bin/python benchmarks/body_cost.py [--seconds 10]

Prints one JSON object: the pose updates (``walls.place`` calls), the milliseconds each took
(median and mean), the share of the run's wall time they took (the run itself is the baseline), the
run's wall time and the mean share of the canvas its steps ran (sampled every 0.1 s), the
particles they moved and a hash of the end state (colour, speed, move) (so that two trees can be checked to agree:
``PYTHONPATH=<other tree> .venv/bin/python benchmarks/body_cost.py``, from outside this tree).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import statistics
import sys
import time

import numpy as np

import pixelsand_ros.bodies as bodies
from pixelsand_ros.scenes import SceneRunner, load_scene
from pixelsand_ros.simulation import Simulation

#: the bodies: name, phase of the back-and-forth, bottom edge above the canvas's bottom (px)
BODIES = (("a", 0.0, 5), ("b", math.pi, 60))


def footprint(x: float, bottom: float, height: int) -> list[tuple[float, float]]:
    """A 40×30 px box with its bottom edge ``bottom`` px above the canvas's bottom row."""
    y = height - bottom - 30
    return [(x, y), (x + 40, y), (x + 40, y + 30), (x, y + 30)]


def run(seconds: float) -> dict:
    scene = load_scene("display")
    scene = dataclasses.replace(scene, config=dataclasses.replace(scene.config, width=1920, height=1080,
                                                                  walls=True, backend="cpu"))
    times: list[float] = []
    place = bodies.place

    def timed_place(*args, **kwargs):
        start = time.perf_counter()
        moved = place(*args, **kwargs)
        times.append(time.perf_counter() - start)
        return moved
    bodies.place = timed_place
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        runner.advance(5.0)    # (the compile, and the sand settling first)
        for name, phase, bottom in BODIES:
            sim.set_body(name, footprint(900 + 600 * math.sin(phase), bottom, sim.height))
        times.clear()
        started, t, active = time.perf_counter(), 0.0, []
        for _ in range(round(seconds * 10)):
            t += 0.1
            for name, phase, bottom in BODIES:
                x = 900 + 600 * math.sin(0.15 * t + phase)    # up to 90 px/s, as world_realtime drives them
                sim.set_body(name, footprint(x, bottom, sim.height), seconds=0.1)
            runner.advance(0.1)
            active.append(sim.active_fraction())
        wall = time.perf_counter() - started
        digest = hashlib.sha256()
        for array in (sim.read_image(), sim.read_speed(), sim.read_move()):
            digest.update(np.ascontiguousarray(array).tobytes())
        return {"simulated_s": seconds, "pose_updates": len(times),
                "ms_each_median": round(statistics.median(times) * 1e3, 3),
                "ms_each_mean": round(statistics.fmean(times) * 1e3, 3),
                "share_of_run": round(sum(times) / wall, 3), "run_s": round(wall, 2),
                "active_fraction_mean": round(statistics.fmean(active), 4), "displaced": sim.displaced,
                "state": digest.hexdigest()[:16]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    print(json.dumps(run(parser.parse_args().seconds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
