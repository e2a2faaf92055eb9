"""docs/images/sandbox_cloud.png: the sandbox scene as a 3-D display draws it in the robot's world —
the points ~/cloud would carry (world.cloud_points) and the walls and the rover as ~/map's occupied
cells, in metres of a frame the canvas is placed in turned by 20°, mid-way through the rover's push.

    python benchmarks/world_picture.py [--out docs/images/sandbox_cloud.png]
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/images/sandbox_cloud.png")
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pixelsand_ros.scenes import SceneRunner, load_scene
    from pixelsand_ros.simulation import Simulation
    from pixelsand_ros.world import World, cloud_points

    scene = load_scene("sandbox")
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for _ in range(int(args.seconds * 30)):
            runner.advance(1 / 30)
        world = World("map", 0.01, (1.0, 0.5, math.radians(20)), sim.width, sim.height)
        points = cloud_points(world, sim.read_image())
        rows, cols = np.nonzero(sim.blocked)
    wx, wy = world.to_world(cols + 0.5, rows + 0.5)
    rgb = points["rgb"].view(np.uint32)
    colours = np.stack([(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255], axis=1) / 255.0
    fig, ax = plt.subplots(figsize=(8, 4.6), dpi=120)
    ax.scatter(wx, wy, s=2.5, c="#6e7080", marker="s", linewidths=0, label="walls and rover (~/map, 100)")
    ax.scatter(points["x"], points["y"], s=2.0, c=colours, marker="s", linewidths=0, label="~/cloud points")
    ax.set_aspect("equal")
    ax.set_xlabel("x in map (m)")
    ax.set_ylabel("y in map (m)")
    ax.set_title(f"sandbox at {args.seconds:g} s, placed in 'map' (1 cm a pixel, origin (1.0, 0.5), yaw 20°)")
    ax.legend(loc="upper left", markerscale=8, fontsize=8)
    ax.set_facecolor("#1a1c22")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}: {len(points)} points")


if __name__ == "__main__":
    main()
