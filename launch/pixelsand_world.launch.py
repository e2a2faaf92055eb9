"""Start the pixelsand node placed in a robot's world: its canvas in a TF frame, ~/cloud and
~/map published there for RViz (config/pixelsand.rviz) or Foxglove.

    ros2 launch pixelsand_ros pixelsand_world.launch.py [scene:=default] [world_frame:=map]
        [resolution:=0.01] [origin:="[0.0, 0.0, 0.0]"] [namespace:=robot1] [name:=pixelsand]

``origin`` is the pose of the canvas's bottom-left corner in ``world_frame`` ([x, y, yaw], m, m,
rad), as nav_msgs/MapMetaData places a map.
"""

import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "scene": ("default", "built-in scene name or a scene .yaml path"),
    "world_frame": ("map", "the TF frame the canvas lies in"),
    "resolution": ("0.01", "metres a pixel"),
    "origin": ("[0.0, 0.0, 0.0]", "pose of the canvas's bottom-left corner in world_frame: [x, y, yaw]"),
    "namespace": ("", "namespace of the node"),
    "name": ("pixelsand", "name of the node"),
}


def _node(context) -> list:
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    parameters = {"scene": value["scene"], "world_frame": value["world_frame"],
                  "resolution": float(value["resolution"]),
                  "origin": [float(v) for v in yaml.safe_load(value["origin"])]}
    return [Node(package="pixelsand_ros", executable="pixelsand_node", name=value["name"],
                 namespace=value["namespace"], parameters=[parameters], output="screen", emulate_tty=True)]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_node)])
