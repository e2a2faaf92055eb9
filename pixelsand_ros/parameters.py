"""The node's parameters in one table: type, range or accepted values, unit,
whether a change applies live, and what each means.

The node's parameter descriptors, the shipped params file
(``config/pixelsand.params.yaml``) and the README's parameter table are all
made from :data:`PARAMS` (``pixelsand params --yaml`` / ``--markdown``); a test
holds the committed files to it. ROS-free: the node turns these rows into
``rcl_interfaces`` descriptors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from . import config as C
from .image_codec import OUTPUT_ENCODINGS
from .images import BUILTINS
from .scenes import Scene, builtin_scenes
from .simulation import STRENGTH_LIMIT

#: ``type`` of a row → the Python type of its value (arrays: of each item)
TYPES = {"double": float, "int": int, "string": str, "bool": bool, "double[]": float, "string[]": str}


@dataclass(frozen=True)
class Param:
    """One parameter of the node.

    ``bounds`` (numbers) and ``choices`` (strings, or each item of a string
    array) are checked here and shown by ``ros2 param describe``;
    ``constraint`` says in words what the bounds and choices cannot (array
    lengths, paths); ``check`` adds a test of its own (raises ValueError).
    """

    name: str
    type: str
    description: str
    unit: str = ""
    live: bool = True
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    constraint: str = ""
    check: Callable[[Any], Any] | None = None

    def validate(self, value: Any) -> None:
        """Raise ValueError saying what is wrong with ``value`` and what is accepted."""
        if self.type == "int":
            C.check_int(self.name, value, *self.bounds)
        elif self.type == "double":
            C.check_range(self.name, value, *self.bounds)
        elif self.choices is not None and self.type == "string":
            C.check_choice(self.name, value, self.choices)
        if self.check is not None:
            self.check(value)

    def constraints(self) -> str:
        """The accepted values in words, for the descriptor and the docs."""
        parts = []
        if self.bounds is not None:
            low, high = (C.show_number(b) for b in self.bounds)
            parts.append(f"[{low}, {high}]" + (f" {self.unit}" if self.unit else ""))
        elif self.unit:
            parts.append(self.unit)
        if self.choices is not None:
            parts.append(("each one of: " if self.type.endswith("[]") else "one of: ") + ", ".join(self.choices))
        if self.constraint:
            parts.append(self.constraint)
        if not self.live:
            parts.append("read-only: fixed at start")
        return "; ".join(parts)


def _gravity(value) -> None:
    C.check_vector("gravity", value, C.GRAVITY_LIMIT)


def _image(value: str) -> None:
    if not isinstance(value, str) or not value:
        raise ValueError("image must be a PNG path or builtin:NAME")


PARAMS: dict[str, Param] = {p.name: p for p in (
    Param("scene", "string", "scene that gives the defaults of the other parameters", live=False,
          constraint="a built-in scene (" + ", ".join(builtin_scenes()) + ") or a path to a .yaml file"),
    Param("width", "int", "canvas width", "px", False, (1, C.MAX_SIDE)),
    Param("height", "int", "canvas height", "px", False, (1, C.MAX_SIDE)),
    Param("rate", "double", "frames per second", "Hz", bounds=(0.1, 240.0)),
    Param("max_speed", "double", "bound on |v|; one step lasts 1/max_speed s", "px/s", False, C.MAX_SPEED_RANGE),
    Param("precision", "string", "32-bit speed and move, or the original's 8-bit encoding", live=False,
          choices=C.PRECISIONS),
    Param("gravity", "double[]", "uniform acceleration [x, y], x right, y down (plus ~/force)", "px/s²",
          constraint=f"two numbers, each in [-{C.show_number(C.GRAVITY_LIMIT)}, {C.show_number(C.GRAVITY_LIMIT)}]"
                     ", also with ~/force added", check=_gravity),
    Param("transfer_ratio", "double", "share of a blocked mover's speed passed to the particle it hits",
          bounds=(0.0, 1.0)),
    Param("borders", "string[]", "left, right, top, bottom (one value: all four sides)",
          choices=C.BORDER_KINDS, constraint="1 or 4 values", check=C.check_borders),
    Param("bounce", "double", "factor on the reflected speed at bounce borders", bounds=(0.0, 1.0)),
    Param("sliding", "bool", "granular sliding: blocked sand takes a free diagonal, so it piles", live=False),
    Param("resting", "bool", "the rest rule: settled sand rests until pushed and costs nothing", live=False),
    Param("image", "string", "initial image; setting it to a new value loads it and resets the canvas",
          constraint="a PNG path or builtin:NAME (" + ", ".join(BUILTINS) + "); at most 8192x8192 pixels",
          check=_image),
    Param("frame_id", "string", "header.frame_id of the published frames", constraint="any string"),
    Param("reliability", "string", "QoS reliability of the image topics", live=False,
          choices=("reliable", "best_effort")),
    Param("depth", "int", "QoS history depth of the image topics", live=False, bounds=(1, 100)),
    Param("seed", "int", "seed of the tie-break order (same seed and inputs: same frames)", live=False,
          bounds=(0, 2**63 - 1)),
    Param("time_scale", "double", "simulated seconds per real second", bounds=(0.0, 100.0)),
    Param("max_substeps_per_frame", "int", "cap on steps per frame; time beyond it is dropped and counted",
          bounds=(1, 1_000_000)),
    Param("explosion_strength", "double", "strength of ~/explosion and clicks when z <= 0", "px/s",
          bounds=(0.0, STRENGTH_LIMIT)),
    Param("explosion_radius", "double", "radius of ~/explosion and clicks", "px", bounds=(0.1, 1e6)),
    Param("encoding", "string", "encoding of ~/image (and ~/image/compressed)", choices=tuple(OUTPUT_ENCODINGS)),
    Param("backend", "string", "auto: OpenGL on a hardware GL renderer, else the compiled CPU backend; or gl, cpu, "
          "numpy (the reference) by name", live=False, choices=C.BACKEND_CHOICES),
    Param("threads", "int", "worker threads of the CPU backend; 0 = every core the process may use", live=False,
          bounds=(0, C.MAX_THREADS)),
    Param("speed_lines", "double", "fading trails on ~/image only, never in the state: the fade per frame; "
          "0 = off", bounds=(0.0, 0.99)),
    Param("status_period", "double", "seconds between status log lines; 0 = none", "s", bounds=(0.0, 3600.0)),
)}


def defaults(scene: Scene) -> dict[str, Any]:
    """Every parameter's default: the scene's values where it has them."""
    cfg = scene.config
    return {
        "scene": "default", "width": cfg.width, "height": cfg.height, "rate": 30.0, "max_speed": cfg.max_speed,
        "precision": cfg.precision, "gravity": [float(g) for g in cfg.gravity],
        "transfer_ratio": cfg.transfer_ratio, "borders": list(cfg.borders), "bounce": cfg.bounce,
        "sliding": cfg.sliding, "resting": cfg.resting, "image": scene.image, "frame_id": "pixelsand",
        "reliability": "reliable", "depth": 1, "seed": cfg.seed, "time_scale": 1.0, "max_substeps_per_frame": 16,
        "explosion_strength": 600.0, "explosion_radius": 40.0, "encoding": "rgba8", "backend": cfg.backend,
        "threads": cfg.threads,
        "speed_lines": 0.0, "status_period": 0.0,
    }


def coerce(name: str, value: Any) -> Any:
    """An integer given for a double parameter, as a double (``rate:=30``); anything else as it is."""
    param = PARAMS.get(name)
    if param is None or TYPES[param.type] is not float or isinstance(value, bool):
        return value
    if param.type == "double" and isinstance(value, int):
        return float(value)
    if param.type == "double[]" and isinstance(value, (list, tuple)) and all(
            C.is_int(v) for v in value):
        return [float(v) for v in value]
    return value


# -- the generated texts ------------------------------------------------------------
def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"' if ":" in value else value
    if isinstance(value, float):
        return repr(value)
    return str(value)


def params_file_text(scene: Scene) -> str:
    """The shipped params file: every parameter at its default, keyed ``/**`` so
    it applies whatever the node's name and namespace."""
    lines = ["# Every parameter of the pixelsand node at its default (the built-in default scene).",
             "# Made by `pixelsand params --yaml` from pixelsand_ros/parameters.py; do not edit by hand.",
             "# Use: ros2 run pixelsand_ros pixelsand_node --ros-args --params-file <this file>",
             "# (any node name or namespace: the key /** matches them all)", "/**:", "  ros__parameters:"]
    for name, value in defaults(scene).items():
        param = PARAMS[name]
        lines += [f"    # {param.description}; {param.constraints()}", f"    {name}: {_yaml_value(value)}"]
    return "\n".join(lines) + "\n"


def markdown_table(scene: Scene) -> str:
    """The README's parameter table."""
    rows = ["| name | type | default | accepted | live | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for name, value in defaults(scene).items():
        param = PARAMS[name]
        accepted = param.constraints().replace("; read-only: fixed at start", "").replace("|", "\\|")
        shown = _yaml_value(value).strip('"')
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
