"""The ROS 2 node ``pixelsand``: parameters, topics and services mapped onto a
:class:`~pixelsand_ros.simulation.Simulation`. The only module that imports rclpy.

No callback can raise: every input is validated where it arrives (for the
value it makes together with the state, e.g. gravity plus ~/force), and a
refusal is logged (throttled per reason) and counted. Work per callback is
bounded in wall time, large images are decoded off the executor thread, and
the executor spins on a thread of its own so that SIGINT/SIGTERM end the
process within a second whatever it is doing.
"""

from __future__ import annotations

import array
import math
import os
import re
import signal
import sys
import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from typing import Any, Callable

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Point, PointStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterNotDeclaredException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import CompressedImage, Image
from std_srvs.srv import SetBool, Trigger

from . import config as C
from .display import SpeedLines
from .gl_context import GLUnavailableError
from .image_codec import (OUTPUT_ENCODINGS, check_image_fields, decode_image, encode_frame, encode_png,
                          parse_image_cdr)
from .images import BUILTINS, image_file_size, resolve_image
from .parameters import PARAMS, Param, coerce, defaults, same_value
from .resources import share_dir
from .scenes import SceneRunner, load_scene
from .simulation import STRENGTH_LIMIT, SimConfig, Simulation

#: images decoded from files or messages: at most this many pixels (checked
#: before decoding, so decompression bombs are refused cheaply)
IMAGE_MAX_PIXELS = 8192 * 8192
#: explosions kept between two frames; a flood beyond this drops the oldest (counted)
MAX_QUEUED_EXPLOSIONS = 64
#: history of the explosion subscription: a burst of this many is received in full
EXPLOSION_HISTORY = 2000
#: requests a service keeps queued: bursts of this many calls are all answered
SERVICE_HISTORY = 500
#: explosion centres are accepted up to one canvas size outside the canvas
OFF_CANVAS_MARGIN = 1.0
#: the same kind of refusal is logged at most once per this many seconds
WARN_THROTTLE_S = 2.0
#: a tick steps for at most this share of a frame period, and never longer than TICK_BUDGET_MAX_S
TICK_BUDGET_SHARE = 0.8
TICK_BUDGET_MAX_S = 0.5
#: after SIGINT/SIGTERM, wait this long for a step in progress before leaving without it
SHUTDOWN_GRACE_S = 0.8
#: ~/debug/<name> topics: the map as (bytes, encoding)
DEBUG_MAPS = {
    "move": lambda sim: (np.ascontiguousarray(sim.read_move(), "<f4").tobytes(), "32FC2"),
    "intent": lambda sim: (sim.read_intent().tobytes(), "mono8"),
    "delete": lambda sim: (sim.read_delete().tobytes(), "mono8"),
}
STATS_PERIOD_S = 0.5
DIAGNOSTICS_PERIOD_S = 1.0
#: /diagnostics says WARN below this real-time factor
SLOW_REAL_TIME_FACTOR = 0.9
#: while nothing can change, the last frames are published again this often (for late subscribers)
IDLE_REPUBLISH_S = 1.0

_ROS_TYPES = {"double": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
              "string": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
              "double[]": ParameterType.PARAMETER_DOUBLE_ARRAY, "string[]": ParameterType.PARAMETER_STRING_ARRAY}


def descriptor(param: Param) -> ParameterDescriptor:
    """The ROS descriptor of a parameter-table row (ranges, accepted values, read-only)."""
    unit = f" ({param.unit})" if param.unit else ""
    d = ParameterDescriptor(name=param.name, type=_ROS_TYPES[param.type], description=param.description + unit,
                            read_only=not param.live, additional_constraints=param.constraints())
    if param.bounds is not None and param.type == "double":
        d.floating_point_range = [FloatingPointRange(from_value=float(param.bounds[0]),
                                                     to_value=float(param.bounds[1]), step=0.0)]
    elif param.bounds is not None and param.type == "int":
        d.integer_range = [IntegerRange(from_value=int(param.bounds[0]), to_value=int(param.bounds[1]), step=1)]
    return d


