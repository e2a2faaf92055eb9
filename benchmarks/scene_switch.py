"""The gap in the frames when a running node switches scenes (the live ``scene`` parameter): one
node walks through every ordered pair of three shipped scenes (``original`` 504×304, ``display``
1920×1080, ``fireworks`` 320×240) at 30 Hz; for each switch, the longest gap between the stamps
of consecutive frames from the request to a second after the new scene runs,
in frame periods (the issue's bound: 2), beside the longest in the second before the request (the
scene's own jitter on this machine), and the seconds from the request to the switch.

    .venv/bin/python benchmarks/scene_switch.py [--cold]

``--cold`` runs the node on an empty compile cache (a new install: each scene's CPU step compiles
while the one before runs on). Prints one JSON object. Needs the ROS wheels (make installs them).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_harness import Client, set_parameter, start_node, stats, stop_node  # noqa: E402

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

RATE = 30.0
START = "original"
WALK = ("display", "fireworks", "original", "fireworks", "display", "original")


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def switch(client: Client, scene: str) -> dict:
    """Switch to ``scene``; its gap figures."""
    client.spin_for(1.0)
    requested = time.monotonic()
    ok, reason = set_parameter(client, "/pixelsand", "scene", scene)
    if not ok:
        raise SystemExit(f"the node refused scene {scene}: {reason}")

    def running() -> bool:
        values = stats(client.received["stats"][-1][1]) if client.received["stats"] else {}
        return values.get("scene") == scene and values.get("scene_next") == ""
    client.wait_for(running, 600, f"scene {scene}")
    switched = time.monotonic()
    client.spin_for(1.0)
    frames = [(t, _stamp(m)) for t, m in client.received["image"] if t >= requested - 1.0]
    client.received["image"].clear()
    return {"to": scene, "seconds_to_switch": round(switched - requested, 3), "frames": len(frames),
            "steady_max_gap_periods": _max_gap([s for t, s in frames if t < requested]),
            "max_gap_periods": _max_gap([s for t, s in frames if t >= requested - 0.1])}


def _max_gap(stamps: list[float]) -> float | None:
    """The longest time between two consecutive stamps, in frame periods."""
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    return round(max(gaps) * RATE, 2) if gaps else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="an empty compile cache (NUMBA_CACHE_DIR)")
    args = parser.parse_args()
    if args.cold:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="pixelsand-cold-")
    # (a history deep enough that a client slow to take 8 MB frames still sees every stamp)
    proc = start_node(f"scene:={START}", f"rate:={RATE}", "depth:=30")
    client = Client("pixelsand_switch_bench")
    try:
        client.subscribe(Image, "/pixelsand/image", "image", depth=100)
        client.subscribe(DiagnosticStatus, "/pixelsand/stats", "stats", depth=100)
        client.wait_for(lambda: client.received["image"], 60, "the first frame")
        switches = [{"from": before, **switch(client, scene)} for before, scene in zip((START, *WALK), WALK)]
    finally:
        client.close()
        stop_node(proc)
    print(json.dumps({"rate": RATE, "cold": args.cold, "switches": switches,
                      "worst_gap_periods": max(s["max_gap_periods"] or 0 for s in switches)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
