"""What the node publishes for 3-D displays once its canvas is placed in a frame (``world_frame``):
~/cloud (sensor_msgs/PointCloud2, a point per particle) and ~/map (nav_msgs/OccupancyGrid, the
sand as an obstacle layer), each built only while subscribed and from one read-back of the canvas
a frame; and how an input's frame is read (pixels, or metres in the world frame)."""

from __future__ import annotations

from typing import Callable

from geometry_msgs.msg import Pose
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField

from ..simulation import Simulation
from ..world import CLOUD_DTYPE, World, cloud_points, occupancy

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

    def __init__(self, node, sim: Simulation, qos, counters: dict[str, int], world: Callable[[], World]) -> None:
        self.sim, self.counters, self.world = sim, counters, world
        self.pub_cloud = node.create_publisher(PointCloud2, "~/cloud", qos)
        self.pub_map = node.create_publisher(OccupancyGrid, "~/map", qos)

    def publish(self, stamp) -> None:
        """Publish the subscribed ones at ``stamp``, from one read-back of the canvas."""
        wants = [(pub, make) for pub, make in ((self.pub_cloud, self._cloud), (self.pub_map, self._map))
                 if pub.get_subscription_count() > 0]
        if not wants:
            return
        rgba, world = self.sim.read_image(), self.world()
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
        msg.data = occupancy(rgba).tobytes()
        return msg
