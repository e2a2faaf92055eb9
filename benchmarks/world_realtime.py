"""Real-time factor of the node in the robot's world, against the same scene without it, in one
run: the ``display`` scene (1920×1080) placed in ``map`` with a 2000×2000 map on ~/walls and two
bodies driven back and forth through the sand on ~/bodies/NAME at 10 Hz, then the same scene with
neither (each its own node process, alternating, ``--rounds`` times; medians).

    .venv/bin/python benchmarks/world_realtime.py [--seconds 30] [--rounds 1]

Prints one JSON object. Needs the ROS wheels (make installs them).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_harness import Client, stats  # noqa: E402
from node_realtime import measure_realtime, watched_node  # noqa: E402

from geometry_msgs.msg import Point32, PolygonStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid  # noqa: E402

from pixelsand_ros.ros.world_topics import LATCHED  # noqa: E402

RES = 0.01    # m a pixel: the 1920×1080 canvas is 19.2 × 10.8 m
MAP_CELLS, MAP_RES = 2000, 0.01


def walls_map() -> OccupancyGrid:
    """2000×2000 cells of 1 cm over the canvas: a few posts and ledges, the rest free or unknown."""
    cells = np.zeros((MAP_CELLS, MAP_CELLS), np.int8)
    cells[1500:, :] = -1                                   # beyond the canvas's top: unknown
    for x in range(200, 1900, 300):
        cells[0:300, x:x + 12] = 100                       # posts on the floor (rows run up)
    cells[600:612, 100:700] = 100                          # a ledge
    msg = OccupancyGrid()
    msg.header.frame_id = "map"
    msg.info.width = msg.info.height = MAP_CELLS
    msg.info.resolution = MAP_RES
    msg.info.origin.orientation.w = 1.0
    msg.data = cells.reshape(-1).tolist()
    return msg


def footprint(x: float, y: float, stamp: float) -> PolygonStamped:
    """A 40×30 cm robot at (x, y) m."""
    msg = PolygonStamped()
    msg.header.frame_id = "map"
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int((stamp % 1) * 1e9)
    msg.polygon.points = [Point32(x=x + dx, y=y + dy, z=0.0) for dx, dy in ((0, 0), (0.4, 0), (0.4, 0.3), (0, 0.3))]
    return msg


def in_world(client: Client, seconds: float) -> dict:
    """Publish the map, then drive the two bodies while measuring."""
    walls = client.node.create_publisher(OccupancyGrid, "/pixelsand/walls", LATCHED)
    bodies = {name: client.node.create_publisher(PolygonStamped, f"/pixelsand/bodies/{name}", 10)
              for name in ("a", "b")}
    walls.publish(walls_map())
    client.wait_for(lambda: client.received["stats"] and stats(client.received["stats"][-1][1])["walls_applied"] >= 1,
                    60, "the map applied")
    client.received["stats"].clear()
    clock = client.node.get_clock()
    timer_state = {"t": 0.0}

    def drive():
        t = timer_state["t"] = timer_state["t"] + 0.1
        stamp = clock.now().nanoseconds * 1e-9
        for name, phase, y in (("a", 0.0, 0.05), ("b", math.pi, 0.6)):
            x = 9.0 + 6.0 * math.sin(0.15 * t + phase)      # ±6 m at up to 0.9 m/s (90 px/s)
            bodies[name].publish(footprint(x, y, stamp))
    timer = client.node.create_timer(0.1, drive)
    result = measure_realtime(client, seconds)
    client.node.destroy_timer(timer)
    last = stats(client.received["stats"][-1][1])
    result.update(bodies=last["bodies"], displaced=last["displaced"], footprints=last["footprints_received"])
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    args.width, args.height, args.param = 1920, 1080, []
    runs: dict[str, list[dict]] = {"plain": [], "world": []}
    for _ in range(args.rounds):
        with watched_node(args, "pixelsand_bench", "scene:=display") as client:
            client.spin_for(5.0)
            runs["plain"].append(measure_realtime(client, args.seconds))
        with watched_node(args, "pixelsand_bench", "scene:=display", "world_frame:=map", f"resolution:={RES}",
                          "bodies:=[a, b]") as client:
            client.spin_for(5.0)
            runs["world"].append(in_world(client, args.seconds))
    rtf = {k: statistics.median(r["real_time_factor"] for r in v) for k, v in runs.items()}
    print(json.dumps({"runs": runs, "real_time_factor": rtf, "world/plain": round(rtf["world"] / rtf["plain"], 3)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
