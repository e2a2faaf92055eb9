"""Readback plus message build time per frame, for the node's publishing path, and what a frame
costs through DDS.

    .venv/bin/python benchmarks/publish_cost.py [--repeats 50] [--dds-frames 150]

"one copy": what the node does — GL writes straight into the reused
sensor_msgs/Image data array. "after a step": the same right after a step,
as the node does once per published frame (the GL work of the step is
finished first, untimed). "rgb8": the node's rgb8 frame, read and
written into the message without its alpha. "baseline": read into a new numpy array, then
bytes, then the message (the obvious path, same run). "compressed": the
~/image/compressed PNG of frames of the default scene (what the node's
encoding thread does per frame), its size and the bandwidth at 30 Hz beside
the raw topic's. "dds": 1920×1080 frames published at 30 Hz from a child process to a
subscriber in a child of its own (the node's QoS: reliable, depth 1), each way
rclpy offers, with Fast DDS's defaults: the reused Image (what the node does), the same message
serialised once beforehand and published as bytes, rgb8 (no alpha), and
the Image to a subscriber whose glibc keeps freed memory
(``MALLOC_TRIM_THRESHOLD_``); then the Image from a publisher with the node's own Fast DDS
profile (``config/fastdds_frames.xml``: a shared-memory segment that holds whole frames), to
each of those subscribers (which keep Fast DDS's defaults); for each the publish call (median), the CPU
each side spends a frame (the publisher's includes its DDS threads) and
the frames received. rclpy has no loaned messages, and Fast DDS loans only
fixed-size types, which Image is not. Prints one JSON object with median
milliseconds.
"""

from __future__ import annotations

import argparse
import array
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_harness import ROS_ENV  # noqa: E402  (this run's DDS domain, kept on this host)

import rclpy  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from pixelsand_ros.ros import dds_profile  # noqa: E402
from pixelsand_ros.tools.bench import dense_moving  # noqa: E402
from pixelsand_ros.images.codec import encode_into, encode_png  # noqa: E402
from pixelsand_ros.scenes import SceneRunner, load_scene  # noqa: E402
from pixelsand_ros.simulation import SimConfig, Simulation  # noqa: E402

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE)
TOPIC = "/publish_cost/image"
#: a glibc that keeps what is freed (up to 256 MB) instead of handing it back at once
KEEPING_MALLOC = {"MALLOC_TRIM_THRESHOLD_": str(256 << 20), "MALLOC_MMAP_THRESHOLD_": str(32 << 20)}
#: the frames each side skips before counting (discovery, first allocations)
WARM_FRAMES = 10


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
                rgb = array.array("B", bytes(w * h * 3))    # the node's rgb8: read, then into the message
                out["image_rgb8_ms"] = _median_ms(lambda: encode_into(sim.read_image(), "rgb8", rgb), repeats)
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


def subscriber(seconds: float, domain: str) -> None:
    """The child: take frames for ``seconds`` in the parent's DDS ``domain``; print the count and the
    CPU a frame past the first few."""
    os.environ["ROS_DOMAIN_ID"] = domain    # (importing ros_harness chose one of this process's own)
    rclpy.init()
    node = rclpy.create_node("publish_cost_subscriber")
    count, since = [0], [0.0]

    def take(_msg: Image) -> None:
        count[0] += 1
        if count[0] == WARM_FRAMES:
            since[0] = time.process_time()
    node.create_subscription(Image, TOPIC, take, QOS)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    counted = count[0] - WARM_FRAMES
    cpu = (time.process_time() - since[0]) / counted * 1e3 if counted > 0 else None
    print(json.dumps({"received": count[0], "cpu_ms_per_frame": cpu and round(cpu, 2)}))


@dataclass(frozen=True)
class Way:
    """A way to send the frame: its encoding, whether it is serialised once beforehand, whether the
    publisher's process gets the node's Fast DDS profile (as ``dds_profile.choose`` gives it to the node;
    otherwise Fast DDS's defaults) and what the subscriber's environment adds (each side is a process of
    its own; the subscriber keeps Fast DDS's defaults)."""

    encoding: str = "rgba8"
    serialised: bool = False
    node_profile: bool = False
    subscriber_env: dict = field(default_factory=dict)


WAYS = {
    "rgba8, Fast DDS defaults": Way(),
    "rgba8, pre-serialised, Fast DDS defaults": Way(serialised=True),
    "rgb8, Fast DDS defaults": Way(encoding="rgb8"),
    "rgba8, Fast DDS defaults, subscriber keeping memory": Way(subscriber_env=KEEPING_MALLOC),
    "rgba8, the node's Fast DDS profile": Way(node_profile=True),
    "rgba8, the node's profile, subscriber keeping memory": Way(node_profile=True, subscriber_env=KEEPING_MALLOC),
}


