"""The node's parameters in one table: type, range or accepted values, unit,
whether a change applies live, and what each means.

The rows for the simulation's own settings are SimConfig's
(:func:`pixelsand_ros.config.settings`); the rows here are the node's own.
The node's parameter descriptors, the shipped params file
(``config/pixelsand.params.yaml``) and the README's parameter table are all
made from :data:`PARAMS` (``pixelsand params --format yaml|markdown``); a
test holds the committed files to it. ROS-free: the node turns these rows
into ``rcl_interfaces`` descriptors.
"""

from __future__ import annotations

import math
from typing import Any

from .. import scene_elements
from ..config import Setting, settings
from ..images import BUILTINS
from ..images.codec import OUTPUT_ENCODINGS
from ..scenes import Scene, builtin_scenes
from ..validate import STRENGTH_LIMIT, is_int, shown
from ..bodies import MAX_BODIES
from ..display import WALL_COLOR
from ..walls import WALL_THRESHOLD
from ..world import RESOLUTION_RANGE, check_origin
from . import imu

#: ``type`` of a row → the Python type of its value (arrays: of each item)
TYPES = {"double": float, "int": int, "string": str, "bool": bool, "double[]": float, "string[]": str, "int[]": int}


def _frame(name: str, value: str) -> str:
    if not isinstance(value, str) or "\0" in value:
        raise ValueError(f"{name} must be a frame name without NUL (or empty: off), got {shown(value)}")
    return value


def _body_names(name: str, value) -> list[str]:
    names = list(value)
    if len(names) > MAX_BODIES or len(set(names)) != len(names) or not all(
            isinstance(n, str) and n and (n[0].isalpha() or n[0] == "_") and all(c.isalnum() or c == "_" for c in n)
            for n in names):
        raise ValueError(f"{name} must be at most {MAX_BODIES} different names of letters, digits and _ (not "
                         f"starting with a digit: each a topic ~/bodies/NAME), got {shown(value)}")
    return names


def _rgba(name: str, value) -> list[int]:
    items = list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else None
    if items is None or len(items) != 4 or not all(is_int(v) and 0 <= v <= 255 for v in items):
        raise ValueError(f"{name} must be four integers [r, g, b, a], each in [0, 255], got {shown(value)}")
    return [int(v) for v in items]


def _image(name: str, value: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError("image must be a PNG path or builtin:NAME")
    return value


#: the node's own parameters (beyond SimConfig's), with their defaults
NODE_PARAMS: dict[str, tuple[Setting, Any]] = {p.name: (p, default) for p, default in (
    (Setting("string", "the scene that runs, which gives the defaults of the simulation's parameters and image; "
                       "setting it switches to that scene live (the old one runs on until the new one is ready; "
                       "values given on the command line still apply, those set since go back to the new "
                       "scene's)", name="scene",
             constraint="a built-in scene (" + ", ".join(builtin_scenes()) + ") or a path to a .yaml file"), "default"),
    (Setting("double", "frames per second", "Hz", bounds=(0.1, 240.0), name="rate"), 30.0),
    (Setting("string", "initial image; setting it decodes it before the reply (refused, changing nothing, if it "
                       "will not load) and resets the canvas on the next tick", name="image",
             constraint="a PNG path or builtin:NAME (" + ", ".join(BUILTINS) + "); at most 8192x8192 pixels",
             check=_image), None),
    (Setting("string", "header.frame_id of the published frames", constraint="any string", name="frame_id"),
     "pixelsand"),
    (Setting("string", "QoS reliability of the image topics", live=False, choices=("reliable", "best_effort"),
             name="reliability"), "reliable"),
    (Setting("int", "QoS history depth of the image topics", live=False, bounds=(1, 100), name="depth"), 1),
    (Setting("double", "simulated seconds per real second", bounds=(0.0, 100.0), name="time_scale"), 1.0),
    (Setting("int", "cap on steps per frame, time beyond it dropped and counted; 0 = the steps of two frame "
                    "periods at rate and time_scale", bounds=(0, 1_000_000), name="max_substeps_per_frame"), 0),
    (Setting("double", "strength of ~/explosion and clicks when z <= 0", "px/s", bounds=(0.0, STRENGTH_LIMIT),
             name="explosion_strength"), 600.0),
    (Setting("double", "radius of ~/explosion and clicks", "px", bounds=(0.1, 1e6), name="explosion_radius"), 40.0),
    (Setting("string", "encoding of ~/image (and ~/image/compressed)", choices=tuple(OUTPUT_ENCODINGS),
             name="encoding"), "rgba8"),
    (Setting("double", "fading trails on ~/image only, never in the state: the fade per frame; 0 = off",
             bounds=(0.0, 0.99), name="speed_lines"), 0.0),
    (Setting("double", "gravity from ~/imu (sensor_msgs/Imu): px/s² of gravity per m/s² of measured linear "
             "acceleration; 0 = off (gravity from the gravity parameter)", "px/s² per m/s²", bounds=(0.0, 1e6),
             name="imu_scale"), 0.0),
    (Setting("string[]", "the ~/imu axes that point along image x (right) and image y (down); a leading - flips "
             "one", choices=imu.AXES, constraint="2 values on different axes", check=imu.check_axes,
             name="imu_axes"), list(imu.DEFAULT_AXES)),
    (Setting("double", "seconds between status log lines; 0 = none", "s", bounds=(0.0, 3600.0),
             name="status_period"), 0.0),
    (Setting("string", "TF frame the canvas lies in: ~/cloud and ~/map in it, inputs whose frame_id is it in "
             "metres; empty = off", live=False, constraint="a frame name, or empty", check=_frame,
             name="world_frame"), ""),
    (Setting("double", "size of a pixel in world_frame", "m/px", bounds=RESOLUTION_RANGE, name="resolution"), 0.01),
    (Setting("double[]", "pose in world_frame of the canvas's bottom-left corner [x, y, yaw], as "
             "nav_msgs/MapMetaData places a map", "m, m, rad", constraint="three finite numbers",
             check=check_origin, name="origin"), [0.0, 0.0, 0.0]),
    (Setting("int", "~/walls map cells at or above this are walls (map_server's occupied threshold); unknown "
             "(-1) cells are free", bounds=(1, 100), name="wall_threshold"), WALL_THRESHOLD),
    (Setting("int[]", "colour the walls and bodies are drawn in on ~/image (they are no particles); alpha 0 = "
             "not drawn",
             "RGBA", constraint="four integers, each in [0, 255]", check=_rgba, name="wall_color"),
     list(WALL_COLOR)),
    (Setting("string[]", "the bodies that push sand: for each name a footprint topic ~/bodies/NAME "
             "(geometry_msgs/PolygonStamped, in world_frame or pixels)", live=False,
             constraint=f"at most {MAX_BODIES} names of letters, digits and _", check=_body_names, name="bodies"), []),
    (Setting("double", "a body whose footprint is not renewed for this long is taken away", "s",
             bounds=(0.01, 3600.0), name="body_timeout"), 1.0),
)}
#: the simulation's settings that are node parameters
CONFIG_PARAMS: dict[str, Setting] = {name: spec for name, spec in settings().items() if spec.param}
#: every parameter of the node: its own first (scene), then the simulation's, then the rest of its own
PARAMS: dict[str, Setting] = {"scene": NODE_PARAMS["scene"][0], **CONFIG_PARAMS,
                            **{name: p for name, (p, _) in NODE_PARAMS.items() if name != "scene"}}


def defaults(scene: Scene) -> dict[str, Any]:
    """Every parameter's default (in PARAMS order): the scene's values where it has them."""
    own = {name: default for name, (_, default) in NODE_PARAMS.items()}
    own["image"] = scene.image
    return {name: own[name] if name in own else _as_param(getattr(scene.config, name)) for name in PARAMS}


def _as_param(value: Any) -> Any:
    """A SimConfig value as a ROS parameter holds it (tuples as lists)."""
    return list(value) if isinstance(value, tuple) else value


def coerce(name: str, value: Any, table: dict[str, Setting] | None = None) -> Any:
    """An integer given for a double parameter, as a double (``rate:=30``); anything else as it is.
    ``table``: the parameters' rows (default PARAMS)."""
    param = (PARAMS if table is None else table).get(name)
    if param is None or TYPES[param.type] is not float or isinstance(value, bool):
        return value
    if param.type == "double" and isinstance(value, int):
        return float(value)
    if param.type == "double[]" and isinstance(value, (list, tuple)) and all(
            is_int(v) or isinstance(v, float) for v in value):    # (a YAML list may mix 0 and 0.5)
        return [float(v) for v in value]
    return value


# -- the generated texts ------------------------------------------------------------
def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, str):    # (quoted where YAML would read it as something else: empty is null)
        return f'"{value}"' if ":" in value or not value else value
    if isinstance(value, float):
        return repr(value)
    return str(value)


