"""A show file: a timeline of parameter changes and inputs to play against a running node
(``pixelsand show FILE``), so that a demo or a test scenario is one file, not a shell script
of ``ros2 param set`` calls.

.. code-block:: yaml

    node: /pixelsand                  # optional: the node's name (``--node`` wins)
    events:                           # in time order; `at`: seconds after the show starts
      - {at: 0.0, set: {explosion_strength: 1500.0, gravity: [0.0, 300.0]}}
      - {at: 0.5, set: {explosions.explosion0.enabled: false}}     # a scene element's (pixelsand_ros.scene_elements)
      - {at: 1.0, explosion: {x: 160.0, y: 200.0}}          # strength (px/s), frame_id optional
      - {at: 2.0, force: {x: 0.0, y: -600.0}}               # px/s² (frame_id: m/s² of world_frame)
      - {at: 4.0, pause: true}
      - {at: 5.0, reset: true}
      - {at: 6.0, scene: fireworks}                         # a built-in scene or a .yaml path

Everything is checked before the show starts, with the node's own checks (each ``set`` with its
parameter's row of :data:`~pixelsand_ros.ros.parameters.PARAMS`); what only the running node
can judge (a value together with its state) it answers when the show gets there. ROS-free:
:mod:`pixelsand_ros.ros.show_player` plays it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import scene_elements
from .ros.parameters import PARAMS
from .scenes import load_scene
from .validate import GRAVITY_LIMIT, STRENGTH_LIMIT, shown, shown_path
from .yaml12 import read_yaml_file

#: a show file is a list of events: this is plenty
MAX_SHOW_BYTES = 1 << 20
#: what an event does, and what it takes
ACTIONS = ("set", "explosion", "force", "pause", "reset", "scene")


@dataclass(frozen=True)
class Event:
    """At ``at`` s after the start: ``action`` (one of ACTIONS) with ``value`` (checked)."""

    at: float
    action: str
    value: Any

    def __str__(self) -> str:
        return f"{self.at:7.2f} s  {self.action} {shown(self.value)}"


@dataclass(frozen=True)
class Show:
    node: str | None
    events: tuple[Event, ...]


def load_show(path: str | Path) -> Show:
    """Read and check a show file; ValueError naming the file, the event and what is accepted."""
    return parse_show(read_yaml_file(path, "show file", MAX_SHOW_BYTES), shown_path(path))


def parse_show(data: Any, where: str = "show") -> Show:
    if not isinstance(data, dict) or set(data) - {"node", "events"} or not isinstance(data.get("events"), list):
        raise ValueError(f"{where}: a show is a mapping with `events:` (a list) and optionally `node:`, "
                         f"got {shown(data)}")
    node = data.get("node")
    if node is not None and (not isinstance(node, str) or not node or "\0" in node):
        raise ValueError(f"{where}: node must be a node name such as /pixelsand, got {shown(node)}")
    events, last = [], 0.0
    for i, item in enumerate(data["events"]):
        event = _event(f"{where}: events[{i}]", item)
        if event.at < last:
            raise ValueError(f"{where}: events[{i}]: at {event.at:g} s comes before the event above it "
                             f"({last:g} s); events are listed in time order")
        events.append(event)
        last = event.at
    return Show(node, tuple(events))


def _event(where: str, item: Any) -> Event:
    if not isinstance(item, dict) or "at" not in item:
        raise ValueError(f"{where}: an event is a mapping with `at:` (s) and one of {', '.join(ACTIONS)}, "
                         f"got {shown(item)}")
    at = item["at"]
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at) or at < 0:
        raise ValueError(f"{where}: at must be a finite number of seconds ≥ 0, got {shown(at)}")
    actions = [key for key in item if key != "at"]
    if len(actions) != 1 or actions[0] not in ACTIONS:
        raise ValueError(f"{where}: an event does one thing, one of {', '.join(ACTIONS)}; got "
                         f"{', '.join(map(str, actions)) or 'nothing'}")
    action = actions[0]
    return Event(float(at), action, _CHECKS[action](f"{where}: {action}", item[action]))


def _settings(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict) or not value:
        raise ValueError(f"{where}: a mapping of parameter: value, got {shown(value)}")
    checked = {}
    for name, v in value.items():
        if name == "scene":
            raise ValueError(f"{where}: a scene switch is an event of its own: {{at: …, scene: NAME}}")
        row = PARAMS.get(name) or _element_row(name)
        if row is None:
            raise ValueError(f"{where}: no parameter {shown(name)}; the node has {', '.join(PARAMS)}, and "
                             "emitters.NAME.FIELD, explosions.NAME.FIELD for its scene's elements")
        if not row.live:
            raise ValueError(f"{where}: {name} is read-only (fixed at start); these change live: "
                             f"{', '.join(n for n, p in PARAMS.items() if p.live)}")
        try:
            row.validate(v, name)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        checked[name] = v
    return checked


def _element_row(name: str):
    """The row of a scene element's parameter (``emitters.NAME.rate``), None if it is none: whether
    the scene has that element, and the value with the rest of it, the node judges."""
    parts = name.split(".")
    return scene_elements.FIELDS.get(parts[0], {}).get(parts[2]) if len(parts) == 3 and parts[1] else None


def _point(where: str, value: Any, keys: tuple[str, ...], limit: float) -> dict[str, Any]:
    if not isinstance(value, dict) or set(value) - {*keys, "frame_id"} or not {"x", "y"} <= set(value):
        raise ValueError(f"{where}: a mapping of x, y (and {', '.join(k for k in keys if k not in 'xy')}"
                         f"{', ' if len(keys) > 2 else ''}frame_id), got {shown(value)}")
    for key in keys:
        v = value.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > limit:
            raise ValueError(f"{where}: {key} must be a finite number within ±{limit:g}, got {shown(v)}")
    frame = value.get("frame_id", "")
    if not isinstance(frame, str) or "\0" in frame:
        raise ValueError(f"{where}: frame_id must be a frame name (or empty: pixels), got {shown(frame)}")
    return {**{key: float(value.get(key, 0.0)) for key in keys}, "frame_id": frame}


def _explosion(where: str, value: Any) -> dict[str, Any]:
    point = _point(where, value, ("x", "y", "strength"), STRENGTH_LIMIT)
    if not 0 <= point["strength"] <= STRENGTH_LIMIT:
        raise ValueError(f"{where}: strength must be in [0, {STRENGTH_LIMIT:g}] px/s (0: the node's "
                         f"explosion_strength), got {point['strength']:g}")
    return point


def _flag(where: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{where}: true or false, got {shown(value)}")
    return value


def _reset(where: str, value: Any) -> bool:
    if value is not True:
        raise ValueError(f"{where}: reset: true resets the canvas to its initial image, got {shown(value)}")
    return True


def _scene(where: str, value: Any) -> str:
    """A scene the node can switch to, read and checked now (its path as the node will open it)."""
    try:
        load_scene(value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return value


_CHECKS = {"set": _settings, "scene": _scene, "explosion": _explosion, "pause": _flag, "reset": _reset,
           "force": lambda where, value: _point(where, value, ("x", "y"), GRAVITY_LIMIT)}
