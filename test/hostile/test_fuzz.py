"""Property-based fuzzing (Hypothesis) of everything a user can send: explosion,
force, click and image messages, parameter values, and scene files. The node
must stay up, keep publishing, never hit an internal error, conserve particles
where nothing may change their number, and its counters must add up."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import AccelStamped, Point, PointStamped  # noqa: E402
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rcl_interfaces.msg import Parameter as ParamMsg  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from ..ros_harness import Client, image_array, parameter_value, start_node, stats, stop_node  # noqa: E402
from pixelsand_ros.ros.parameters import PARAMS  # noqa: E402
from pixelsand_ros.scenes import SceneError, SceneRunner, parse_scene  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402

W, H = 48, 32
#: against a running node (state carries from one example to the next), so no shrinking
FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                phases=[Phase.explicit, Phase.generate],
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

#: any double a message field can carry, the awkward ones often
doubles = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e9, -1e9, 1e9 + 1, 1e300, 5e-324, float(W), float(H)]),
                    st.floats(-2.0 * W, 3.0 * W))


class Fuzzed:
    """A node with a client, publishers on every input topic, and its stats."""

    def __init__(self, name: str, *params: str) -> None:
        self.name = name
        self.proc = start_node(f"width:={W}", f"height:={H}", "rate:=20.0", "resting:=false", *params, name=name)
        self.c = Client(f"{name}_client")
        self.c.subscribe(Image, f"/{name}/image", "image")
        self.c.subscribe(DiagnosticStatus, f"/{name}/stats", "stats")
        self.c.wait_for(lambda: self.c.received["image"], 30, "the first frame")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {t: self.c.node.create_publisher(m, f"/{name}/{t}", qos) for t, m in (
            ("explosion", PointStamped), ("force", AccelStamped), ("image_mouse_left", Point),
            ("reset_image", Image))}
        self.c.wait_for(lambda: all(p.get_subscription_count() for p in self.pubs.values()), 10, "subscribers")
        self.initial = int(np.count_nonzero(image_array(self.c.received["image"][-1][1])[..., 3]))

    def stats(self) -> dict:
        self.c.received["stats"].clear()
        self.c.wait_for(lambda: self.c.received["stats"], 10, "stats")
        return stats(self.c.received["stats"][-1][1])

    def latest_stats(self, since: float | None = None) -> dict | None:
        """The newest ~/stats received (after ``since``, a time.monotonic() instant), without waiting."""
        if since is None:
            self.c.wait_for(lambda: self.c.received["stats"], 10, "stats")
        received = self.c.received["stats"]
        if not received or (since is not None and received[-1][0] <= since):
            return None
        return stats(received[-1][1])

    def alive(self) -> None:
        assert self.proc.poll() is None, self.proc.communicate()[0]

    def fresh_frame(self) -> np.ndarray:
        self.c.received["image"].clear()
        self.c.wait_for(lambda: self.c.received["image"], 10, "a frame")
        return image_array(self.c.received["image"][-1][1])

    def close(self) -> None:
        self.c.close()
        status, _, out = stop_node(self.proc)
        assert status == 0 and "Traceback" not in out, out


@pytest.fixture(scope="module")
def msgs():
    node = Fuzzed("fuzz_msgs")
    yield node
    node.close()


@pytest.fixture(scope="module")
def params():
    node = Fuzzed("fuzz_params")
    yield node
    node.close()


def _message(kind: str, a: float, b: float, c: float):
    if kind == "explosion":
        msg = PointStamped()
        msg.point.x, msg.point.y, msg.point.z = a, b, c
    elif kind == "force":
        msg = AccelStamped()
        msg.accel.linear.x, msg.accel.linear.y, msg.accel.angular.z = a, b, c
    else:
        msg = Point(x=a, y=b, z=c)
    return msg


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["explosion", "force", "image_mouse_left"]), doubles, doubles, doubles),
                min_size=1, max_size=8))
def test_explosions_forces_and_clicks_never_break_or_leak(msgs, batch):
    for kind, a, b, c in batch:
        msgs.pubs[kind].publish(_message(kind, a, b, c))
    msgs.c.spin_for(0.05)
    msgs.alive()


def test_after_the_message_fuzz_particles_are_conserved_and_nothing_failed(msgs):
    msgs.pubs["force"].publish(AccelStamped())       # clears whatever force the fuzz left
    msgs.c.spin_for(0.3)
    assert int(np.count_nonzero(msgs.fresh_frame()[..., 3])) == msgs.initial
    s = msgs.stats()
    assert s["errors"] == 0 and s["refused"] > 0
    assert s["explosions_received"] == s["explosions_applied"] + s["explosions_dropped"] + s["explosions_queued"]


encodings = st.sampled_from(["rgba8", "bgra8", "rgb8", "bgr8", "mono8", "yuv422", "16UC1", "", "RGBA8", "rgba8\0"])


@st.composite
def images(draw):
    w, h = draw(st.integers(0, 40)), draw(st.integers(0, 40))
    step = draw(st.one_of(st.integers(0, 200), st.just(w * 4), st.just(w * 3), st.just(w)))
    size = draw(st.one_of(st.just(h * step), st.integers(0, 8000)))
    data = draw(st.binary(min_size=size, max_size=size)) if size < 512 else bytes(
        draw(st.integers(0, 255)) for _ in range(1)) * size
    return Image(height=h, width=w, encoding=draw(encodings), step=step, data=data)


@pytest.mark.slow
@settings(FUZZ, max_examples=15)
@given(st.lists(images(), min_size=1, max_size=3))
def test_reset_images_are_applied_or_refused_and_counted(msgs, batch):
    before = msgs.latest_stats()    # (what the last example ended with: it waited until all was counted)
    sent = time.monotonic()
    for msg in batch:   # at once: ~/reset_image keeps every message, so none goes uncounted
        msgs.pubs["reset_image"].publish(msg)

    def accounted() -> bool:
        s = msgs.latest_stats(since=sent)
        return s is not None and s["loading"] == 0 and sum(s[k] - before[k] for k in (
            "refused", "images_loaded", "images_replaced", "reset_images_lost")) >= len(batch)
    msgs.c.wait_for(accounted, 30, "every image applied, refused, replaced or counted lost")
    msgs.alive()
    assert msgs.stats()["errors"] == 0


def _values():
    return st.one_of(st.booleans(), st.integers(-2**63, 2**63 - 1), st.integers(-5, 300), doubles,
                     st.text(max_size=12), st.sampled_from(["builtin:heap", "builtin:nope", "/", "/dev/null",
                                                            "closed", "open", "bounce", "rgb8", "numpy"]),
                     st.lists(doubles, max_size=3), st.lists(st.sampled_from(["closed", "open", "lava"]), max_size=5))


@pytest.mark.slow
@FUZZ
@given(st.lists(st.tuples(st.sampled_from(sorted(PARAMS) + ["use_sim_time", "undeclared"]), _values()),
                min_size=1, max_size=3))
def test_parameter_values_are_applied_or_refused_never_hang(params, batch):
    for name, value in batch:
        if isinstance(value, float) and name == "time_scale":
            value = min(abs(value), 5.0) if math.isfinite(value) else value   # keep the node's clock useful
        request = SetParameters.Request(parameters=[ParamMsg(name=name, value=parameter_value(value))])
        reply = params.c.call(SetParameters, f"/{params.name}/set_parameters", request, timeout=20)
        assert len(reply.results) == 1
    params.alive()


@pytest.mark.slow
def test_after_the_parameter_fuzz_the_node_still_publishes(params):
    params.fresh_frame()
    assert params.stats()["errors"] == 0


# -- scene files (the library: whatever load accepts must run) --------------------------------
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                    st.floats(-2.0, 2.0), st.integers(-10**400, 10**400),     # past float range too
                    st.sampled_from([2**63, -2**63 - 1, 2**64, 1.7976931348623157e308, 5e-324, -0.0]))
entries = {
    "explosions": st.fixed_dictionaries({"at": numbers, "x": numbers, "y": numbers, "strength": numbers,
                                         "radius": numbers}, optional={"every": numbers}),
    "emitters": st.fixed_dictionaries({"rect": st.lists(numbers, min_size=4, max_size=4), "rate": numbers},
                                      optional={"speed": st.lists(numbers, min_size=2, max_size=2),
                                                "start": numbers, "stop": numbers}),
    "forces": st.fixed_dictionaries({"kind": st.sampled_from(["color_sort", "noise_wind", "accelerate", "pin",
                                                              "gust"])},
                                    optional={"strength": numbers, "start": numbers, "duration": numbers,
                                              "vector": st.lists(numbers, min_size=2, max_size=2),
                                              "cell": st.integers(-3, 100), "jitter": numbers}),
}
scenes = st.fixed_dictionaries({}, optional={
    "max_speed": numbers, "gravity": st.lists(numbers, min_size=2, max_size=2), "transfer_ratio": numbers,
    "bounce": numbers, "borders": st.sampled_from(["closed", "open", "bounce", "lava"]),
    **{k: st.lists(v, max_size=3) for k, v in entries.items()}})


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(scenes)
def test_a_scene_file_either_is_refused_with_a_reason_or_runs(data):
    try:
        scene = parse_scene({"canvas": {"width": 24, "height": 16}, "image": "builtin:scatter", **data},
                            "fuzz.yaml")
    except SceneError as exc:
        assert str(exc).startswith("fuzz.yaml: ")
        return
    scene = scene.with_config(backend="numpy")
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for _ in range(3):
            runner.advance(0.25, max_substeps=8)
        assert np.isfinite(sim.read_speed()).all()
