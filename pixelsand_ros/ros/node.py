"""The ROS 2 node ``pixelsand``: parameters, topics and services mapped onto a
:class:`~pixelsand_ros.simulation.Simulation`. The ROS layer (this package)
is the only one that imports rclpy.

The node is a few parts, each of its own module: the frame loop
(:mod:`.frames`, ROS-free), the inputs (:mod:`.inputs`), the publishing of
frames (:mod:`.publishing`) and the reporting (:mod:`.reporting`); this
module declares and applies the parameters and ticks the parts in turn.

No callback can raise: every input is validated where it arrives, and a
refusal is logged (throttled per reason) and counted. Work per callback is
bounded in wall time, ~/reset_image images are decoded off the executor thread
(an ``image`` parameter is decoded before its reply, so the reply is true), and
the executor spins on a thread of its own so that SIGINT/SIGTERM end the
process within a second whatever it is doing.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterNotDeclaredException, ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from ..compile_cache import CACHE
from ..config import Setting
from ..images import BUILTINS, image_file_size, resolve_image
from ..resources import share_dir
from .. import scene_elements
from ..handover import Preparation
from ..scenes import Scene, load_scene
from ..simulation import GLUnavailableError, SimConfig, Simulation
from ..validate import shown
from ..world import World
from .frames import FrameLoop
from .inputs import IMAGE_MAX_PIXELS, Inputs, check_gravity
from .losses import LOST
from .parameters import CONFIG_PARAMS, PARAMS, coerce, defaults, same_value
from .publishing import FramePublisher
from .refusals import WARN_THROTTLE_S, Refusals, guarded
from .reporting import Reporter
from .scene_switch import SceneSwitch
from .bodies_input import BodiesInput
from . import dds_profile
from .follow_input import Followers
from .world_topics import WallsInput, WorldPublisher

#: after SIGINT/SIGTERM, wait this long for a step in progress before leaving without it
SHUTDOWN_GRACE_S = 0.8
#: a clock that goes back more than this (ns) has jumped (a bag played again): stamps follow it
CLOCK_JUMP_NS = 1_000_000_000
#: while nothing can change, the last frames are published again this often (for late subscribers)
IDLE_REPUBLISH_S = 1.0
#: the parameters a scene gives (a scene switch sets them as a fresh start of the new scene would)
SCENE_GIVEN = (*CONFIG_PARAMS, "image")
COUNTERS = ("frames", "idle_frames", "readback_image", "readback_speed", "readback_speed_color", "readback_debug",
            "readback_cloud", "readback_map", "refused", "errors", "explosions_received", "explosions_applied", "explosions_dropped", "clicks",
            "ticks_cut", "compressed_frames", "compressed_skipped", "compressed_bytes", "images_loaded",
            "images_replaced", "ticks_while_loading", "imu_received", "walls_received", "walls_applied",
            "walls_replaced", "footprints_received", "footprints_replaced", "bodies_timed_out", "poses_received",
            "scene_changes", "forces_rebuilt", *LOST.values())
_ROS_TYPES = {"double": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
              "string": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
              "double[]": ParameterType.PARAMETER_DOUBLE_ARRAY, "string[]": ParameterType.PARAMETER_STRING_ARRAY,
              "int[]": ParameterType.PARAMETER_INTEGER_ARRAY}


def descriptor(param: Setting) -> ParameterDescriptor:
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


def backend_label(sim: Simulation) -> str:
    """The backend as the log shows it: its name, and its threads where it has several."""
    return f"{sim.backend_name} ({sim.threads} threads)" if sim.threads > 1 else sim.backend_name


class Figures:
    """What the reporter reads of the running node (reporting.Source)."""

    def __init__(self, loop: FrameLoop, frames: FramePublisher, counters: dict[str, int],
                 changing: Callable[[], dict[str, Any]]) -> None:
        self.loop, self.frames, self.counters, self.changing = loop, frames, counters, changing

    @property
    def sim(self) -> Simulation:
        return self.loop.sim

    @property
    def canvas(self) -> str:
        return f"{self.sim.width}x{self.sim.height}"

    @property
    def backend(self) -> str:
        return self.sim.backend_name

    @property
    def backend_reason(self) -> str:
        return self.sim.backend_reason

    @property
    def label(self) -> str:
        return backend_label(self.sim)

    @property
    def paused(self) -> bool:
        return self.loop.paused

    @property
    def sim_time(self) -> float:
        return self.sim.sim_time

    @property
    def dropped_s(self) -> float:
        return self.loop.dropped_s

    @property
    def ticks(self) -> int:
        return self.counters["frames"] + self.counters["idle_frames"]

    @property
    def lost(self) -> int:
        return sum(self.counters[name] for name in LOST.values())

    def figures(self) -> dict[str, Any]:
        gravity = self.sim.config.gravity
        return {**self.changing(), **self.counters, "threads": self.sim.threads,
                "compiling": int(self.sim.compiling),
                "gravity_x": gravity[0], "gravity_y": gravity[1], **self.loop.values()}

    def particles(self) -> int:
        return self.sim.particle_count()

    def subscribers(self) -> dict[str, int]:
        return self.frames.subscribers()


class PixelSandNode(Node):
    """Steps the simulation on a timer and publishes what is subscribed; ``dds`` says how DDS was
    configured (dds_profile.choose), for the start line."""

    def __init__(self, dds: str = "") -> None:
        try:
            super().__init__("pixelsand")
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:   # use_sim_time:=7
            raise StartupError(str(exc)) from None
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.refusals = Refusals(self.get_logger(), self.counters)
        self._world_key, self._world = None, None    # world(): the placement, made again when it changes
        self._decoded: tuple[str, np.ndarray] | None = None   # the image a parameter request checked, for its apply
        self._last_stamp = -CLOCK_JUMP_NS    # (ns) of the frames published last: _publish_at
        self._switch: SceneSwitch | None = None    # the scene being made ready to run next
        self._planned: SceneSwitch | None = None   # the one a parameter request checked, for its apply
        self._switching = False    # the node sets the scene's parameters itself: no callback checks them
        self._retuning: tuple[tuple, Preparation] | None = None    # forces waiting for a backend built for them
        self._declare_parameters()
        scene_image = self.scene.image
        self.sim = self._make_simulation()
        try:
            initial = self._decode_image_param(self.p("image"))
        except ValueError as exc:    # (named as the user gave it: the scene's key, or the parameter)
            where = (f"scene {self.p('scene')}: image" if self.p("image") == scene_image else "parameter image")
            raise StartupError(f"{where}: {exc}") from None
        self.sim.load_image(initial)
        self.sim.prepare()    # what the first steps would compile (or load) now, before the first frame
        reliability = (ReliabilityPolicy.BEST_EFFORT if self.p("reliability") == "best_effort"
                       else ReliabilityPolicy.RELIABLE)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.p("depth"), reliability=reliability)
        self.loop = FrameLoop(self.sim, self.scene, initial, self.p("image"), self.counters, self.p, self._now(),
                              on_load=self._loaded)
        self.frames = FramePublisher(self, self.loop, qos, self.counters, self.p)
        self.world_topics = WorldPublisher(self, self.loop, qos, self.counters, self.world) if self.world() else None
        self.inputs = Inputs(self, self.loop, self.refusals, self.p, self.publish, self.world)
        self.walls_input = WallsInput(self, self.loop, self.refusals, self.counters, self.world, self.p) \
            if self.world() else None
        self.bodies_input = BodiesInput(self, self.loop, self.refusals, self.counters, self.world, self.p) \
            if self.p("bodies") else None
        self.followers = Followers(self, self.loop, self.refusals, self.counters, self.world)
        self._show_walls()
        self.reporter = Reporter(self, Figures(self.loop, self.frames, self.counters, self._changing), self.p)
        self._backend_seen = self.sim.backend_name
        self.timer = None
        self._make_timer()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        notes = [dds] if dds else []
        if self.sim.compiling or self.sim.backend_name == "cpu":
            notes.append(CACHE.note)
        self.get_logger().info(
            f"pixelsand: {self.sim.width}x{self.sim.height} {self.sim.config.precision} on "
            f"{backend_label(self.sim)} ({self.sim.backend_reason}), {self.sim.particle_count()} particles, "
            f"{self.p('rate'):g} Hz; shaders from {share_dir()}" + "".join(f"; {note}" for note in notes))

    # -- the frame loop ----------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    @guarded
    def _on_tick(self) -> None:
        now = self.get_clock().now()
        if self._switch is not None and self._switch.ready():
            self._take_switch()
        if self._retuning is not None:
            self._take_retuned()
        self.inputs.before_tick()
        if self.walls_input is not None:
            self.walls_input.apply()
        if self.bodies_input is not None:
            self.bodies_input.apply()
        failed = self.loop.tick(now.nanoseconds * 1e-9)
        if self.sim.backend_name != self._backend_seen:    # the CPU step compiled: the state went over to it
            self._backend_seen = self.sim.backend_name
            self.get_logger().info(f"pixelsand: now on {backend_label(self.sim)} ({self.sim.backend_reason})")
        if failed is not None:
            tag, reason = failed
            self.refusals.refuse(tag, reason)
            if tag.startswith("image:"):   # walls that came since the reply leave its sand no room: put it back
                self.set_parameters([Parameter("image", value=self.loop.image_spec)])
        if self.sim.idle and self.frames.since_last() < IDLE_REPUBLISH_S:
            self.counters["idle_frames"] += 1   # nothing could change: no step ran, nothing to read
        else:
            self._publish_at(now)
        self.reporter.report()

    def publish(self) -> None:
        """Publish the canvas now."""
        self._publish_at(self.get_clock().now())

    def _publish_at(self, now: Time) -> None:
        """Publish on every output topic, stamped ``now`` or, where that is not after the last
        stamp (a load or reset published during a tick, stamped when it happened, comes before
        that tick's own frame), 1 ns after it: stamps increase on every topic. A clock that goes
        back further (a bag played again under use_sim_time) is followed."""
        self._show_walls()
        ns = now.nanoseconds
        if self._last_stamp - CLOCK_JUMP_NS < ns <= self._last_stamp:
            ns = self._last_stamp + 1
        self._last_stamp = ns
        stamp = Time(nanoseconds=ns, clock_type=now.clock_type).to_msg()
        self.frames.publish(stamp)
        if self.world_topics is not None:
            self.world_topics.publish(stamp)

    def world(self) -> World | None:
        """Where the canvas lies in ``world_frame`` (None: it is not placed)."""
        frame = self.p("world_frame")
        if not frame:
            return None
        key = (frame, self.p("resolution"), tuple(self.p("origin")), self.sim.width, self.sim.height)
        if self._world_key != key:
            self._world_key = key
            self._world = World(frame, *key[1:])
        return self._world

    def _show_walls(self) -> None:
        """Draw the walls and the bodies where they stand now on ~/image from the next frame (before a
        publish: walls set and bodies that moved to other pixels, came or went, those of ~/bodies and
        those the scene drives; nothing to do where none did)."""
        self.frames.follow_walls(self.p("wall_color"))

    def _loaded(self) -> None:
        self.frames.reset()
        self.publish()

    def _make_timer(self) -> None:
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.p("rate"), self._on_tick)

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
                self._declare(name, value)
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                raise StartupError(f"parameter {name}: {exc}") from None
            try:
                if value != []:
                    self.get_parameter(name)
            except ParameterUninitializedException:     # `gravity:=[]`: a value of no type
                raise StartupError(f"parameter {name}: an empty value is not accepted; "
                                   f"{PARAMS[name].constraints()}") from None
        for name in PARAMS:   # values given at start-up pass the same checks as live ones
            try:
                self._check(name, self.p(name), force=(0.0, 0.0))
            except ValueError as exc:
                raise StartupError(f"parameter {name}: {exc}") from None
        self.scene = self._declare_elements(self.scene)
        self._running_scene = self.p("scene")
        self._given = dict(self._parameter_overrides)    # the command line's values: a scene switch keeps them

    def _declare_elements(self, scene: Scene) -> Scene:
        """Declare a parameter for each setting of each of the scene's emitters and timed
        explosions (scene_elements.py); values given at start-up change the scene as a live set
        would: the scene with them."""
        elements = scene_elements.parameters(scene)
        self.elements = {name: setting for name, (setting, _) in elements.items()}
        self.settings = {**PARAMS, **self.elements}
        for name, (setting, value) in elements.items():
            if name in self._parameter_overrides:    # (`-p emitters.pour.rate:=600` is an integer)
                self._parameter_overrides[name] = self._as_declared(self._parameter_overrides[name])
            try:
                self.declare_parameter(name, value, descriptor(setting))
                if not same_value(self.p(name), value):
                    scene = scene_elements.with_parameter(scene, name, self.p(name))
            except (InvalidParameterValueException, InvalidParameterTypeException, ValueError) as exc:
                raise StartupError(f"parameter {exc}" if isinstance(exc, ValueError) else
                                   f"parameter {name}: {exc}") from None
        return scene

    def _declare(self, name: str, value: Any) -> None:
        """Declare a parameter at its default. An empty list says nothing of its items' type (rclpy
        would take it for bytes): such a parameter is declared by its type and, unless the command
        line gave it a value, then given the empty list of that type (a parameter with no value
        would fail every get_parameters request that names it, `ros2 param dump`'s included)."""
        if value == [] and PARAMS[name].type == "string[]":
            declared = self.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor(PARAMS[name]))
            if declared.type_ == Parameter.Type.NOT_SET:
                self._set_by_node([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
        else:
            self.declare_parameter(name, value, descriptor(PARAMS[name]))

    def _check(self, name: str, value: Any, force: tuple[float, float] | None = None) -> None:
        """ValueError unless ``value`` can be applied to ``name`` now; ``force``: the ~/force to
        check with (given at start-up, before any input has arrived)."""
        PARAMS[name].validate(value)
        if name == "gravity":
            check_gravity(value, self.inputs.force if force is None else force)
        elif name in ("imu_scale", "imu_axes") and force is None:   # with the latest ~/imu reading
            self.inputs.total_gravity(**{name[len("imu_"):]: value})
        elif name == "image" and not value.startswith("builtin:"):
            image_file_size(value, IMAGE_MAX_PIXELS)     # the header first: a bomb is refused undecoded
        elif name == "image" and value[len("builtin:"):] not in BUILTINS:
            raise ValueError(f"unknown built-in image {shown(value)}; known: builtin:{', builtin:'.join(BUILTINS)}")

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """Every parameter request comes through here (the parameter services
        call it): integers become doubles where a double is meant, a value equal
        to the current one changes nothing (so `ros2 param load` of the shipped
        file works, read-only entries included), and any refusal — rclpy's type,
        range and read-only checks as well as ours — is logged and counted."""
        try:
            wanted = [self._as_declared(p) for p in parameter_list]    # (rclpy calls this before _declare ends)
            changed = [p for p in wanted if not (self.has_parameter(p.name) and same_value(self.p(p.name), p.value))]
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
            self.refusals.refuse("parameter " + ", ".join(p.name for p in changed), result.reason)
        return result

    def _as_declared(self, param: Parameter) -> Parameter:
        """An integer (array) sent for a double (array) parameter, as that double (array)."""
        value = coerce(param.name, param.value, getattr(self, "settings", None))
        if value is param.value:
            return param
        kind = Parameter.Type.DOUBLE if isinstance(value, float) else Parameter.Type.DOUBLE_ARRAY
        return Parameter(param.name, kind, value)

    def _make_simulation(self) -> Simulation:
        try:
            self.scene = self._as_run(self.scene, {name: self.p(name) for name in SCENE_GIVEN})
            return Simulation(self.scene.config, background_compile=True)    # frames from the first tick
        except (ValueError, GLUnavailableError) as exc:
            raise StartupError(str(exc)) from None

    def _as_run(self, scene: Scene, values: dict[str, Any]) -> Scene:
        """The scene with the configuration and image these values of SCENE_GIVEN give it (ValueError
        for a configuration that cannot be)."""
        cfg = SimConfig(**{name: values[name] for name in CONFIG_PARAMS}, forces=scene.config.forces,
                        walls=scene.config.walls or bool(self.p("world_frame")) or bool(self.p("bodies")))
        return replace(scene, config=cfg, image=values["image"])

    def _decode_image_param(self, spec: str, cfg: SimConfig | None = None) -> np.ndarray:
        """The image a parameter names, fitted to the canvas (``cfg``'s, default the running one)."""
        cfg = self.sim.config if cfg is None else cfg
        return resolve_image(spec, cfg.width, cfg.height, cfg.seed, IMAGE_MAX_PIXELS)

    def _validate_parameters(self, params: list) -> SetParametersResult:
        if self._switching:    # (the node sets them itself, as a scene switch gives them)
            return SetParametersResult(successful=True)
        scene = self.loop.runner.scene
        names = {param.name for param in params}
        if "scene" in names and names & {*SCENE_GIVEN, *self.elements}:
            return SetParametersResult(successful=False, reason=(
                "scene: set it alone; it gives " + ", ".join(sorted(names & {*SCENE_GIVEN, *self.elements}))))
        for param in params:
            if param.name not in self.settings or param.name == "scene":
                continue
            try:
                if param.name in self.elements:    # (several in one request: each on the one before)
                    scene = self._next_scene = scene_elements.with_parameter(scene, param.name, param.value)
                    continue
                self._check(param.name, param.value)
                if param.name == "image" and param.value != self.loop.image_spec:
                    self._decoded = (param.value, self._decoded_for_load(param.value))
            except ValueError as exc:    # (an element's reason names it already)
                return SetParametersResult(successful=False, reason=str(exc) if param.name in self.elements
                                           else f"{param.name}: {exc}")
        forces = scene.config.forces
        pending = None if self._retuning is None else self._retuning[0]
        self._next_builds_anew = bool(names & self.elements.keys()) and forces not in (self.sim.config.forces, pending) \
            and self.sim.builds_anew(forces)
        if self._next_builds_anew:    # (a second backend of this canvas, for a moment)
            try:
                Preparation.check_room(replace(self.sim.config, forces=forces))
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"forces: {exc}")
        for param in params:    # (last: it starts work, which nothing after it may refuse)
            if param.name == "scene":
                try:
                    self._planned = None if param.value == self._running_scene else self._plan_switch(param.value)
                except ValueError as exc:    # (the reason a start gives)
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _decoded_for_load(self, spec: str) -> np.ndarray:
        """The image ``spec`` names, decoded and checked against the canvas now, before the reply:
        a request that sets it succeeds only if the image can be loaded (the frames wait for the
        decode: about 0.1 s for a full-HD PNG on these machines)."""
        image = self._decode_image_param(spec)
        self.sim.check_load(image)
        return image

    @guarded
    def _apply_parameters(self, params: list) -> None:
        if self._switching:
            return
        for param in params:
            name, value = param.name, param.value
            if name == "scene":
                self._start_switch()
            elif name in ("gravity", "imu_scale", "imu_axes"):
                self.inputs.update_gravity()
            elif name in CONFIG_PARAMS:    # (live ones only: the rest are read-only)
                self.sim.configure(**{name: value})
            elif name == "rate":
                self._make_timer()
            elif name == "speed_lines":
                self.frames.set_speed_lines(value)
            elif name == "wall_color":
                self._show_walls()
            elif name in ("wall_threshold", "resolution", "origin") and self.walls_input is not None:
                self.walls_input.resample()
            elif name in self.elements:    # (the scene with the request's changes: _validate_parameters)
                self.loop.runner.scene = self._next_scene
                self.followers.update()
                self._retune_forces(self._next_scene.config.forces, self._next_builds_anew)
            elif name == "image" and value != self.loop.image_spec:    # (decoded by _validate_parameters)
                spec, image = self._decoded
                self.loop.loader.submit(f"image:{spec}", lambda image=image: image)

    def _retune_forces(self, forces: tuple, builds_anew: bool) -> None:
        """Give the simulation the scene's forces as they are set now: at once where its backend
        runs them as built, else (``builds_anew``, as the request's check found) once a backend
        built for them is ready (compiled in the background where need be; the old forces act
        until then)."""
        if self._retuning is not None and self._retuning[0] == forces:    # (on its way: another element was set)
            return
        self._drop_retuning()
        if forces == self.sim.config.forces:
            return
        if not builds_anew:
            self.sim.set_forces(forces)
        else:
            self._retuning = (forces, Preparation(replace(self.sim.config, forces=forces)))
            self.get_logger().info("pixelsand: the forces set need a backend built anew: the ones before act until "
                                   "it is ready")

    def _drop_retuning(self) -> None:
        """Give up forces waiting for their backend (its compile is stopped)."""
        if self._retuning is not None:
            self._retuning[1].cancel()
            self._retuning = None

    def _take_retuned(self) -> None:
        """Between two ticks: the forces waiting for their backend go over to it once it is ready."""
        forces, prepared = self._retuning
        if prepared.done():
            self._retuning = None
            self.sim.set_forces(forces, prepared)
            self.counters["forces_rebuilt"] += 1

    # -- scene switches ----------------------------------------------------------------
    def _changing(self) -> dict[str, Any]:
        """For ~/stats: the scene that runs, the one being made ready to run next (or ""), and
        whether forces wait for a backend built for them."""
        return {"scene": self._running_scene, "scene_next": "" if self._switch is None else self._switch.name,
                "forces_pending": int(self._retuning is not None)}

    def _plan_switch(self, name: str) -> SceneSwitch:
        """A switch to scene ``name`` as a fresh start of it with this node's command line would run
        it, checked (ValueError with the reason a start gives), and made on a thread: what takes
        long (decoding its image, making its backend) is off the executor, so frames go on; what
        fails there is refused when it would be taken (_take_switch)."""
        scene = load_scene(name)
        values = {n: v for n, v in defaults(scene).items() if n in SCENE_GIVEN}
        values.update({n: given.value for n, given in self._given.items() if n in values})
        for n, value in values.items():
            try:
                self._check(n, value)
            except ValueError as exc:
                raise ValueError(f"scene {name}: parameter {n}: {exc}") from None
        for n in scene_elements.parameters(scene).keys() & self._given.keys():
            scene = scene_elements.with_parameter(scene, n, self._as_declared(self._given[n]).value)
        scene = self._as_run(scene, values)
        return SceneSwitch(name, scene, values, lambda: self._decode_image_param(values["image"], scene.config))

    def _start_switch(self) -> None:
        """After a `scene` request: make its scene ready while this one runs (or give up the one
        being made ready, where the request named the scene that runs)."""
        if self._switch is not None:
            self._switch.cancel()
        self._switch, self._planned = self._planned, None
        if self._switch is not None:
            self.get_logger().info(f"pixelsand: switching to scene {self._switch.name}: the scene that runs goes on "
                                   "until it is ready (its image decoded, its CPU step compiled or loaded)")

    def _take_switch(self) -> None:
        """Between two ticks: go on with the scene made ready, on its own simulation; the walls of
        ~/walls and the bodies stand on it as they stood on the old one."""
        switch, self._switch = self._switch, None
        self._drop_retuning()    # (forces of the old scene)
        try:
            sim = switch.simulation()
        except (ValueError, GLUnavailableError) as exc:
            self._set_by_node([Parameter("scene", value=self._running_scene)])
            return self.refusals.refuse("scene", f"scene {switch.name}: {exc}")
        old, self.sim, self.scene, self._running_scene = self.sim, sim, switch.scene, switch.name
        self.loop.switch(sim, switch.scene, switch.initial, switch.values["image"])
        self._set_by_node([Parameter(n, Parameter.Type(_ROS_TYPES[PARAMS[n].type]), v)
                           for n, v in switch.values.items() if not same_value(self.p(n), v)], elements=True)
        for name, footprint in old.bodies.items():
            try:
                sim.set_body(name, footprint)
            except ValueError as exc:    # (no room for the sand it stands on)
                self.refusals.refuse(f"bodies/{name}", str(exc))
        old.close()
        self.frames.switched()
        if self.walls_input is not None:
            self.walls_input.place_now()
        self.followers.update()
        self.inputs.update_gravity()
        self._show_walls()
        self.counters["scene_changes"] += 1
        self.get_logger().info(f"pixelsand: now running scene {switch.name} ({switch.seconds:.1f} s after the "
                               f"request): {sim.width}x{sim.height} on {backend_label(sim)} ({sim.backend_reason})")

    def _set_by_node(self, params: list[Parameter], elements: bool = False) -> None:
        """Set parameters (read-only ones too) as the running scene has them, announced on
        /parameter_events as any change is; with ``elements``, the old scene's element parameters
        go and the new one's are declared. rclpy's public setters refuse read-only parameters, so
        this goes through the one declare_parameters uses (descriptors given: no read-only check)."""
        self._switching = True
        try:
            if params:
                self._set_parameters_atomically_common(params, {p.name: self.describe_parameter(p.name)
                                                                for p in params})
            if elements:
                for name in self.elements:
                    self.undeclare_parameter(name)
                self._declare_elements(self.scene)
        finally:
            self._switching = False

    def destroy_node(self) -> None:
        for switch in (self._switch, self._planned):
            if switch is not None:
                switch.cancel()
        self._drop_retuning()
        for part in ("frames", "loop", "walls_input"):
            if getattr(self, part, None) is not None:
                getattr(self, part).close()
        if hasattr(self, "sim"):
            self.sim.close()
        super().destroy_node()


def _serve(stop: threading.Event, outcome: dict, dds: str) -> None:
    """Make the node and spin it until ``stop``; its GL context lives on this thread."""
    node = None
    try:
        node = PixelSandNode(dds)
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
    except Exception as exc:  # noqa: BLE001 - whatever stops the start: one line, and a failed status
        where = "cannot start" if node is None else "stopped"
        print(f"pixelsand_node: error: {where}: {type(exc).__name__}: {exc}", file=sys.stderr)
        outcome["status"] = 1
    finally:
        if node is not None:
            node.destroy_node()


class _stderr_kept:
    """Holds what is written to file descriptor 2 (C code included) until the block ends, then
    writes it out, unless :meth:`drop` was called."""

    def __enter__(self) -> "_stderr_kept":
        sys.stderr.flush()
        self._held, self._saved, self._write = tempfile.TemporaryFile(), os.dup(2), True
        os.dup2(self._held.fileno(), 2)
        return self

    def drop(self) -> None:
        self._write = False

    def __exit__(self, *exc) -> None:
        sys.stderr.flush()
        os.dup2(self._saved, 2)
        os.close(self._saved)
        if self._write:
            self._held.seek(0)
            os.write(2, self._held.read())
        self._held.close()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``pixelsand_node`` (``ros2 run pixelsand_ros pixelsand_node``).

    The executor spins on a thread of its own; SIGINT and SIGTERM end its loop
    between callbacks, so shutdown never races a callback still using the
    context. One that is still running after SHUTDOWN_GRACE_S (a single step
    of a huge canvas) is not waited for. Signals after the first are ignored, so
    however many arrive the status is 0.
    """
    stop = threading.Event()

    def first_signal(*_) -> None:
        # later ones are ignored: shutdown is under way, and at interpreter exit Python puts the
        # default handlers back, which would end the process by the signal (status 130/143)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, first_signal)
    refused, dds = None, dds_profile.choose(os.environ, Path.cwd())    # (read when rclpy makes the participant)
    with _stderr_kept() as kept:    # rcl logs a line of its own before it raises; ours says it all
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # noqa: BLE001 - RCLError and its kinds: the arguments rcl could not parse
            refused = str(exc).split(", at /")[0].removeprefix("failed to initialize rcl: ")
            kept.drop()
    if refused is not None:
        print(f"pixelsand_node: error: the ROS arguments: {refused}", file=sys.stderr)
        return 2
    outcome = {"status": 0}
    spinner = threading.Thread(target=_serve, args=(stop, outcome, dds), name="pixelsand-spin", daemon=True)
    spinner.start()
    while spinner.is_alive() and not stop.wait(0.1):
        pass
    spinner.join(timeout=SHUTDOWN_GRACE_S)
    if spinner.is_alive():
        print("pixelsand_node: still starting or stepping at shutdown; exiting without waiting for it",
              file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(outcome["status"])
    rclpy.try_shutdown()
    return outcome["status"]


if __name__ == "__main__":
    sys.exit(main())
