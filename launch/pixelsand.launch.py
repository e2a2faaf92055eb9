"""Start the pixelsand node.

    ros2 launch pixelsand_ros pixelsand.launch.py [scene:=fireworks] [namespace:=robot1] [name:=sand]
                                                  [params_file:=/path/to/params.yaml] [show:=/path/to/show.yaml]

A params file (keyed ``/**:``, like the shipped config/pixelsand.params.yaml)
is loaded first and ``scene`` on top of it, so either can choose the scene.
A show file (``pixelsand show``) is played against the node once it is up.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    "scene": ("", "built-in scene name or a scene .yaml path (empty: the params file's, else default)"),
    "namespace": ("", "namespace of the node (its topics are <namespace>/<name>/image, ...)"),
    "name": ("pixelsand", "name of the node"),
    "params_file": ("", "a ROS 2 parameters file (empty: none; every parameter keeps its scene default)"),
    "show": ("", "a show file played against the node once it is up (empty: none)"),
}


def _node(context) -> list:
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    parameters = ([value["params_file"]] if value["params_file"] else []) + (
        [{"scene": value["scene"]}] if value["scene"] else [])
    nodes = [Node(package="pixelsand_ros", executable="pixelsand_node", name=value["name"],
                  namespace=value["namespace"], parameters=parameters, output="screen", emulate_tty=True)]
    if value["show"]:
        target = f"{value['namespace'].rstrip('/')}/{value['name']}"
        nodes.append(Node(package="pixelsand_ros", executable="pixelsand", output="screen",    # (no name: no ROS args)
                          arguments=["show", value["show"], "--node", target]))
    return nodes


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_node)])