class StartupError(RuntimeError):
    """The node cannot start: one line says why."""


class RefusalLog:
    """Warnings about refused input, throttled per kind of reason (reasons that
    differ only in their numbers are one kind), so a second, different reason
    is always logged."""

    def __init__(self, logger, period: float = WARN_THROTTLE_S) -> None:
        self._logger = logger
        self._period = period
        self._last: dict[tuple[str, str], float] = {}

    def warn(self, what: str, reason: str) -> None:
        key = (what, re.sub(r"[-+]?\d[\d.e+-]*", "#", reason))
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self._period:
            self._last[key] = now
            self._logger.warn(f"refused {what}: {reason}")


class Loader:
    """Decodes and fits images on a worker thread, so the executor keeps
    ticking; the newest request replaces one still waiting or decoding."""

    def __init__(self, counters: dict[str, int]) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pixelsand-load")
        self._job: tuple[str, Future] | None = None
        self._counters = counters

    def submit(self, tag: str, work: Callable[[], np.ndarray]) -> None:
        if self._job is not None:   # replaced before it was applied: its work is cancelled or discarded
            self._job[1].cancel()
            self._counters["images_replaced"] += 1
        self._job = (tag, self._pool.submit(work))

    def take(self) -> tuple[str, np.ndarray | None, str] | None:
        """(tag, image, "") of a finished job, (tag, None, reason) of a failed one, or None."""
        if self._job is None or not self._job[1].done():
            return None
        (tag, job), self._job = self._job, None
        try:
            return tag, job.result(), ""
        except ValueError as exc:
            return tag, None, str(exc)

    @property
    def busy(self) -> bool:
        return self._job is not None

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class CompressedPublisher:
    """``~/image/compressed``: PNG encoding on a thread of its own, the newest
    frame replacing one still waiting, so a slow encode never stalls a tick."""

    def __init__(self, publisher, counters: dict[str, int]) -> None:
        self._pub = publisher
        self._counters = counters
        self._pending: tuple | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="pixelsand-png", daemon=True)
        self._thread.start()

    def submit(self, shown: np.ndarray, encoding: str, header) -> None:
        with self._wake:
            if self._pending is not None:
                self._counters["compressed_skipped"] += 1
            self._pending = (shown, encoding, header)
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._pending is not None or self._closed)
                if self._closed:
                    return
                (shown, encoding, header), self._pending = self._pending, None
            data, fmt = encode_png(shown, encoding)
            self._pub.publish(CompressedImage(header=header, format=fmt, data=data))
            self._counters["compressed_frames"] += 1
            self._counters["compressed_bytes"] += len(data)

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(timeout=1.0)


def _guarded(callback: Callable) -> Callable:
    """A callback that logs and counts an unexpected error instead of ending the node."""
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as exc:  # noqa: BLE001 - the last line of defence; validation comes first
            self.counters["errors"] += 1
            self.refusals.warn(f"{callback.__name__} (internal error)", f"{type(exc).__name__}: {exc}")
            return args[-1] if len(args) == 2 else None   # a service's response, as it stands
    run.__name__ = callback.__name__
    return run


