"""Real-time factor of every shipped scene through the node, 30 Hz, one node at a
time, read from the node's own ~/stats; with the same run's dense 512² step rate of
the CPU backend (before and after), so that a reader can scale to another day.

    .venv/bin/python benchmarks/scenes_realtime.py [--seconds 60] [--scenes default,fireworks] [--out FILE.json]
        [--param backend=gl] [--scale 2] [--size display=1280x720 --size display=1920x1080]

Each scene at its shipped canvas times ``--scale`` (each ``--size NAME=WxH`` instead, one
run each), and the default scene at 640x480 without --scale. Prints a markdown table (for
the README and docs/PERFORMANCE.md) and writes the figures as JSON.
"""

from __future__ import annotations

import argparse
import gc
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from node_realtime import measure_realtime, watched  # noqa: E402

from pixelsand_ros.scenes import builtin_scenes, load_scene  # noqa: E402
from pixelsand_ros.tools import bench  # noqa: E402


def run(scene: str, seconds: float, size: tuple[int, int] | None = None, extra: tuple[str, ...] = ()) -> dict:
    params = [f"scene:={scene}", *extra] + ([f"width:={size[0]}", f"height:={size[1]}"] if size else [])
    try:
        with watched(params, "pixelsand_scenes_bench", stats_depth=500) as client:
            frame = client.received["image"][-1][1]
            client.spin_for(2.0)
            backend = client.received["stats"][-1][1].hardware_id if client.received["stats"] else ""
            return {"scene": scene, "canvas": f"{frame.width}x{frame.height}", "backend": backend,
                    **measure_realtime(client, seconds)}
    finally:
        gc.collect()


def table(rows: list[dict]) -> str:
    lines = ["| scene | canvas | backend | real-time factor | worst 1-s window | frames/s | dropped s | idle share |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['canvas']} | {r['backend']} | {r['real_time_factor']:.2f} | "
                     f"{r['real_time_factor_min_1s']:.2f} | {r['fps']:.1f} | {r['dropped_s']:.1f} | "
                     f"{r['idle_share']:.2f} |")
    return "\n".join(lines)


def dense_512() -> float:
    """The CPU backend's dense 512² figure (M cell-steps/s) in a process of its own."""
    return bench.in_own_process("measure", backend="cpu", width=512, height=512, precision="float", steps=40,
                                repeats=5)["msteps"]


def canvases(scenes: list[str], scale: int, sizes: list[str]) -> list[tuple[str, tuple[int, int] | None]]:
    """(scene, canvas or None for its own) for each run."""
    explicit: dict[str, list[tuple[int, int]]] = {}
    for item in sizes:
        name, _, size = item.partition("=")
        explicit.setdefault(name, []).append(tuple(int(v) for v in size.lower().split("x")))
    runs = []
    for scene in scenes:
        cfg = load_scene(scene).config      # a bad name fails here, not in the node
        for size in explicit.get(scene, [None if scale == 1 else (cfg.width * scale, cfg.height * scale)]):
            runs.append((scene, size))
    if "default" in scenes and scale == 1 and "default" not in explicit:
        runs.append(("default", (640, 480)))
    return runs


def warm(scenes: list[str]) -> None:
    """The scenes' CPU step compiled first, as ``make run`` does (a node that compiles runs on GL until
    it hands over, and that would be measured instead)."""
    subprocess.run([sys.executable, "-m", "pixelsand_ros.cli", "warm", "--scenes", ",".join(scenes)],
                   check=True, capture_output=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--scenes", default=",".join(builtin_scenes()))
    parser.add_argument("--scale", type=int, default=1, help="each canvas this many times its shipped width and height")
    parser.add_argument("--size", action="append", default=[], metavar="NAME=WxH",
                        help="run scene NAME at this canvas instead (repeatable)")
    parser.add_argument("--out", help="also write the rows as JSON here")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="another node parameter for every scene, e.g. backend=gl")
    args = parser.parse_args()
    extra = tuple(p.replace("=", ":=", 1) for p in args.param)   # ':=' here would read as a remap to rclpy
    runs = canvases(args.scenes.split(","), args.scale, args.size)
    warm(sorted({scene for scene, _ in runs}))
    dense = [dense_512()]
    rows = []
    for scene, size in runs:
        rows.append(run(scene, args.seconds, size, extra=extra))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    dense.append(dense_512())
    if args.out:
        Path(args.out).write_text(json.dumps({"dense_512_msteps": dense, "rows": rows}, indent=1) + "\n")
    print(f"dense 512x512, CPU backend, the same run: {dense[0]} M cell-steps/s before, {dense[1]} after\n")
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
