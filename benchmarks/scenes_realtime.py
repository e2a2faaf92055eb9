"""Real-time factor of every shipped scene through the node, at its shipped
canvas size and 30 Hz, one node at a time, read from the node's own ~/stats.

    .venv/bin/python benchmarks/scenes_realtime.py [--seconds 60] [--scenes default,fireworks] [--out FILE.json]
        [--param backend=gl]

Also the default scene at 640x480. Prints a markdown table (for the README and
docs/PERFORMANCE.md) and writes the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from node_realtime import measure_realtime  # noqa: E402
from ros_harness import Client, start_node, stop_node  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from pixelsand_ros.scenes import builtin_scenes, load_scene  # noqa: E402


def run(scene: str, seconds: float, size: tuple[int, int] | None = None, extra: tuple[str, ...] = ()) -> dict:
    params = [f"scene:={scene}", *extra] + ([f"width:={size[0]}", f"height:={size[1]}"] if size else [])
    proc = start_node(*params)
    client = Client("pixelsand_scenes_bench")
    try:
        client.subscribe(Image, "/pixelsand/image", "image", depth=1)
        client.subscribe(DiagnosticStatus, "/pixelsand/stats", "stats", depth=500)
        client.wait_for(lambda: client.received["image"], 60, f"the first frame of {scene}")
        frame = client.received["image"][-1][1]
        client.spin_for(2.0)       # past the first-step compile
        backend = client.received["stats"][-1][1].hardware_id if client.received["stats"] else ""
        return {"scene": scene, "canvas": f"{frame.width}x{frame.height}", "backend": backend,
                **measure_realtime(client, seconds)}
    finally:
        client.close()
        stop_node(proc)


def table(rows: list[dict]) -> str:
    lines = ["| scene | canvas | backend | real-time factor | worst 1-s window | frames/s | dropped s | idle share |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['canvas']} | {r['backend']} | {r['real_time_factor']:.2f} | "
                     f"{r['real_time_factor_min_1s']:.2f} | {r['fps']:.1f} | {r['dropped_s']:.1f} | "
                     f"{r['idle_share']:.2f} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--scenes", default=",".join(builtin_scenes()))
    parser.add_argument("--out", help="also write the rows as JSON here")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="another node parameter for every scene, e.g. backend=gl")
    args = parser.parse_args()
    extra = tuple(p.replace("=", ":=", 1) for p in args.param)   # ':=' here would read as a remap to rclpy
    rows = []
    for scene in args.scenes.split(","):
        load_scene(scene)          # a bad name fails here, not in the node
        rows.append(run(scene, args.seconds, extra=extra))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    if "default" in args.scenes.split(","):
        rows.append(run("default", args.seconds, (640, 480), extra))
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
