"""The poses the scene's following emitters and explosions move with: for each topic an element's
``follow`` names, a geometry_msgs/PoseStamped subscription (pixels with an empty frame_id, metres
in ``world_frame``), made while some element follows it and gone once none does. Each pose goes to
the scene runner (scenes.Pose) with the velocity from the pose before it on that topic."""

from __future__ import annotations

import math
from typing import Callable

from geometry_msgs.msg import PoseStamped

from ..scenes import Pose
from ..world import World
from .frames import FrameLoop
from .losses import subscribe
from .refusals import Refusals, guarded
from .world_topics import input_frame

#: the kinds of scene element that may follow a pose
FOLLOWING = ("emitters", "explosions")


class Followers:
    """The follow subscriptions of a frame loop's scene (:meth:`update` after it changes)."""

    def __init__(self, node, loop: FrameLoop, refusals: Refusals, counters: dict[str, int],
                 world: Callable[[], World | None]) -> None:
        self.node, self.loop, self.refusals, self.counters, self.world = node, loop, refusals, counters, world
        self._subscriptions: dict[str, object] = {}
        self._last: dict[str, tuple[float, float, float]] = {}    # each topic's last pose: x, y px and stamp s
        self.update()

    def _followers(self, topic: str) -> list[tuple[str, str]]:
        scene = self.loop.runner.scene
        return [(kind, e.name) for kind in FOLLOWING for e in getattr(scene, kind) if e.follow == topic]

    def update(self) -> None:
        """Subscribe to each topic an element follows now, and to no other."""
        scene = self.loop.runner.scene
        wanted = {e.follow for kind in FOLLOWING for e in getattr(scene, kind) if e.follow}
        for topic in set(self._subscriptions) - wanted:
            self.node.destroy_subscription(self._subscriptions.pop(topic))
            self._last.pop(topic, None)
        for topic in sorted(wanted - set(self._subscriptions)):
            self._subscriptions[topic] = subscribe(self.node, PoseStamped, topic,
                                                   lambda msg, topic=topic: self._on_pose(topic, msg), 10,
                                                   self.counters, counter="poses_lost")

    @guarded
    def _on_pose(self, topic: str, msg: PoseStamped) -> None:
        self.counters["poses_received"] += 1
        if (reason := input_frame(self.world(), msg.header.frame_id)) is not None:
            return self.refusals.refuse(topic, reason)
        p, q = msg.pose.position, msg.pose.orientation
        values = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in values):
            return self.refusals.refuse(topic, f"non-finite pose {values}; accepted: finite numbers")
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        x, y = p.x, p.y
        if msg.header.frame_id:    # metres of the world frame: its yaw turned and flipped with the canvas
            world = self.world()
            (x, y), direction = world.to_pixels(x, y), world.vector_to_pixels(math.cos(yaw), math.sin(yaw))
            yaw = math.atan2(direction[1], direction[0])
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        last = self._last.get(topic)
        vx = vy = 0.0
        if last is not None and stamp > last[2]:
            vx, vy = (x - last[0]) / (stamp - last[2]), (y - last[1]) / (stamp - last[2])
        self._last[topic] = (x, y, stamp)
        runner = self.loop.runner
        for kind, name in self._followers(topic):
            runner.follow(kind, name, Pose(x, y, yaw, vx, vy, runner.scene_time))
