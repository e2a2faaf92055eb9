"""Readback plus message build time per frame, for the node's publishing path.

    .venv/bin/python benchmarks/publish_cost.py [--repeats 50]

"one copy": what the node does — GL writes straight into the reused
sensor_msgs/Image data array. "after a step": the same right after a step,
as the node does once per published frame (the GL work of the step is
finished first, untimed). "baseline": read into a new numpy array, then
bytes, then the message (the obvious path, same run).
Prints one JSON object with median milliseconds.
"""

from __future__ import annotations

import argparse
import array
import json
import statistics
import time

from sensor_msgs.msg import Image

from pixelsand_ros.bench import dense_moving
from pixelsand_ros.simulation import SimConfig, Simulation


def _median_ms(fn, repeats: int, before=None) -> float:
    fn()
    times = []
    for _ in range(repeats):
        if before:
            before()
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return round(statistics.median(times), 3)


def measure(w: int, h: int, repeats: int) -> dict:
    with Simulation(SimConfig(width=w, height=h)) as sim:
        image, speed = dense_moving(w, h, 240.0)
        sim.load_image(image, speed)
        sim.step(2)
        out = {"size": f"{w}x{h}"}
        for name, bpp, read in (("image", 4, sim.read_image), ("speed", 8, sim.read_speed)):
            msg = Image(height=h, width=w, encoding="rgba8" if name == "image" else "32FC2", step=w * bpp)
            msg.data = array.array("B", bytes(w * h * bpp))

            def one_copy():
                sim.read_into(name, msg.data)

            def baseline():
                m = Image(height=h, width=w, encoding=msg.encoding, step=msg.step)
                m.data = read().tobytes()

            out[f"{name}_one_copy_ms"] = _median_ms(one_copy, repeats)
            if name == "image":       # a step, then a GL sync, untimed
                out["image_after_step_ms"] = _median_ms(one_copy, repeats, before=lambda: (sim.step(1),
                                                                                          sim.particle_count()))
            out[f"{name}_baseline_ms"] = _median_ms(baseline, repeats)
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    print(json.dumps([measure(640, 480, args.repeats), measure(1920, 1080, args.repeats)]))


if __name__ == "__main__":
    main()
