"""The ROS 2 node ``pixelsand``: parameters, topics and services mapped onto a
:class:`~pixelsand_ros.simulation.Simulation`. The only module that imports rclpy.
"""

from __future__ import annotations

import array
import math
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, PointStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Image
from std_srvs.srv import SetBool, Trigger

from . import config as C
from .display import SpeedLines
from .gl_context import GLUnavailableError
from .image_codec import OUTPUT_ENCODINGS, decode_image, encode_frame
from .images import BUILTINS, fit_to_canvas, read_png, resolve_image
from .resources import share_dir
from .scenes import Scene, SceneRunner, load_scene
from .simulation import SimConfig, Simulation

#: images decoded from files or messages: at most this many pixels (checked
#: before decoding, so decompression bombs are refused cheaply)
IMAGE_MAX_PIXELS = 8192 * 8192
#: explosions kept between two frames; a flood beyond this drops the oldest
MAX_QUEUED_EXPLOSIONS = 64
#: explosion centres are accepted up to one canvas size outside the canvas
OFF_CANVAS_MARGIN = 1.0
WARN_THROTTLE_S = 2.0
#: ~/debug/<name> topics: the map as (bytes, encoding)
DEBUG_MAPS = {
    "move": lambda sim: (np.ascontiguousarray(sim.read_move(), "<f4").tobytes(), "32FC2"),
    "intent": lambda sim: (sim.read_intent().tobytes(), "mono8"),
    "delete": lambda sim: (sim.read_delete().tobytes(), "mono8"),
}
STATS_PERIOD_S = 0.5
#: while nothing can change, the last frames are published again this often (for late subscribers)
IDLE_REPUBLISH_S = 1.0


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its type, range, whether it can change live, and help."""

    type: int
    description: str
    read_only: bool = False
    float_range: tuple[float, float] | None = None
    int_range: tuple[int, int] | None = None
    check: Callable[[Any], Any] | None = None   # raises ValueError with the reason

    def descriptor(self, name: str) -> ParameterDescriptor:
        d = ParameterDescriptor(name=name, type=self.type, description=self.description,
                                read_only=self.read_only)
        if self.float_range:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.float_range[0]),
                                                         to_value=float(self.float_range[1]), step=0.0)]
        if self.int_range:
            d.integer_range = [IntegerRange(from_value=self.int_range[0], to_value=self.int_range[1], step=1)]
        return d


D, I, S, B = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER,
              ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BOOL)
DA, SA = ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY


def _choice(name: str, choices) -> Callable[[str], str]:
    return lambda v: C.check_choice(name, v, tuple(choices))


def _ranged(name: str, low: float, high: float) -> Callable[[float], float]:
    return lambda v: C.check_range(name, v, low, high)


PARAMS: dict[str, ParamSpec] = {
    "scene": ParamSpec(S, "scene that gives the defaults below: a built-in name (default, fireworks) or a "
                          "scene .yaml file", read_only=True),
    "width": ParamSpec(I, "canvas width, px", True, int_range=(1, C.MAX_SIDE)),
    "height": ParamSpec(I, "canvas height, px", True, int_range=(1, C.MAX_SIDE)),
    "rate": ParamSpec(D, "frames per second, Hz", float_range=(0.1, 240.0), check=_ranged("rate", 0.1, 240.0)),
    "max_speed": ParamSpec(D, "bound on |v|, px/s; one step is 1/max_speed s", True,
                           float_range=C.MAX_SPEED_RANGE),
    "precision": ParamSpec(S, "float | rgba8", True, check=_choice("precision", C.PRECISIONS)),
    "gravity": ParamSpec(DA, "uniform acceleration [x, y], px/s² (x right, y down)",
                         check=lambda v: C.check_vector("gravity", v, C.GRAVITY_LIMIT)),
    "transfer_ratio": ParamSpec(D, "share of a blocked mover's speed passed on in a collision",
                                float_range=(0.0, 1.0), check=_ranged("transfer_ratio", 0, 1)),
    "borders": ParamSpec(SA, "left, right, top, bottom: closed | open | bounce (one value: all sides)",
                         check=C.check_borders),
    "bounce": ParamSpec(D, "factor on the reflected speed at bounce borders", float_range=(0.0, 1.0),
                        check=_ranged("bounce", 0, 1)),
    "sliding": ParamSpec(B, "granular sliding: blocked sand takes a free diagonal (piles)", True),
    "resting": ParamSpec(B, "rest rule: settled sand rests until pushed, and costs nothing", True),
    "image": ParamSpec(S, f"initial image: a PNG path or builtin:NAME ({', '.join(BUILTINS)}); "
                          "setting it loads the image and resets"),
    "frame_id": ParamSpec(S, "header.frame_id of published images"),
    "reliability": ParamSpec(S, "QoS of the publishers: reliable | best_effort", True,
                             check=_choice("reliability", ("reliable", "best_effort"))),
    "depth": ParamSpec(I, "QoS history depth of the publishers", True, int_range=(1, 100)),
    "seed": ParamSpec(I, "seed of the tie-break order", True, int_range=(0, 2**62)),
    "time_scale": ParamSpec(D, "simulated seconds per real second", float_range=(0.0, 100.0),
                            check=_ranged("time_scale", 0, 100)),
    "max_substeps_per_frame": ParamSpec(I, "cap on steps per frame; time beyond it is dropped",
                                        int_range=(1, 1_000_000)),
    "explosion_strength": ParamSpec(D, "strength of ~/explosion when z <= 0, px/s", float_range=(0.0, 1e9),
                                    check=_ranged("explosion_strength", 0, 1e9)),
    "explosion_radius": ParamSpec(D, "radius of ~/explosion, px", float_range=(0.1, 1e6),
                                  check=_ranged("explosion_radius", 0.1, 1e6)),
    "encoding": ParamSpec(S, "encoding of ~/image: rgba8 | rgb8 | bgr8 | mono8",
                          check=_choice("encoding", OUTPUT_ENCODINGS)),
    "backend": ParamSpec(S, "gl | numpy (the CPU reference)", True, check=_choice("backend", C.BACKENDS)),
    "speed_lines": ParamSpec(D, "fading trails on ~/image only, never in the state: the fade per frame, "
                                "0 = off (then ~/image is read straight into the message)",
                             float_range=(0.0, 0.99), check=_ranged("speed_lines", 0, 0.99)),
    "status_period": ParamSpec(D, "seconds between status log lines; 0 turns them off",
                               float_range=(0.0, 3600.0), check=_ranged("status_period", 0, 3600)),
}


def _defaults(scene: Scene) -> dict[str, Any]:
    cfg = scene.config
    return {
        "width": cfg.width, "height": cfg.height, "rate": 30.0, "max_speed": cfg.max_speed,
        "precision": cfg.precision, "gravity": [float(g) for g in cfg.gravity],
        "transfer_ratio": cfg.transfer_ratio, "borders": list(cfg.borders), "bounce": cfg.bounce,
        "sliding": cfg.sliding, "resting": cfg.resting, "image": scene.image, "frame_id": "pixelsand",
        "reliability": "reliable",
        "depth": 1, "seed": cfg.seed, "time_scale": 1.0, "max_substeps_per_frame": 16,
        "explosion_strength": 600.0, "explosion_radius": 40.0, "encoding": "rgba8", "backend": cfg.backend,
        "speed_lines": 0.0, "status_period": 0.0,
    }


class StartupError(RuntimeError):
    """The node cannot start: one line says why."""


class PixelSandNode(Node):
    """Steps the simulation on a timer and publishes what is subscribed."""

    def __init__(self) -> None:
        super().__init__("pixelsand")
        self._decoded: tuple[str, np.ndarray] | None = None   # last image a parameter named
        self._declare_parameters()
        self.sim = self._make_simulation()
        self._initial = self._image_from_param(self.p("image"))
        self.sim.load_image(self._initial)
        self.runner = SceneRunner(self.scene, self.sim)
        self.paused = False
        self._force = (0.0, 0.0)
        self._explosions: deque[tuple[float, float, float, float]] = deque(maxlen=MAX_QUEUED_EXPLOSIONS)
        self.counters = {"frames": 0, "idle_frames": 0, "readback_image": 0, "readback_speed": 0,
                         "readback_speed_color": 0, "readback_debug": 0, "refused": 0, "explosions_received": 0,
                         "explosions_dropped": 0}
        self._messages: dict[tuple[str, str], Image] = {}   # reused: publish copies them out
        self._current: set[tuple[str, str]] = set()   # messages that hold the state as it is now
        self._last_publish = 0.0
        self._lines = SpeedLines(self.p("speed_lines"))
        self._make_interfaces()
        self._last_tick = self.get_clock().now()
        self._window = (time.perf_counter(), self.sim.sim_time, 0)
        self._rtf, self._fps, self._dropped_s = 0.0, 0.0, 0.0
        self._last_stats = 0.0
        self._last_status = time.perf_counter()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"pixelsand: {self.sim.width}x{self.sim.height} {self.sim.config.precision} on "
            f"{self.sim.backend_name}, {self.sim.particle_count()} particles, {self.p('rate'):g} Hz; "
            f"shaders from {share_dir()}")

    # -- parameters ------------------------------------------------------------
    def p(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _declare_parameters(self) -> None:
        self.declare_parameter("scene", "default", PARAMS["scene"].descriptor("scene"))
        try:
            self.scene = load_scene(self.p("scene"))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        for name, value in _defaults(self.scene).items():
            try:
                self.declare_parameter(name, value, PARAMS[name].descriptor(name))
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                raise StartupError(f"parameter {name}: {exc}") from None
        for name in PARAMS:   # values given at start-up pass the same checks as live ones
            try:
                self._check(name, self.p(name))
            except ValueError as exc:
                raise StartupError(f"parameter {name}: {exc}") from None

    def _check(self, name: str, value: Any) -> None:
        spec = PARAMS[name]
        if spec.check is not None:
            spec.check(value)
        if name == "image":
            self._image_from_param(value)

    def _make_simulation(self) -> Simulation:
        try:
            cfg = SimConfig(width=self.p("width"), height=self.p("height"), max_speed=self.p("max_speed"),
                            precision=self.p("precision"), gravity=tuple(self.p("gravity")),
                            transfer_ratio=self.p("transfer_ratio"), seed=self.p("seed"),
                            borders=tuple(self.p("borders")), bounce=self.p("bounce"),
                            backend=self.p("backend"), sliding=self.p("sliding"), resting=self.p("resting"),
                            forces=self.scene.config.forces)
            self.scene = replace(self.scene, config=cfg, image=self.p("image"))
            return Simulation(cfg)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        except GLUnavailableError as exc:
            raise StartupError(str(exc)) from None

    def _image_from_param(self, spec: str) -> np.ndarray:
        """Decode the image a parameter names, fitted to the canvas.

        Validation decodes it; the cache lets applying it reuse that work.
        """
        if self._decoded is not None and self._decoded[0] == spec:
            return self._decoded[1]
        if not spec:
            raise ValueError("image must be a PNG path or builtin:NAME")
        w, h = self.p("width"), self.p("height")
        if spec.startswith("builtin:"):
            img = resolve_image(spec, w, h, self.p("seed"))
        else:
            img = fit_to_canvas(read_png(spec, IMAGE_MAX_PIXELS), w, h)
        self._decoded = (spec, img)
        return img

    def _validate_parameters(self, params: list) -> SetParametersResult:
        for param in params:
            if param.name not in PARAMS:
                continue
            try:
                self._check(param.name, param.value)
            except ValueError as exc:
                self.counters["refused"] += 1
                return SetParametersResult(successful=False, reason=f"{param.name}: {exc}")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list) -> None:
        for param in params:
            name, value = param.name, param.value
            if name == "gravity":
                self._update_gravity()
            elif name == "transfer_ratio":
                self.sim.set_transfer_ratio(value)
            elif name == "borders":
                self.sim.set_borders(value)
            elif name == "bounce":
                self.sim.set_bounce(value)
            elif name == "rate":
                self._make_timer()
            elif name == "speed_lines":
                self._lines = SpeedLines(value)
            elif name == "image":
                self._initial = self._image_from_param(value)
                self._reset()

    def _update_gravity(self) -> None:
        gx, gy = self.p("gravity")
        fx, fy = self._force
        self.sim.set_gravity((gx + fx, gy + fy))

    # -- interfaces --------------------------------------------------------------
    def _make_interfaces(self) -> None:
        reliability = (ReliabilityPolicy.BEST_EFFORT if self.p("reliability") == "best_effort"
                       else ReliabilityPolicy.RELIABLE)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.p("depth"), reliability=reliability)
        self.pub_image = self.create_publisher(Image, "~/image", qos)
        self.pub_speed = self.create_publisher(Image, "~/speed", qos)
        self.pub_speed_color = self.create_publisher(Image, "~/speed_color", qos)
        self.pub_stats = self.create_publisher(DiagnosticStatus, "~/stats", 10)
        self.pub_debug = {name: self.create_publisher(Image, f"~/debug/{name}", qos) for name in DEBUG_MAPS}
        self.create_subscription(PointStamped, "~/explosion", self._on_explosion, 100)
        self.create_subscription(AccelStamped, "~/force", self._on_force, 10)
        self.create_subscription(Image, "~/reset_image", self._on_reset_image, 2)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.timer = None
        self._make_timer()

    def _make_timer(self) -> None:
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.p("rate"), self._on_tick)

    def _refuse(self, what: str, reason: str) -> None:
        self.counters["refused"] += 1
        self.get_logger().warn(f"refused {what}: {reason}", throttle_duration_sec=WARN_THROTTLE_S)

    def _on_explosion(self, msg: PointStamped) -> None:
        x, y, z = msg.point.x, msg.point.y, msg.point.z
        if not all(math.isfinite(v) for v in (x, y, z)):
            return self._refuse("explosion", f"non-finite point ({x}, {y}, {z})")
        w, h = self.sim.width, self.sim.height
        mx, my = OFF_CANVAS_MARGIN * w, OFF_CANVAS_MARGIN * h
        if not (-mx <= x <= w + mx and -my <= y <= h + my):
            return self._refuse("explosion", f"centre ({x:g}, {y:g}) is far off the {w}x{h} canvas; "
                                             f"accepted: x in [{-mx:g}, {w + mx:g}], y in [{-my:g}, {h + my:g}]")
        strength = z if z > 0 else self.p("explosion_strength")
        if strength > C.GRAVITY_LIMIT:
            return self._refuse("explosion", f"strength {strength:g} above {C.GRAVITY_LIMIT:g} px/s")
        self.counters["explosions_received"] += 1
        if len(self._explosions) == self._explosions.maxlen:
            self.counters["explosions_dropped"] += 1
        self._explosions.append((x, y, strength, self.p("explosion_radius")))

    def _on_force(self, msg: AccelStamped) -> None:
        ax, ay = msg.accel.linear.x, msg.accel.linear.y
        try:
            C.check_vector("force", (ax, ay), C.GRAVITY_LIMIT)
        except ValueError as exc:
            return self._refuse("force", str(exc))
        self._force = (ax, ay)
        self._update_gravity()

    def _on_reset_image(self, msg: Image) -> None:
        try:
            rgba = decode_image(msg.encoding, msg.width, msg.height, msg.step, bytes(msg.data),
                                IMAGE_MAX_PIXELS)
        except ValueError as exc:
            return self._refuse("reset_image", str(exc))
        self._load(fit_to_canvas(rgba, self.sim.width, self.sim.height))

    def _reset(self) -> None:
        self._load(self._initial)

    def _load(self, rgba: np.ndarray) -> None:
        """Start again from an image: queued explosions, trails and the scene's timeline go too."""
        self.sim.load_image(rgba)
        self._explosions.clear()
        self._lines.reset()
        self.runner.restart()
        self._publish()

    def _on_reset(self, _req, resp):
        self._reset()
        resp.success, resp.message = True, "canvas reset to the initial image"
        return resp

    def _on_pause(self, req, resp):
        self.paused = bool(req.data)
        self._last_tick = self.get_clock().now()
        resp.success, resp.message = True, "paused" if self.paused else "running"
        return resp

    def _on_step(self, _req, resp):
        if not self.paused:
            resp.success, resp.message = False, "not paused: call ~/pause with true first"
            return resp
        steps = self._advance(1.0 / self.p("rate"))
        self._publish()
        resp.success, resp.message = True, f"advanced one frame ({steps} steps)"
        return resp

    # -- the frame loop ------------------------------------------------------------
    def _advance(self, seconds: float) -> int:
        while self._explosions:
            self.sim.explode(*self._explosions.popleft())
        result = self.runner.advance(seconds, self.p("time_scale"), self.p("max_substeps_per_frame"))
        self._dropped_s += result.dropped_s
        return result.steps

    def _on_tick(self) -> None:
        now = self.get_clock().now()
        elapsed = (now - self._last_tick).nanoseconds * 1e-9
        self._last_tick = now
        if not self.paused and elapsed > 0:
            self._advance(min(elapsed, 1.0))   # a stall longer than 1 s is dropped, not replayed
        if self.sim.idle and time.perf_counter() - self._last_publish < IDLE_REPUBLISH_S:
            self.counters["idle_frames"] += 1   # nothing could change: no step ran, nothing to read
        else:
            self._publish(now)
        self._report()

    def _publish(self, stamp=None) -> None:
        """Publish each map that has a subscriber; read back nothing else, and
        nothing at all for a map whose message still holds the state (idle)."""
        stamp = (stamp or self.get_clock().now()).to_msg()
        self.counters["frames"] += 1
        self._last_publish = time.perf_counter()
        if not self.sim.idle or self._lines.fade > 0:
            self._current.clear()
        encoding = self.p("encoding")
        for name, pub, enc in (("image", self.pub_image, encoding), ("speed", self.pub_speed, "32FC2"),
                               ("speed_color", self.pub_speed_color, "rgba8")):
            if pub.get_subscription_count() == 0:
                continue
            pub.publish(self._message(name, enc, stamp))
        for name, pub in self.pub_debug.items():
            if pub.get_subscription_count() > 0:
                self.counters["readback_debug"] += 1
                pub.publish(self._debug_message(name, stamp))

    def _debug_message(self, name: str, stamp) -> Image:
        """A debug view: move as 32FC2 px, intent and delete as mono8 codes
        (0-7: ring index of model.RING, 8: none, 9: leaving)."""
        data, encoding = DEBUG_MAPS[name](self.sim)
        msg = Image(height=self.sim.height, width=self.sim.width, encoding=encoding, is_bigendian=0,
                    step=self.sim.width * (8 if encoding == "32FC2" else 1))
        msg.header.stamp = stamp
        msg.header.frame_id = self.p("frame_id")
        msg.data = array.array("B", data)
        return msg

    def _message(self, name: str, encoding: str, stamp) -> Image:
        """The Image for one map. rgba8, 32FC2 and speed colours are read
        straight from GL into the message's own data array (one copy); other
        image encodings are converted on the CPU."""
        msg = self._messages.get((name, encoding))
        if msg is None:
            msg = Image(height=self.sim.height, width=self.sim.width, encoding=encoding, is_bigendian=0)
            msg.step = self.sim.width * (8 if encoding == "32FC2" else OUTPUT_ENCODINGS[encoding])
            msg.data = array.array("B", bytes(msg.step * msg.height))
            self._messages[(name, encoding)] = msg
        msg.header.stamp = stamp
        msg.header.frame_id = self.p("frame_id")
        if (name, encoding) in self._current:
            return msg
        self._current.add((name, encoding))
        self.counters[f"readback_{name}"] += 1
        if name == "image" and (encoding != "rgba8" or self._lines.fade > 0):
            data, _ = encode_frame(self._lines.apply(self.sim.read_image()), encoding)
            msg.data = array.array("B", data)
        else:
            self.sim.read_into(name, msg.data)
        return msg

    def _report(self) -> None:
        """Stats on ~/stats twice a second; a status log line every status_period."""
        wall = time.perf_counter()
        t0, sim0, ticks0 = self._window
        ticks = self.counters["frames"] + self.counters["idle_frames"]   # the frame loop's rate, idle or not
        if wall - t0 >= 1.0:
            self._rtf = (self.sim.sim_time - sim0) / (wall - t0)
            self._fps = (ticks - ticks0) / (wall - t0)
            self._window = (wall, self.sim.sim_time, ticks)
        if wall - self._last_stats >= STATS_PERIOD_S:
            self._last_stats = wall
            self.pub_stats.publish(self.stats_message())
        period = self.p("status_period")
        if period > 0 and wall - self._last_status >= period:
            self._last_status = wall
            self.get_logger().info(
                f"{self._fps:5.1f} fps | real-time factor {self._rtf:4.2f} | {self.sim.particle_count()} particles"
                f" | dropped {self._dropped_s:.2f} s | subscribers image={self.pub_image.get_subscription_count()}"
                f" speed={self.pub_speed.get_subscription_count()}"
                f" speed_color={self.pub_speed_color.get_subscription_count()}")

    def stats_message(self) -> DiagnosticStatus:
        values = {**self.counters, "steps": self.sim.steps, "sim_time": round(self.sim.sim_time, 6),
                  "real_time_factor": round(self._rtf, 4), "fps": round(self._fps, 2),
                  "dropped_s": round(self._dropped_s, 4), "paused": int(self.paused), "idle": int(self.sim.idle),
                  "active_fraction": round(self.sim.active_fraction(), 4), "emitted": self.runner.emitted}
        return DiagnosticStatus(level=DiagnosticStatus.OK, name="pixelsand", message="running",
                                hardware_id=self.sim.backend_name,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def destroy_node(self) -> None:
        self.sim.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``pixelsand_node`` (``ros2 run pixelsand_ros pixelsand_node``).

    SIGINT and SIGTERM end the spin loop between callbacks, so shutdown never
    races a callback that is still using the context.
    """
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    status = 0
    try:
        node = PixelSandNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    except StartupError as exc:
        print(f"pixelsand_node: error: {exc}", file=sys.stderr)
        status = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
