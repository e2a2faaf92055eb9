"""Readback plus message build time per frame, for the node's publishing path.

    .venv/bin/python benchmarks/publish_cost.py [--repeats 50]

"one copy": what the node does — GL writes straight into the reused
sensor_msgs/Image data array. "after a step": the same right after a step,
as the node does once per published frame (the GL work of the step is
finished first, untimed). "baseline": read into a new numpy array, then
bytes, then the message (the obvious path, same run). "compressed": the
~/image/compressed PNG of frames of the default scene (what the node's
encoding thread does per frame), its size and the bandwidth at 30 Hz beside
the raw topic's. Prints one JSON object with median milliseconds.
"""

from __future__ import annotations

import argparse
import array
import json
import statistics
import time

from sensor_msgs.msg import Image

from pixelsand_ros.tools.bench import dense_moving
from pixelsand_ros.images.codec import encode_png
from pixelsand_ros.scenes import SceneRunner, load_scene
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


def compressed(w: int, h: int, frames: int = 90, rate: float = 30.0) -> dict:
    """PNG cost and size over the first ``frames`` frames of the default scene at w×h."""
    scene = load_scene("default").with_config(width=w, height=h)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        shots = []
        for _ in range(frames):
            runner.advance(1.0 / rate)
            shots.append(sim.read_image())
    times, sizes = [], []
    for rgba in shots:
        t = time.perf_counter()
        data, _ = encode_png(rgba, "rgba8")
        times.append((time.perf_counter() - t) * 1e3)
        sizes.append(len(data))
    raw = w * h * 4
    mean = statistics.mean(sizes)
    return {"size": f"{w}x{h}", "png_encode_ms_median": round(statistics.median(times), 2),
            "png_bytes_mean": round(mean), "raw_bytes": raw, "ratio": round(raw / mean, 1),
            "raw_MB_per_s_at_30Hz": round(raw * rate / 1e6, 2), "png_MB_per_s_at_30Hz": round(mean * rate / 1e6, 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    print(json.dumps({"readback": [measure(640, 480, args.repeats), measure(1920, 1080, args.repeats)],
                      "compressed": [compressed(320, 240), compressed(640, 480)]}))


if __name__ == "__main__":
    main()