def params_file_text(scene: Scene) -> str:
    """The shipped params file: every parameter at its default, keyed ``/**`` so
    it applies whatever the node's name and namespace."""
    lines = ["# Every parameter of the pixelsand node at its default (the built-in default scene).",
             "# Made by `pixelsand params --format yaml` from pixelsand_ros/ros/parameters.py and the settings of",
             "# SimConfig (pixelsand_ros/config.py); do not edit by hand.",
             "# Use: ros2 run pixelsand_ros pixelsand_node --ros-args --params-file <this file>",
             "# (any node name or namespace: the key /** matches them all)", "/**:", "  ros__parameters:"]
    for name, value in defaults(scene).items():    # (not the scene's elements: another scene has others)
        param = PARAMS[name]
        lines += [f"    # {'; '.join(filter(None, (param.description, param.constraints())))}",
                  f"    {name}: {_yaml_value(value)}"]
    return "\n".join(lines) + "\n"


def _rows(scene: Scene) -> dict[str, tuple[Setting, Any]]:
    """Every parameter of a node running ``scene``, with its default: PARAMS, then one for each
    setting of each of the scene's emitters and timed explosions."""
    return {**{name: (PARAMS[name], value) for name, value in defaults(scene).items()},
            **scene_elements.parameters(scene)}


def markdown_table(scene: Scene) -> str:
    """The docs' parameter table: every parameter, then those of the scene's emitters and explosions."""
    rows = ["| name | type | default | accepted | live | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for name, (param, value) in _rows(scene).items():
        accepted = param.constraints().replace("; read-only: fixed at start", "").replace("|", "\\|")
        shown = _yaml_value(value)
        shown = shown if shown == '""' else shown.strip('"')
        rows.append(f"| `{name}` | {param.type} | `{shown}` | {accepted} | {'yes' if param.live else 'no'} | "
                    f"{param.description.replace('|', chr(92) + '|')} |")
    return "\n".join(rows) + "\n"


def same_value(a: Any, b: Any) -> bool:
    """Whether two parameter values are equal (arrays item by item, NaN never equal)."""
    def is_array(v) -> bool:
        return isinstance(v, (list, tuple)) or hasattr(v, "tolist")
    if is_array(a) != is_array(b):
        return False
    if is_array(a):
        a, b = list(a), list(b)
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return False
    return type(a) is type(b) and a == b