class PixelSandNode(Node):
    """Steps the simulation on a timer and publishes what is subscribed."""

    def __init__(self) -> None:
        super().__init__("pixelsand")
        self.counters = {name: 0 for name in (
            "frames", "idle_frames", "readback_image", "readback_speed", "readback_speed_color", "readback_debug",
            "refused", "errors", "explosions_received", "explosions_applied", "explosions_dropped", "clicks",
            "ticks_cut", "compressed_frames", "compressed_skipped", "compressed_bytes", "images_loaded",
            "images_replaced", "ticks_while_loading")}
        self.refusals = RefusalLog(self.get_logger())
        self._force = (0.0, 0.0)   # ~/force, added to gravity
        self._declare_parameters()
        self.sim = self._make_simulation()
        self._image_spec = self.p("image")           # what the canvas was last loaded from
        self._initial = self._decode_image_param(self._image_spec)
        self.sim.load_image(self._initial)
        self.runner = SceneRunner(self.scene, self.sim)
        self.loader = Loader(self.counters)
        self.paused = False
        self._explosions: deque[tuple[float, float, float, float]] = deque()
        self._messages: dict[tuple[str, str], Image] = {}   # reused: publish copies them out
        self._current: set[tuple[str, str]] = set()   # messages that hold the state as it is now
        self._last_publish = 0.0
        self._lines = SpeedLines(self.p("speed_lines"))
        self._make_interfaces()
        self._last_tick = self.get_clock().now()
        self._window = (time.perf_counter(), self.sim.sim_time, 0, 0.0)
        self._rtf, self._fps, self._dropped_s, self._dropping = 0.0, 0.0, 0.0, False
        self._last_stats = self._last_diagnostics = 0.0
        self._last_status = time.perf_counter()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"pixelsand: {self.sim.width}x{self.sim.height} {self.sim.config.precision} on "
            f"{self.backend_label()} ({self.sim.backend_reason}), {self.sim.particle_count()} particles, "
            f"{self.p('rate'):g} Hz; shaders from {share_dir()}")

    def backend_label(self) -> str:
        """The backend as the log shows it: its name, and its threads where it has several."""
        threads = self.sim.threads
        return f"{self.sim.backend_name} ({threads} threads)" if threads > 1 else self.sim.backend_name

    # -- parameters ------------------------------------------------------------
    def p(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _declare_parameters(self) -> None:
        # `-p rate:=30` arrives as an integer; take it as the double it means
        for name, override in list(self._parameter_overrides.items()):
            value = coerce(name, override.value)
            if value is not override.value:
                self._parameter_overrides[name] = Parameter(name, value=value)
        self.declare_parameter("scene", "default", descriptor(PARAMS["scene"]))
        try:
            self.scene = load_scene(self.p("scene"))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        for name, value in defaults(self.scene).items():
            if name == "scene":
                continue
            try:
                self.declare_parameter(name, value, descriptor(PARAMS[name]))
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                raise StartupError(f"parameter {name}: {exc}") from None
        for name in PARAMS:   # values given at start-up pass the same checks as live ones
            try:
                self._check(name, self.p(name))
            except ValueError as exc:
                raise StartupError(f"parameter {name}: {exc}") from None

    def _check(self, name: str, value: Any) -> None:
        """ValueError unless ``value`` can be applied to ``name`` now."""
        PARAMS[name].validate(value)
        if name == "gravity":
            self._check_gravity(value, self._force)
        elif name == "image" and not value.startswith("builtin:"):
            image_file_size(value, IMAGE_MAX_PIXELS)     # the header only: decoding comes later
        elif name == "image" and value[len("builtin:"):] not in BUILTINS:
            raise ValueError(f"unknown built-in image {value!r}; known: builtin:{', builtin:'.join(BUILTINS)}")

    @staticmethod
    def _check_gravity(gravity, force) -> None:
        total = (gravity[0] + force[0], gravity[1] + force[1])
        limit = C.GRAVITY_LIMIT
        if not all(abs(v) <= limit for v in total):
            raise ValueError(f"gravity ({C.show_number(float(gravity[0]))}, {C.show_number(float(gravity[1]))}) plus "
                             f"~/force ({C.show_number(float(force[0]))}, {C.show_number(float(force[1]))}) is "
                             f"({C.show_number(float(total[0]))}, {C.show_number(float(total[1]))}); each component "
                             f"must stay within ±{C.show_number(limit)} px/s²")

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """Every parameter request comes through here (the parameter services
        call it): integers become doubles where a double is meant, a value equal
        to the current one changes nothing (so `ros2 param load` of the shipped
        file works, read-only entries included), and any refusal — rclpy's type,
        range and read-only checks as well as ours — is logged and counted."""
        try:
            wanted = [self._as_declared(p) for p in parameter_list]
            changed = [p for p in wanted if not (self.has_parameter(p.name)
                                                 and same_value(self.get_parameter(p.name).value, p.value))]
            if not changed:
                return SetParametersResult(successful=True)
            result = super().set_parameters_atomically(changed)
        except ParameterNotDeclaredException:
            unknown = ", ".join(p.name for p in parameter_list if not self.has_parameter(p.name))
            result = SetParametersResult(successful=False, reason=f"no such parameter: {unknown}; this node has "
                                                                  f"{', '.join(PARAMS)} (and use_sim_time)")
            changed = parameter_list
        except Exception as exc:  # noqa: BLE001 - a parameter request always gets an answer
            self.counters["errors"] += 1
            changed = parameter_list
            result = SetParametersResult(successful=False, reason=f"internal error: {type(exc).__name__}: {exc}")
        if not result.successful:
            self._refuse("parameter " + ", ".join(p.name for p in changed), result.reason)
        return result

    @staticmethod
    def _as_declared(param: Parameter) -> Parameter:
        """An integer (array) sent for a double (array) parameter, as that double (array)."""
        value = coerce(param.name, param.value)
        if value is param.value:
            return param
        kind = Parameter.Type.DOUBLE if isinstance(value, float) else Parameter.Type.DOUBLE_ARRAY
        return Parameter(param.name, kind, value)

    def _make_simulation(self) -> Simulation:
        try:
            cfg = SimConfig(width=self.p("width"), height=self.p("height"), max_speed=self.p("max_speed"),
                            precision=self.p("precision"), gravity=tuple(self.p("gravity")),
                            transfer_ratio=self.p("transfer_ratio"), seed=self.p("seed"),
                            borders=tuple(self.p("borders")), bounce=self.p("bounce"),
                            backend=self.p("backend"), threads=self.p("threads"), sliding=self.p("sliding"),
                            resting=self.p("resting"), forces=self.scene.config.forces)
            self.scene = replace(self.scene, config=cfg, image=self.p("image"))
            return Simulation(cfg)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        except GLUnavailableError as exc:
            raise StartupError(str(exc)) from None

    def _decode_image_param(self, spec: str) -> np.ndarray:
        """The image a parameter names, fitted to the canvas (slow for big files: off the executor)."""
        return resolve_image(spec, self.sim.width, self.sim.height, self.sim.config.seed, IMAGE_MAX_PIXELS)

    def _validate_parameters(self, params: list) -> SetParametersResult:
        for param in params:
            if param.name not in PARAMS:
                continue
            try:
                self._check(param.name, param.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{param.name}: {exc}")
        return SetParametersResult(successful=True)

    @_guarded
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
            elif name == "image" and value != self._image_spec:
                self.loader.submit(f"image:{value}", lambda spec=value: self._decode_image_param(spec))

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
        self.pub_compressed = self.create_publisher(CompressedImage, "~/image/compressed", qos)
        self.compressed = CompressedPublisher(self.pub_compressed, self.counters)
        self.pub_speed = self.create_publisher(Image, "~/speed", qos)
        self.pub_speed_color = self.create_publisher(Image, "~/speed_color", qos)
        self.pub_stats = self.create_publisher(DiagnosticStatus, "~/stats", 10)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_debug = {name: self.create_publisher(Image, f"~/debug/{name}", qos) for name in DEBUG_MAPS}
        self.create_subscription(PointStamped, "~/explosion", self._on_explosion,
                                 QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=EXPLOSION_HISTORY))
        self.create_subscription(Point, "~/image_mouse_left", self._on_click, 10)
        self.create_subscription(AccelStamped, "~/force", self._on_force, 10)
        # serialized: parsed and decoded off the executor (image_codec.parse_image_cdr says why)
        self.create_subscription(Image, "~/reset_image", self._on_reset_image, 2, raw=True)
        services = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SERVICE_HISTORY)
        self.create_service(Trigger, "~/reset", self._on_reset, qos_profile=services)
        self.create_service(SetBool, "~/pause", self._on_pause, qos_profile=services)
        self.create_service(Trigger, "~/step", self._on_step, qos_profile=services)
        self.timer = None
        self._make_timer()

    def _make_timer(self) -> None:
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.p("rate"), self._on_tick)

    def _refuse(self, what: str, reason: str) -> None:
        self.counters["refused"] += 1
        self.refusals.warn(what, reason)

    def _queue_explosion(self, what: str, x: float, y: float, strength: float) -> None:
        """Queue an explosion at (x, y) px, or refuse it saying why."""
        if not all(math.isfinite(v) for v in (x, y, strength)):
            return self._refuse(what, f"non-finite point ({x}, {y}, {strength})")
        w, h = self.sim.width, self.sim.height
        mx, my = OFF_CANVAS_MARGIN * w, OFF_CANVAS_MARGIN * h
        if not (-mx <= x <= w + mx and -my <= y <= h + my):
            return self._refuse(what, f"centre ({C.show_number(x)}, {C.show_number(y)}) is far off the {w}x{h} "
                                      f"canvas; accepted: x in [{C.show_number(-mx)}, {C.show_number(w + mx)}], "
                                      f"y in [{C.show_number(-my)}, {C.show_number(h + my)}]")
        if strength > STRENGTH_LIMIT:
            return self._refuse(what, f"strength {C.show_number(strength)} px/s above "
                                      f"{C.show_number(STRENGTH_LIMIT)}")
        self.counters["explosions_received"] += 1
        if len(self._explosions) == MAX_QUEUED_EXPLOSIONS:
            self._explosions.popleft()
            self.counters["explosions_dropped"] += 1
        self._explosions.append((x, y, strength, self.p("explosion_radius")))

    @_guarded
    def _on_explosion(self, msg: PointStamped) -> None:
        x, y, z = msg.point.x, msg.point.y, msg.point.z
        if not math.isfinite(z):
            return self._refuse("explosion", f"non-finite strength z = {z}")
        self._queue_explosion("explosion", x, y, z if z > 0 else self.p("explosion_strength"))

    @_guarded
    def _on_click(self, msg: Point) -> None:
        """rqt_image_view's click on ~/image (pixel indices): an explosion at that pixel's centre."""
        self.counters["clicks"] += 1
        self._queue_explosion("click", msg.x + 0.5, msg.y + 0.5, self.p("explosion_strength"))

    @_guarded
    def _on_force(self, msg: AccelStamped) -> None:
        ax, ay = msg.accel.linear.x, msg.accel.linear.y
        try:
            force = C.check_vector("force", (ax, ay), C.GRAVITY_LIMIT)
            self._check_gravity(self.p("gravity"), force)
        except ValueError as exc:
            return self._refuse("force", str(exc))
        self._force = force
        self._update_gravity()

    @_guarded
    def _on_reset_image(self, raw: bytes) -> None:
        try:   # the cheap checks here, so a bad message is refused at once
            encoding, width, height, step, data = parse_image_cdr(raw)
            check_image_fields(encoding, width, height, step, len(data), IMAGE_MAX_PIXELS)
        except ValueError as exc:
            return self._refuse("reset_image", str(exc))
        w, h = self.sim.width, self.sim.height
        args = (encoding, width, height, step, data, IMAGE_MAX_PIXELS, (w, h))
        self.loader.submit("reset_image", lambda: decode_image(*args))

    def _apply_loaded(self) -> None:
        """Reset to an image the loader has finished (on the tick after it is ready)."""
        done = self.loader.take()
        if done is None:
            return
        tag, image, reason = done
        if image is None:
            self._refuse(tag, reason)
            if tag.startswith("image:"):   # the parameter names an image that would not decode: put it back
                self.set_parameters([Parameter("image", value=self._image_spec)])
            return
        self.counters["images_loaded"] += 1
        if tag.startswith("image:"):
            self._image_spec, self._initial = tag[len("image:"):], image
        self._load(image)

    def _reset(self) -> None:
        self._load(self._initial)

    def _load(self, rgba: np.ndarray) -> None:
        """Start again from an image: queued explosions, trails and the scene's timeline go too."""
        self.sim.load_image(rgba)
        self.counters["explosions_dropped"] += len(self._explosions)
        self._explosions.clear()
        self._lines.reset()
        self.runner.restart()
        self._publish()

    @_guarded
    def _on_reset(self, _req, resp):
        self._reset()
        resp.success, resp.message = True, "canvas reset to the initial image"
        return resp

    @_guarded
    def _on_pause(self, req, resp):
        self.paused = bool(req.data)
        self._last_tick = self.get_clock().now()
        resp.success, resp.message = True, "paused" if self.paused else "running"
        return resp

    @_guarded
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
            self.counters["explosions_applied"] += 1
        budget = min(TICK_BUDGET_SHARE / self.p("rate"), TICK_BUDGET_MAX_S)
        result = self.runner.advance(seconds, self.p("time_scale"), self.p("max_substeps_per_frame"),
                                     deadline=time.perf_counter() + budget)
        self._dropped_s += result.dropped_s
        self.counters["ticks_cut"] += int(result.cut)
        return result.steps

    @_guarded
    def _on_tick(self) -> None:
        now = self.get_clock().now()
        elapsed = (now - self._last_tick).nanoseconds * 1e-9
        self._last_tick = now
        self.counters["ticks_while_loading"] += int(self.loader.busy)
        self._apply_loaded()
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
        shown = None   # the canvas as shown (speed lines applied), read once for every topic that needs it
        if self.pub_compressed.get_subscription_count() > 0:
            shown = self._shown()
            header = Image().header
            header.stamp, header.frame_id = stamp, self.p("frame_id")
            self.compressed.submit(shown, encoding, header)
        for name, pub, enc in (("image", self.pub_image, encoding), ("speed", self.pub_speed, "32FC2"),
                               ("speed_color", self.pub_speed_color, "rgba8")):
            if pub.get_subscription_count() == 0:
                continue
            pub.publish(self._message(name, enc, stamp, shown))
        for name, pub in self.pub_debug.items():
            if pub.get_subscription_count() > 0:
                self.counters["readback_debug"] += 1
                pub.publish(self._debug_message(name, stamp))

    def _shown(self) -> np.ndarray:
        self.counters["readback_image"] += 1
        return self._lines.apply(self.sim.read_image())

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

    def _message(self, name: str, encoding: str, stamp, shown: np.ndarray | None) -> Image:
        """The Image for one map. rgba8, 32FC2 and speed colours are read
        straight from GL into the message's own data array (one copy); other
        image encodings, and frames already read for another topic, are
        converted on the CPU."""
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
        if name == "image" and (shown is not None or encoding != "rgba8" or self._lines.fade > 0):
            data, _ = encode_frame(self._shown() if shown is None else shown, encoding)
            msg.data = array.array("B", data)
        else:
            self.counters[f"readback_{name}"] += 1
            self.sim.read_into(name, msg.data)
        return msg

    def _report(self) -> None:
        """Stats on ~/stats twice a second, /diagnostics once a second, a status
        log line every status_period."""
        wall = time.perf_counter()
        t0, sim0, ticks0, dropped0 = self._window
        ticks = self.counters["frames"] + self.counters["idle_frames"]   # the frame loop's rate, idle or not
        if wall - t0 >= 1.0:
            self._rtf = (self.sim.sim_time - sim0) / (wall - t0)
            self._fps = (ticks - ticks0) / (wall - t0)
            self._dropping = self._dropped_s > dropped0
            self._window = (wall, self.sim.sim_time, ticks, self._dropped_s)
        values = None     # the figures, gathered once for whichever of the two goes out now
        if wall - self._last_stats >= STATS_PERIOD_S:
            self._last_stats = wall
            values = self._values()
            self.pub_stats.publish(self.stats_message(values))
        if wall - self._last_diagnostics >= DIAGNOSTICS_PERIOD_S and self.pub_diagnostics.get_subscription_count():
            self._last_diagnostics = wall
            array_msg = DiagnosticArray(status=[self.diagnostic_status(values or self._values())])
            array_msg.header.stamp = self.get_clock().now().to_msg()
            self.pub_diagnostics.publish(array_msg)
        period = self.p("status_period")
        if period > 0 and wall - self._last_status >= period:
            self._last_status = wall
            self.get_logger().info(
                f"{self._fps:5.1f} fps | real-time factor {self._rtf:4.2f} | {self.sim.particle_count()} particles"
                f" | {self.backend_label()}"
                f" | dropped {self._dropped_s:.2f} s | subscribers image={self.pub_image.get_subscription_count()}"
                f" speed={self.pub_speed.get_subscription_count()}"
                f" speed_color={self.pub_speed_color.get_subscription_count()}")

    def _values(self) -> dict[str, Any]:
        return {**self.counters, "threads": self.sim.threads, "steps": self.sim.steps,
                "sim_time": round(self.sim.sim_time, 6),
                "real_time_factor": round(self._rtf, 4), "fps": round(self._fps, 2),
                "dropped_s": round(self._dropped_s, 4), "paused": int(self.paused), "idle": int(self.sim.idle),
                "active_fraction": round(self.sim.active_fraction(), 4), "emitted": self.runner.emitted,
                "scene_explosions_dropped": self.runner.explosions_dropped,
                "explosions_queued": len(self._explosions), "loading": int(self.loader.busy)}

    def stats_message(self, values: dict[str, Any]) -> DiagnosticStatus:
        return DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                                message=f"running on {self.backend_label()}: {self.sim.backend_reason}",
                                hardware_id=self.sim.backend_name,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def diagnostic_status(self, values: dict[str, Any]) -> DiagnosticStatus:
        """The node's health for /diagnostics: WARN while paused, slower than
        real time or dropping time, with the key figures as values."""
        problems = []
        if self.paused:
            problems.append("paused")
        elif self._rtf < SLOW_REAL_TIME_FACTOR and self.p("time_scale") > 0:
            problems.append(f"real-time factor {self._rtf:.2f} < {SLOW_REAL_TIME_FACTOR}")
        if self._dropping:
            problems.append("dropping simulated time")
        level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
        values = {"backend": self.sim.backend_name, "backend_reason": self.sim.backend_reason,
                  "canvas": f"{self.sim.width}x{self.sim.height}", "particles": self.sim.particle_count(),
                  "rate": self.p("rate"), **values}
        return DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                                message="; ".join(problems) if problems else "running",
                                hardware_id=self.sim.backend_name,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def destroy_node(self) -> None:
        self.compressed.close()
        self.loader.close()
        self.sim.close()
        super().destroy_node()


