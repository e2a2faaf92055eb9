"""The node in the robot's world once its canvas is placed in a frame (``world_frame``): what it
publishes for 3-D displays, ~/cloud (sensor_msgs/PointCloud2, a point per particle) and ~/map
(nav_msgs/OccupancyGrid, sand and walls as an obstacle layer), each built only while subscribed
and from one read-back of the canvas a frame; the walls it takes from a map on ~/walls; and how an
input's frame is read (pixels, or metres in the world frame)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from geometry_msgs.msg import Pose
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField

from ..walls import Grid, grid, grid_mask
from ..world import CLOUD_DTYPE, World, cloud_points, occupancy
from .frames import FrameLoop, Loader
from .losses import subscribe
from .refusals import Refusals, guarded

#: ~/walls as map_server publishes /map: the last map kept for late subscribers
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: ~/cloud's fields, as sensor_msgs_py.point_cloud2 would declare them
CLOUD_FIELDS = [PointField(name=name, offset=CLOUD_DTYPE.fields[name][1], datatype=PointField.FLOAT32, count=1)
                for name in CLOUD_DTYPE.names]


def input_frame(world: World | None, frame_id: str) -> str | None:
    """Why an input in ``frame_id`` cannot be read (None: it can): an empty frame is pixels, the
    world frame metres; no other frame, since there is no TF here to turn it into either."""
    if frame_id == "":
        return None
    if world is None:
        return (f"frame_id {frame_id!r}: world_frame is not set, so only pixels are accepted (an empty "
                "frame_id)")
    if frame_id != world.frame:
        return (f"frame_id {frame_id!r} is not the world frame: accepted: '' (pixels) or {world.frame!r} "
                "(world_frame, metres)")
    return None


class WorldPublisher:
    """~/cloud and ~/map in the world frame, stamped like the frame they come with."""

    def __init__(self, node, loop: FrameLoop, qos, counters: dict[str, int], world: Callable[[], World]) -> None:
        self.loop, self.counters, self.world = loop, counters, world
        self.pub_cloud = node.create_publisher(PointCloud2, "~/cloud", qos)
        self.pub_map = node.create_publisher(OccupancyGrid, "~/map", qos)

    def publish(self, stamp) -> None:
        """Publish the subscribed ones at ``stamp``, from one read-back of the canvas."""
        wants = [(pub, make) for pub, make in ((self.pub_cloud, self._cloud), (self.pub_map, self._map))
                 if pub.get_subscription_count() > 0]
        if not wants:
            return
        rgba, world = self.loop.sim.read_image(), self.world()
        for pub, make in wants:
            pub.publish(make(rgba, world, stamp))

    def _cloud(self, rgba, world: World, stamp) -> PointCloud2:
        self.counters["readback_cloud"] += 1
        points = cloud_points(world, rgba)
        msg = PointCloud2(height=1, width=len(points), fields=CLOUD_FIELDS, is_bigendian=False,
                          point_step=CLOUD_DTYPE.itemsize, row_step=CLOUD_DTYPE.itemsize * len(points),
                          is_dense=True)
        msg.header.stamp, msg.header.frame_id = stamp, world.frame
        msg.data = points.tobytes()
        return msg

    def _map(self, rgba, world: World, stamp) -> OccupancyGrid:
        self.counters["readback_map"] += 1
        msg = OccupancyGrid()
        msg.header.stamp, msg.header.frame_id = stamp, world.frame
        info = msg.info
        info.map_load_time, info.resolution, info.width, info.height = stamp, float(world.resolution), \
            world.width, world.height
        (px, py, pz), (qx, qy, qz, qw) = world.map_origin()
        info.origin = Pose()
        info.origin.position.x, info.origin.position.y, info.origin.position.z = px, py, pz
        o = info.origin.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        msg.data = occupancy(rgba, self.loop.sim.blocked).tobytes()
        return msg


class WallsInput:
    """~/walls: a map in the world frame (nav_msgs/OccupancyGrid, latched as map_server publishes
    it) whose occupied cells become the canvas's walls. A map is checked where it arrives,
    resampled onto the canvas on a worker thread, and applied between two ticks (:meth:`apply`);
    a newer map replaces one still being resampled. A change of wall_threshold, resolution or
    origin resamples the last map.

    Parameters
    ----------
    node
        The node the subscription belongs to.
    loop
        The frame loop, whose simulation (the one running now) is given the walls.
    refusals, counters
        Where refusals go; the node's counters (walls_received, walls_applied, walls_replaced).
    world
        Where the canvas lies (the map is resampled onto it).
    param
        The node's parameters by name (wall_threshold).
    """

    def __init__(self, node, loop: FrameLoop, refusals: Refusals, counters: dict[str, int],
                 world: Callable[[], World], param: Callable[[str], Any]) -> None:
        self.loop, self.refusals, self.counters, self.world, self.param = loop, refusals, counters, world, param
        self.loader = Loader(counters, replaced="walls_replaced")
        self.last: Grid | None = None
        subscribe(node, OccupancyGrid, "~/walls", self._on_walls, LATCHED, counters)

    @guarded
    def _on_walls(self, msg: OccupancyGrid) -> None:
        self.counters["walls_received"] += 1
        world = self.world()
        if msg.header.frame_id != world.frame:
            return self.refusals.refuse("walls", f"frame_id {msg.header.frame_id!r} is not the world frame: a map "
                                                 f"must be in world_frame {world.frame!r}")
        info, pose = msg.info, msg.info.origin
        try:
            g = grid(msg.data, info.width, info.height, info.resolution,
                     (pose.position.x, pose.position.y, pose.position.z),
                     (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))
        except ValueError as exc:
            return self.refusals.refuse("walls", str(exc))
        self.last = g
        self.resample()

    def resample(self) -> None:
        """Resample the last map onto the canvas as it lies now (on the worker thread)."""
        if self.last is not None:
            g, world, threshold = self.last, self.world(), self.param("wall_threshold")
            self.loader.submit("walls", lambda: grid_mask(g, world, threshold))

    def apply(self) -> None:
        """Between two ticks: set the walls of a map that finished resampling."""
        done = self.loader.take()
        if done is None:
            return
        _, mask, reason = done
        self._set(mask, reason)

    def place_now(self) -> None:
        """The last map onto the canvas as it lies now, at once, on this thread (a new scene's
        canvas: its first step has the walls); one waiting or under way is dropped."""
        if self.last is not None:
            self.loader.drop()
            try:
                self._set(grid_mask(self.last, self.world(), self.param("wall_threshold")), "")
            except ValueError as exc:
                self._set(None, str(exc))

    def _set(self, mask: np.ndarray | None, reason: str) -> None:
        try:
            if mask is None:
                raise ValueError(reason)
            self.loop.sim.set_walls(np.asarray(mask))
        except ValueError as exc:    # (walls that leave no room for the sand they cover)
            return self.refusals.refuse("walls", str(exc))
        self.counters["walls_applied"] += 1    # (the frames show them: Simulation.blocked_changes)

    def close(self) -> None:
        self.loader.close()
