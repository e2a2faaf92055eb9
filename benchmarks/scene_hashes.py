"""Hash every shipped scene's state after a few simulated seconds, on one backend, to check that a
change of structure changed no byte: run it before and after, in separate processes, and compare.

    python benchmarks/scene_hashes.py --backend cpu > before.txt
    ... change ...
    python benchmarks/scene_hashes.py --backend cpu > after.txt && diff before.txt after.txt

Each line is ``scene precision hash particles``: the hash covers colour, speed and move. Every
scene runs in float and in rgba8 (the rgba8 run of a float scene exercises the 8-bit rules with
the scene's forces). ``--scale`` shrinks the canvases (the numpy reference is slow).
"""

from __future__ import annotations

import argparse
import hashlib

import numpy as np

from pixelsand_ros.scenes import SceneRunner, builtin_scenes, load_scene
from pixelsand_ros.simulation import Simulation


def scene_hash(name: str, precision: str, backend: str, seconds: float, scale: float) -> tuple[str, int]:
    scene = load_scene(name)
    cfg = scene.config
    width, height = max(8, round(cfg.width * scale)), max(8, round(cfg.height * scale))
    scene = scene.with_config(backend=backend, precision=precision, width=width, height=height)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        frames = round(seconds * 30)
        for _ in range(frames):
            runner.advance(1 / 30)
        digest = hashlib.sha256()
        for part in (sim.read_image(), sim.read_speed(), sim.read_move()):
            digest.update(np.ascontiguousarray(part).tobytes())
        return digest.hexdigest()[:16], sim.particle_count()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backend", default="cpu", choices=("cpu", "gl", "numpy"))
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--scale", type=float, default=0.5)
    parser.add_argument("--scenes", nargs="*", default=None)
    args = parser.parse_args()
    for name in args.scenes or builtin_scenes():
        for precision in ("float", "rgba8"):
            digest, count = scene_hash(name, precision, args.backend, args.seconds, args.scale)
            print(f"{name} {precision} {digest} {count}", flush=True)


if __name__ == "__main__":
    main()
