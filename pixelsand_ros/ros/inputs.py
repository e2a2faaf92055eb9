"""What the node takes in besides parameters: ~/explosion, clicks on ~/image,
~/force, ~/imu, ~/reset_image, and the ~/reset, ~/pause and ~/step services.

Every input is checked where it arrives (for the value it makes together
with the state, e.g. gravity plus ~/force); a refusal is warned about,
throttled per reason, and counted, and changes nothing.
"""

from __future__ import annotations

import math
from typing import Any, Callable

from geometry_msgs.msg import AccelStamped, Point, PointStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image, Imu
from std_srvs.srv import SetBool, Trigger

from ..images.codec import check_image_fields, decode_image, parse_image_cdr
from ..validate import GRAVITY_LIMIT, STRENGTH_LIMIT, check_vector, show_number
from ..world import World
from .frames import FrameLoop
from .imu import image_gravity
from .losses import subscribe
from .refusals import Refusals, guarded
from .world_topics import input_frame

#: images decoded from files or messages: at most this many pixels (checked
#: before decoding, so decompression bombs are refused cheaply)
IMAGE_MAX_PIXELS = 8192 * 8192
#: requests a service keeps queued: bursts of this many calls are all answered
SERVICE_HISTORY = 500
#: explosion centres are accepted up to one canvas size outside the canvas
OFF_CANVAS_MARGIN = 1.0


def check_gravity(gravity, force, source: str = "gravity") -> tuple[float, float]:
    """gravity + ~/force, or ValueError unless each component stays within the limit.

    ``source`` names where the gravity comes from in the message (the parameter, or ~/imu).
    """
    total = (gravity[0] + force[0], gravity[1] + force[1])
    if not all(abs(v) <= GRAVITY_LIMIT for v in total):
        g, f, t = ((show_number(float(a)), show_number(float(b))) for a, b in (gravity, force, total))
        raise ValueError(f"{source} ({g[0]}, {g[1]}) plus ~/force ({f[0]}, {f[1]}) is ({t[0]}, {t[1]}); each "
                         f"component must stay within ±{show_number(GRAVITY_LIMIT)} px/s²")
    return total


