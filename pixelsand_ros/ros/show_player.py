"""Plays a :class:`~pixelsand_ros.show.Show` against a running node: its parameters through
the node's set_parameters service (each reply waited for, so a refusal stops the show with the
node's reason), explosions and forces on its topics (reliable, every message kept), pause and
reset through its services; a scene switch is waited for (~/stats says which scene runs), so
that the events after it find the new scene's parameters."""

from __future__ import annotations

import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import AccelStamped, PointStamped
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool, Trigger

from ..show import Event, Show
from .parameters import coerce

#: reliable, every message kept: none of the show's inputs is lost on the way (docs/ROS.md)
EVERY = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
#: a reply not back in this long (s) stops the show
REPLY_TIMEOUT_S = 10.0
#: a scene switch not done in this long (s) stops the show (a cold compile takes ~30 s here)
SWITCH_TIMEOUT_S = 300.0
#: ~/stats comes twice a second: one this much later than a request was sent after it
STATS_IN_FLIGHT_S = 2.0


class ShowError(RuntimeError):
    """The show cannot go on: one line says why."""


class Player:
    """The clients and publishers a show needs, on a node of its own."""

    def __init__(self, target: str) -> None:
        self.target = target.rstrip("/") if target.startswith("/") else "/" + target.rstrip("/")
        self.node = rclpy.create_node("pixelsand_show")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.params = self.node.create_client(SetParameters, f"{self.target}/set_parameters")
        self.pause = self.node.create_client(SetBool, f"{self.target}/pause")
        self.reset = self.node.create_client(Trigger, f"{self.target}/reset")
        self.explosion = self.node.create_publisher(PointStamped, f"{self.target}/explosion", EVERY)
        self.force = self.node.create_publisher(AccelStamped, f"{self.target}/force", EVERY)
        self.stats: list[dict[str, str]] = []    # the node's ~/stats values, as they come
        self.node.create_subscription(DiagnosticStatus, f"{self.target}/stats",
                                      lambda msg: self.stats.append({kv.key: kv.value for kv in msg.values}), 10)

    def close(self) -> None:
        self.node.destroy_node()

    def wait_for_node(self, seconds: float) -> None:
        """Until the node's services and subscriptions are found, or ShowError."""
        end = time.monotonic() + seconds
        ready = (lambda: all(c.service_is_ready() for c in (self.params, self.pause, self.reset))
                 and self.explosion.get_subscription_count() > 0 and self.force.get_subscription_count() > 0)
        while not ready():
            if time.monotonic() > end:
                raise ShowError(f"no node {self.target} found in {seconds:g} s (its services and its ~/explosion "
                                "and ~/force subscriptions)")
            self.executor.spin_once(timeout_sec=0.05)

    def _call(self, client, request, what: str):
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=REPLY_TIMEOUT_S)
        if not future.done():
            raise ShowError(f"{what}: {self.target} did not answer in {REPLY_TIMEOUT_S:g} s")
        return future.result()

    def do(self, event: Event) -> None:
        """Do one event now; ShowError where the node refuses it."""
        getattr(self, f"_{event.action}")(event)

    def _set(self, event: Event) -> None:
        params = [Parameter(name, value=coerce(name, value)).to_parameter_msg() for name, value in event.value.items()]
        results = self._call(self.params, SetParameters.Request(parameters=params), "set").results
        refused = [f"{name}: {r.reason}" for name, r in zip(event.value, results) if not r.successful]
        if refused:
            raise ShowError(f"at {event.at:g} s the node refused " + "; ".join(refused))

    def _scene(self, event: Event) -> None:
        """Switch the node's scene and wait until it runs it (its compile may take a while). A
        ~/stats that says it runs another scene with none coming, later than one that may have been
        on its way before the request, means the switch failed (the node's log says why)."""
        self._set(Event(event.at, "set", {"scene": event.value}))
        self.stats.clear()
        start = time.monotonic()
        while not self.stats or self.stats[-1].get("scene") != event.value or self.stats[-1].get("scene_next"):
            late = time.monotonic() - start
            if self.stats and not self.stats[-1].get("scene_next") and late > STATS_IN_FLIGHT_S:
                raise ShowError(f"at {event.at:g} s: {self.target} did not switch to scene {event.value} "
                                f"(it runs {self.stats[-1].get('scene')}; its log says why)")
            if late > SWITCH_TIMEOUT_S:
                raise ShowError(f"at {event.at:g} s: {self.target} did not switch to scene {event.value} in "
                                f"{SWITCH_TIMEOUT_S:g} s")
            self.executor.spin_once(timeout_sec=0.05)

    def _explosion(self, event: Event) -> None:
        msg = PointStamped()
        msg.header.frame_id = event.value["frame_id"]
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.point.x, msg.point.y, msg.point.z = event.value["x"], event.value["y"], event.value["strength"]
        self.explosion.publish(msg)

    def _force(self, event: Event) -> None:
        msg = AccelStamped()
        msg.header.frame_id = event.value["frame_id"]
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.accel.linear.x, msg.accel.linear.y = event.value["x"], event.value["y"]
        self.force.publish(msg)

    def _pause(self, event: Event) -> None:
        reply = self._call(self.pause, SetBool.Request(data=event.value), "pause")
        if not reply.success:
            raise ShowError(f"at {event.at:g} s the node refused pause: {reply.message}")

    def _reset(self, event: Event) -> None:
        reply = self._call(self.reset, Trigger.Request(), "reset")
        if not reply.success:
            raise ShowError(f"at {event.at:g} s the node refused reset: {reply.message}")


def play(show: Show, target: str, wait: float, say: Callable[[str], None] = print) -> None:
    """Play ``show`` against the node named ``target``: each event at its time after the node was
    found (seconds of wall time; the node's messages still carry its own clock). ShowError stops it."""
    rclpy.init()
    player = Player(target)
    try:
        player.wait_for_node(wait)
        start = time.monotonic()
        for event in show.events:
            while (left := start + event.at - time.monotonic()) > 0:
                player.executor.spin_once(timeout_sec=min(left, 0.05))
            player.do(event)
            say(str(event))
        for pub in (player.explosion, player.force):    # (what was published arrives before the player goes)
            pub.wait_for_all_acked(Duration(seconds=REPLY_TIMEOUT_S))
    finally:
        player.close()
        rclpy.try_shutdown()