def child_env(extra: dict | None = None) -> dict:
    """This process's environment and this run's DDS domain, without a Fast DDS profiles file, and ``extra``."""
    env = {**os.environ, **ROS_ENV, **(extra or {})}
    env.pop(dds_profile.PROFILES_VARIABLE, None)
    return env


def frame(encoding: str, w: int = 1920, h: int = 1080) -> Image:
    """A full frame of the dense moving canvas in ``encoding`` (rgba8 or rgb8)."""
    image, _ = dense_moving(w, h, 240.0)
    msg = Image(height=h, width=w, encoding=encoding, step=w * (4 if encoding == "rgba8" else 3))
    msg.data = array.array("B", (image if encoding == "rgba8" else image[..., :3]).tobytes())
    return msg


def publisher(name: str, frames: int, rate: float = 30.0) -> None:
    """The publisher child of way ``name``: ``frames`` frames at ``rate`` to a subscriber child of its
    own; prints the figures as JSON."""
    way, msg = WAYS[name], frame(WAYS[name].encoding)
    rclpy.init()
    node = rclpy.create_node("publish_cost")
    pub = node.create_publisher(Image, TOPIC, QOS)
    seconds = frames / rate + 6.0
    child = subprocess.Popen([sys.executable, __file__, "--subscriber", str(seconds), ROS_ENV["ROS_DOMAIN_ID"]],
                             env=child_env(way.subscriber_env), stdout=subprocess.PIPE, text=True)
    try:
        payload = serialize_message(msg) if way.serialised else msg
        end = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0:
            if time.monotonic() > end:
                raise RuntimeError("the subscriber child did not connect within 30 s")
            time.sleep(0.05)
        times, cpu_from = [], None
        for i in range(frames):
            if i == WARM_FRAMES:
                cpu_from = time.process_time()
            start = time.perf_counter()
            pub.publish(payload)
            times.append(time.perf_counter() - start)
            time.sleep(max(0.0, 1.0 / rate - (time.perf_counter() - start)))
        cpu = (time.process_time() - cpu_from) / (frames - WARM_FRAMES) * 1e3
        sub = json.loads(child.communicate(timeout=seconds + 30)[0])
    finally:
        if child.poll() is None:
            child.kill()
        node.destroy_node()
        rclpy.shutdown()
    print(json.dumps({"way": name, "bytes": msg.step * msg.height,
                      "publish_ms_median": round(statistics.median(times) * 1e3, 2),
                      "publisher_cpu_ms_per_frame": round(cpu, 2), "subscriber_cpu_ms_per_frame": sub["cpu_ms_per_frame"],
                      "sent": frames, "received": sub["received"]}))


def dds(frames: int) -> dict:
    """Each way of WAYS through DDS, its publisher in a process of its own (Fast DDS reads its
    profile once a process)."""
    ways = []
    for name, way in WAYS.items():
        env = child_env()
        if way.node_profile:
            note = dds_profile.choose(env, Path.cwd())
            if dds_profile.PROFILES_VARIABLE not in env:
                raise RuntimeError(f"the node would not get its Fast DDS profile here: {note}")
        out = subprocess.run([sys.executable, __file__, "--publisher", name, str(frames)], check=True, env=env,
                             stdout=subprocess.PIPE, text=True)
        ways.append(json.loads(out.stdout.strip().splitlines()[-1]))
    rgba = frame("rgba8")
    return {"size": f"{rgba.width}x{rgba.height}", "serialise_message_ms": _median_ms(lambda: serialize_message(rgba), 20),
            "ways": ways}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--dds-frames", type=int, default=150)
    parser.add_argument("--subscriber", nargs=2, help=argparse.SUPPRESS)    # (the child: seconds, domain)
    parser.add_argument("--publisher", nargs=2, help=argparse.SUPPRESS)     # (the child: way, frames)
    args = parser.parse_args()
    if args.subscriber is not None:
        subscriber(float(args.subscriber[0]), args.subscriber[1])
        return
    if args.publisher is not None:
        publisher(args.publisher[0], int(args.publisher[1]))
        return
    print(json.dumps({"readback": [measure(640, 480, args.repeats), measure(1920, 1080, args.repeats)],
                      "compressed": [compressed(320, 240), compressed(640, 480)],
                      "dds": dds(args.dds_frames)}))


if __name__ == "__main__":
    main()