class Inputs:
    """The node's subscriptions and services, feeding its frame loop.

    Parameters
    ----------
    node
        The node they belong to.
    loop
        The frame loop they feed.
    refusals
        Where refusals go.
    param
        The node's parameters by name (explosion_strength, explosion_radius, gravity, imu_scale,
        imu_axes, rate).
    publish
        Publishes the canvas now (after a reset or a ~/step).
    world
        Where the canvas lies in ``world_frame`` (None: not placed), for inputs in metres.
    """

    def __init__(self, node, loop: FrameLoop, refusals: Refusals, param: Callable[[str], Any],
                 publish: Callable[[], None], world: Callable[[], World | None] = lambda: None) -> None:
        self.loop = loop
        self.refusals = refusals
        self.counters = loop.counters
        self.param = param
        self.publish = publish
        self.world = world
        self.force = (0.0, 0.0)   # ~/force, added to gravity
        self.imu_accel: tuple[float, float, float] | None = None    # the latest ~/imu reading, m/s²
        self._imu_pending = False  # a reading arrived since gravity was last set: set once per tick
        self.clock = node.get_clock()
        every = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)   # none replaced
        subscribe(node, PointStamped, "~/explosion", self._on_explosion, every, self.counters)
        subscribe(node, Point, "~/image_mouse_left", self._on_click, every, self.counters)
        subscribe(node, AccelStamped, "~/force", self._on_force, 10, self.counters)   # (the newest counts)
        subscribe(node, Imu, "~/imu", self._on_imu, qos_profile_sensor_data, self.counters)
        # serialized: parsed and decoded off the executor (images.codec.parse_image_cdr says why)
        # every one is taken (a newer one replaces it while it decodes: counted), so none goes uncounted
        subscribe(node, Image, "~/reset_image", self._on_reset_image, every, self.counters, raw=True)
        services = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SERVICE_HISTORY)
        node.create_service(Trigger, "~/reset", self._on_reset, qos_profile=services)
        node.create_service(SetBool, "~/pause", self._on_pause, qos_profile=services)
        node.create_service(Trigger, "~/step", self._on_step, qos_profile=services)

    def gravity(self, scale: float | None = None, axes=None, accel=None) -> tuple[tuple[float, float], str]:
        """The gravity before ~/force, and where it comes from: ~/imu's latest reading while
        imu_scale > 0 and one has arrived, else the ``gravity`` parameter. ``scale``, ``axes``
        and ``accel`` stand in for the current ones (to check a value before it is taken)."""
        scale = self.param("imu_scale") if scale is None else scale
        accel = self.imu_accel if accel is None else accel
        if scale > 0 and accel is not None:
            return image_gravity(accel, self.param("imu_axes") if axes is None else axes, scale), "gravity from ~/imu"
        return tuple(self.param("gravity")), "gravity"

    def total_gravity(self, **candidate) -> tuple[float, float]:
        """:meth:`gravity` plus ~/force, or ValueError unless each component stays within the limit."""
        gravity, source = self.gravity(**candidate)
        return check_gravity(gravity, self.force, source)

    def update_gravity(self) -> None:
        """Set the simulation's gravity: :meth:`total_gravity`."""
        self._imu_pending = False
        self.loop.sim.set_gravity(self.total_gravity())

    def before_tick(self) -> None:
        """Take the latest ~/imu reading (readings come faster than frames; one is enough a frame)."""
        if self._imu_pending:
            self.update_gravity()

    def queue_explosion(self, what: str, x: float, y: float, strength: float) -> None:
        """Queue an explosion at (x, y) px, or refuse it saying why."""
        if not all(math.isfinite(v) for v in (x, y, strength)):
            return self.refusals.refuse(what, f"non-finite point ({x}, {y}, {strength})")
        w, h = self.loop.sim.width, self.loop.sim.height
        mx, my = OFF_CANVAS_MARGIN * w, OFF_CANVAS_MARGIN * h
        if not (-mx <= x <= w + mx and -my <= y <= h + my):
            return self.refusals.refuse(what, f"centre ({show_number(x)}, {show_number(y)}) is far off the {w}x{h} "
                                              f"canvas; accepted: x in [{show_number(-mx)}, {show_number(w + mx)}], "
                                              f"y in [{show_number(-my)}, {show_number(h + my)}]")
        if strength > STRENGTH_LIMIT:
            return self.refusals.refuse(what, f"strength {show_number(strength)} px/s above "
                                              f"{show_number(STRENGTH_LIMIT)}")
        self.loop.queue_explosion(x, y, strength, self.param("explosion_radius"))

    @guarded
    def _on_explosion(self, msg: PointStamped) -> None:
        """x, y (and z > 0, the strength) in pixels with an empty frame_id, in metres (m/s) in the
        world frame."""
        frame = msg.header.frame_id
        if (reason := input_frame(self.world(), frame)) is not None:
            return self.refusals.refuse("explosion", reason)
        x, y, z = msg.point.x, msg.point.y, msg.point.z
        if not all(math.isfinite(v) for v in (x, y, z)):
            return self.refusals.refuse("explosion", f"non-finite point ({x}, {y}, {z})")
        if frame:
            world = self.world()
            (x, y), z = world.to_pixels(x, y), world.length_to_pixels(z)
        self.queue_explosion("explosion", x, y, z if z > 0 else self.param("explosion_strength"))

    @guarded
    def _on_click(self, msg: Point) -> None:
        """rqt_image_view's click on ~/image (pixel indices): an explosion at that pixel's centre."""
        self.counters["clicks"] += 1
        self.queue_explosion("click", msg.x + 0.5, msg.y + 0.5, self.param("explosion_strength"))

    @guarded
    def _on_force(self, msg: AccelStamped) -> None:
        """accel.linear.x, .y in px/s² with an empty frame_id, in m/s² of the world frame (turned
        with the canvas) in it."""
        frame = msg.header.frame_id
        if (reason := input_frame(self.world(), frame)) is not None:
            return self.refusals.refuse("force", reason)
        linear = (msg.accel.linear.x, msg.accel.linear.y)
        if frame and all(math.isfinite(v) for v in linear):
            linear = self.world().vector_to_pixels(*linear)
        try:
            force = check_vector("force", linear, GRAVITY_LIMIT)
            gravity, source = self.gravity()
            check_gravity(gravity, force, source)
        except ValueError as exc:
            return self.refusals.refuse("force", str(exc))
        self.force = force
        self.update_gravity()

    @guarded
    def _on_imu(self, msg: Imu) -> None:
        self.counters["imu_received"] += 1
        a = msg.linear_acceleration
        accel = (a.x, a.y, a.z)
        if msg.linear_acceleration_covariance[0] == -1.0:   # sensor_msgs/Imu: "no estimate" of this field
            return self.refusals.refuse("imu", "linear_acceleration_covariance[0] is -1: the message carries no "
                                               "linear acceleration")
        if not all(math.isfinite(v) for v in accel):
            return self.refusals.refuse("imu", f"non-finite linear_acceleration {accel}; accepted: finite m/s²")
        try:
            self.total_gravity(accel=accel)
        except ValueError as exc:
            return self.refusals.refuse("imu", str(exc))
        self.imu_accel = accel
        self._imu_pending = True

    @guarded
    def _on_reset_image(self, raw: bytes) -> None:
        try:   # the cheap checks here, so a bad message is refused at once
            encoding, width, height, step, data = parse_image_cdr(raw)
            check_image_fields(encoding, width, height, step, len(data), IMAGE_MAX_PIXELS)
        except ValueError as exc:
            return self.refusals.refuse("reset_image", str(exc))
        args = (encoding, width, height, step, data, IMAGE_MAX_PIXELS, (self.loop.sim.width, self.loop.sim.height))
        self.loop.loader.submit("reset_image", lambda: decode_image(*args))

    @guarded
    def _on_reset(self, _req, resp):
        try:
            self.loop.reset()
        except ValueError as exc:    # (walls that leave no room for the initial image's sand)
            self.refusals.refuse("reset", str(exc))
            resp.success, resp.message = False, str(exc)
            return resp
        resp.success, resp.message = True, "canvas reset to the initial image"
        return resp

    @guarded
    def _on_pause(self, req, resp):
        self.loop.pause(bool(req.data), self.clock.now().nanoseconds * 1e-9)
        resp.success, resp.message = True, "paused" if self.loop.paused else "running"
        return resp

    @guarded
    def _on_step(self, _req, resp):
        if not self.loop.paused:
            resp.success, resp.message = False, "not paused: call ~/pause with true first"
            return resp
        steps = self.loop.advance(1.0 / self.param("rate"), budgeted=False)    # every step of the frame
        self.publish()
        resp.success, resp.message = True, f"advanced one frame ({steps} steps)"
        return resp