def _serve(stop: threading.Event, outcome: dict) -> None:
    """Make the node and spin it until ``stop``; its GL context lives on this thread."""
    node = None
    try:
        node = PixelSandNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except (ExternalShutdownException, KeyboardInterrupt):
                raise
            except Exception as exc:  # noqa: BLE001 - raised by rclpy's own callbacks (parameter services)
                node.counters["errors"] += 1
                node.get_logger().error(f"a callback failed; the node goes on: {type(exc).__name__}: {exc}",
                                        throttle_duration_sec=WARN_THROTTLE_S)
    except ExternalShutdownException:
        pass
    except StartupError as exc:
        print(f"pixelsand_node: error: {exc}", file=sys.stderr)
        outcome["status"] = 1
    finally:
        if node is not None:
            node.destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``pixelsand_node`` (``ros2 run pixelsand_ros pixelsand_node``).

    The executor spins on a thread of its own; SIGINT and SIGTERM end its loop
    between callbacks, so shutdown never races a callback still using the
    context. One that is still running after SHUTDOWN_GRACE_S (a single step
    of a huge canvas) is not waited for.
    """
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    outcome = {"status": 0}
    spinner = threading.Thread(target=_serve, args=(stop, outcome), name="pixelsand-spin", daemon=True)
    spinner.start()
    while spinner.is_alive() and not stop.wait(0.1):
        pass
    spinner.join(timeout=SHUTDOWN_GRACE_S)
    if spinner.is_alive():
        print("pixelsand_node: a step was still running at shutdown; exiting without waiting for it",
              file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(outcome["status"])
    rclpy.try_shutdown()
    return outcome["status"]


if __name__ == "__main__":
    sys.exit(main())
