"""Scenes: a configuration, an initial image and timed inputs, read from YAML
files (``config/scenes/*.yaml`` are the built-in ones).

Errors name the file, the key path and what is accepted.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .config import SimConfig, settings
from .forces import KINDS, Region
from .images import image_file_size, resolve_image
from .resources import config_path
from .bodies import MAX_BODIES, check_polygon
from .materials import Material, alpha as material_alpha
from .walls import mask_from_image
from .validate import (MAX_SPEED_RANGE, STRENGTH_LIMIT, check_finite, check_path, check_range, check_vector, is_int,
                       is_number, show_number, shown, shown_path)
from .yaml12 import read_yaml_file

#: scene files are refused beyond this size (the largest scene the schema allows is a few hundred KiB)
MAX_SCENE_BYTES = 2**20


@dataclass(frozen=True)
class TimedExplosion:
    """An explosion at simulated time ``at`` s, repeated every ``every`` s if given.

    ``x``, ``y`` and ``radius`` are fractions of the canvas (radius of its
    width), so a scene keeps its look at any canvas size; strength is px/s.
    """

    at: float
    x: float
    y: float
    strength: float
    radius: float
    every: float | None = None
    name: str = ""              # (unique among the scene's explosions; the parser names unnamed ones)
    enabled: bool = True
    follow: str = ""            # a pose topic it fires at (the node's; "": where x, y put it)

    def in_pixels(self, width: int, height: int) -> tuple[float, float, float, float]:
        return self.x * width, self.y * height, self.strength, self.radius * width

    def fires_in(self, t0: float, t1: float) -> int:
        """How many times it fires in the simulated interval (t0, t1]."""
        if not self.enabled:
            return 0
        if self.every is None:
            return int(t0 < self.at <= t1)
        first = max(0, int(np.floor((t0 - self.at) / self.every)) + 1)
        last = int(np.floor((t1 - self.at) / self.every))
        return max(0, last - first + 1)


@dataclass(frozen=True)
class Emitter:
    """Spawns ``rate`` particles per simulated second at random pixels of
    ``rect`` (x0, y0, x1, y1 as fractions of the canvas), colours drawn
    between two RGB ends, moving at ``speed`` px/s, from ``start`` s until
    ``stop`` s (forever if None). Only empty pixels take a particle."""

    rect: tuple[float, float, float, float]
    rate: float
    colors: tuple[tuple[int, int, int], tuple[int, int, int]] = ((237, 201, 150), (168, 116, 70))
    speed: tuple[float, float] = (0.0, 0.0)
    start: float = 0.0
    stop: float | None = None
    name: str = ""              # (unique among the scene's emitters; the parser names unnamed ones)
    enabled: bool = True
    follow: str = ""            # a pose topic its rect follows (the node's; "": where rect puts it)
    material: str = ""          # what it places is of this material (materials.py; "": by colour)

    def pixels(self, width: int, height: int) -> tuple[int, int, int, int]:
        x0, y0, x1, y1 = self.rect
        return (int(x0 * width), int(y0 * height), max(int(x0 * width) + 1, int(round(x1 * width))),
                max(int(y0 * height) + 1, int(round(y1 * height))))

    def active_time(self, t0: float, t1: float) -> float:
        """How much of the scene-time interval (t0, t1] it emits in."""
        if not self.enabled:
            return 0.0
        end = t1 if self.stop is None else min(t1, self.stop)
        return max(0.0, end - max(t0, self.start))


@dataclass(frozen=True)
class Scene:
    """What to simulate: configuration, initial image, walls, scheduled explosions, emitters."""

    name: str
    config: SimConfig
    image: str = "builtin:pour"
    explosions: tuple[TimedExplosion, ...] = field(default=())
    emitters: tuple[Emitter, ...] = field(default=())
    #: an image whose opaque pixels are walls (a PNG path or builtin:NAME; config.walls is then on)
    walls: str | None = None
    bodies: tuple["SceneBody", ...] = field(default=())
    #: its forces by name, in the order of ``config.forces`` (one each)
    named_forces: tuple["SceneForce", ...] = field(default=())
    #: per entry of ``config.materials``: the rect (fractions of the canvas) of the initial image that
    #: is of it, or None
    material_regions: tuple = field(default=())

    def initial_image(self) -> np.ndarray:
        """The image the scene starts from, each region's sand marked with its material."""
        image = resolve_image(self.image, self.config.width, self.config.height, self.config.seed)
        for index, rect in enumerate(self.material_regions, start=1):
            if rect is not None:
                x0, y0, x1, y1 = _rect_pixels(rect, self.config.width, self.config.height)
                window = image[y0:y1, x0:x1, 3]
                window[window > 0] = material_alpha(index)
        return image

    def material_index(self, name: str) -> int:
        """The index (materials.alpha) of the material ``name``; 0, the base sand, for ""."""
        return 0 if not name else 1 + [m.name for m in self.config.materials].index(name)

    def wall_mask(self) -> np.ndarray | None:
        """The walls, HxW bool, or None where the scene has none."""
        if self.walls is None:
            return None
        return mask_from_image(resolve_image(self.walls, self.config.width, self.config.height, self.config.seed))

    def with_config(self, **changes) -> "Scene":
        return replace(self, config=replace(self.config, **changes))


@dataclass(frozen=True)
class SceneForce:
    """A scene's force by name: the scene-file entry it is read from (``parse_force`` reads it),
    its file paths as the scene reads them."""

    name: str
    entry: dict = field(hash=False)


# -- the schema -------------------------------------------------------------------
class SceneError(ValueError):
    """A scene file that does not follow the schema; says where and what is accepted."""


#: a scene file's own keys (the configuration's come from its settings): key → kind
_SCENE_KEYS = {"name": "string", "image": "string", "walls": "string", "explosions": "list", "emitters": "list",
               "forces": "list", "driven_bodies": "list", "materials": "list"}
_MATERIAL = {"name": "string", "repose_angle": "number", "colors": "list", "region": "list"}
_BODY = {"name": "string", "footprint": "list", "path": "list"}
#: the kind of a scene value that sets a setting of this (parameter) type
_KIND_OF_TYPE = {"int": "int", "double": "number", "string": "string", "bool": "bool", "double[]": "pair",
                 "string[]": "borders"}
#: SimConfig fields a scene file sets: field name → its key path, e.g. ("canvas", "width")
CONFIG_KEYS = {name: tuple(spec.scene.split(".")) for name, spec in settings().items() if spec.scene}


def schema() -> dict[str, Any]:
    """The keys a scene file takes: key → its kind, or for a group (``canvas``) a mapping of its keys."""
    top: dict[str, Any] = {"name": _SCENE_KEYS["name"]}
    for name, path in CONFIG_KEYS.items():
        kind = _KIND_OF_TYPE[settings()[name].type]
        if len(path) == 1:
            top[path[0]] = kind
        else:
            top.setdefault(path[0], {})[path[1]] = kind
    return {**top, **_SCENE_KEYS}


_EXPLOSION = {"name": "string", "at": "number", "x": "number", "y": "number", "strength": "number",
              "radius": "number", "every": "number", "enabled": "bool", "follow": "string"}
_EXPLOSION_REQUIRED = ("at", "x", "y", "strength", "radius")
#: scene times (s) are at most this
MAX_SCENE_TIME = 1e9
#: accepted values of explosion entries: x, y up to one canvas off it, radius in canvas widths;
#: ``every`` must also be at least one step (checked once max_speed is known)
_EXPLOSION_RANGES = {"at": (0.0, MAX_SCENE_TIME), "x": (-1.0, 2.0), "y": (-1.0, 2.0),
                     "strength": (-STRENGTH_LIMIT, STRENGTH_LIMIT), "radius": (0.0, 100.0),
                     "every": (0.0, MAX_SCENE_TIME)}
MAX_EMITTER_RATE = 1e6        # particles/s
#: entries per list (explosions, emitters, forces) a scene may have
MAX_ENTRIES = 64
#: an element that follows a pose does nothing once its pose is older than this (scene time, s)
FOLLOW_STALE_S = 1.0
#: firings of one timed explosion in one stretch of steps at most; more (a long frame) are dropped
MAX_FIRINGS_PER_FRAME = 8
#: keys every force entry takes; each kind adds its own (its class's SCENE_KEYS)
FORCE_COMMON_KEYS = {"name": "string", "enabled": "bool", "kind": "string", "region": "mapping", "start": "number",
                     "duration": "number"}
_REGION = {"rect": "list", "rate": "list"}
_EMITTER = {"name": "string", "rect": "list", "rate": "number", "colors": "list", "speed": "pair",
            "start": "number", "stop": "number", "enabled": "bool", "follow": "string", "material": "string"}
_KINDS = {"string": "a string", "mapping": "a mapping", "number": "a number", "int": "an integer",
          "bool": "true or false", "pair": "a list of two numbers [x, y]", "list": "a list",
          "borders": "one border kind or a list of four (left, right, top, bottom)"}


def _check_kind(where: str, value: Any, kind: str) -> Any:
    ok = {"string": isinstance(value, str), "mapping": isinstance(value, dict),
          "number": is_number(value),
          "int": is_int(value),
          "bool": isinstance(value, bool), "list": isinstance(value, list),
          "pair": isinstance(value, list) and len(value) == 2
                  and all(is_number(v) for v in value),
          "borders": isinstance(value, str) or (isinstance(value, list) and all(isinstance(v, str) for v in value))
          }[kind]
    if not ok:
        raise SceneError(f"{where}: must be {_KINDS[kind]}, got {shown(value)}")
    return value


def _check_keys(where: str, data: dict, accepted: dict) -> None:
    for key in data:
        if key not in accepted:
            raise SceneError(f"{where}: unknown key {shown(key)}; accepted: {', '.join(accepted)}")
        kind = accepted[key]
        _check_kind(f"{where}.{key}" if where else key, data[key], "mapping" if isinstance(kind, dict) else kind)


def parse_scene(data: Any, source: str) -> Scene:
    """A scene from parsed YAML; ``source`` names it in errors."""
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene file must be a mapping of keys, got {type(data).__name__}")
    keys = schema()
    try:
        _check_keys("", data, keys)
    except SceneError as exc:
        raise SceneError(f"{source}: {exc}".replace(": : ", ": top level: ")) from None
    try:
        for group, accepted in keys.items():
            if isinstance(accepted, dict):
                _check_keys(group, data.get(group, {}), accepted)
        for key in ("explosions", "emitters", "forces"):
            if len(data.get(key, [])) > MAX_ENTRIES:
                raise SceneError(f"{key}: at most {MAX_ENTRIES} entries, got {len(data[key])}")
        bodies = _bodies(data.get("driven_bodies", []))
        explosions = _named("explosions", [parse_explosion(i, e) for i, e in enumerate(data.get("explosions", []))])
        emitters = _named("emitters", [parse_emitter(i, e) for i, e in enumerate(data.get("emitters", []))])
        forces = tuple(parse_force(i, f) for i, f in enumerate(data.get("forces", [])))
        named_forces = _named("forces", [SceneForce(f.get("name", ""), dict(f)) for f in data.get("forces", [])])
        materials = [parse_material(i, m) for i, m in enumerate(data.get("materials", []))]
        names = [m.name for m, _ in materials]
        for i, e in enumerate(emitters):
            if e.material and e.material not in names:
                raise SceneError(f"emitters[{i}].material: {shown(e.material)} is not one of the scene's materials "
                                 f"({', '.join(names) or 'none listed'})")
    except SceneError as exc:
        raise SceneError(f"{source}: {exc}") from None
    fields = {name: value for name, path in CONFIG_KEYS.items() if (value := _at(data, path)) is not None}
    try:
        cfg = SimConfig(**fields, forces=forces, walls="walls" in data or bool(bodies),
                        materials=tuple(m for m, _ in materials))
    except ValueError as exc:   # SimConfig names the field; say which file
        raise SceneError(f"{source}: {exc}") from None
    try:
        check_with_config(cfg, emitters, explosions)
    except SceneError as exc:
        raise SceneError(f"{source}: {exc}") from None
    return Scene(name=data.get("name", Path(source).stem), config=cfg, image=data.get("image", "builtin:pour"),
                 explosions=explosions, emitters=emitters, walls=data.get("walls"), bodies=bodies,
                 named_forces=named_forces, material_regions=tuple(r for _, r in materials))


def check_with_config(cfg: SimConfig, emitters, explosions) -> None:
    """SceneError unless the emitters and explosions fit the configuration: no emitter faster than
    max_speed, no explosion repeating more often than once a step."""
    for i, e in enumerate(emitters):
        if abs(complex(*e.speed)) > cfg.max_speed:
            raise SceneError(f"emitters[{i}].speed: at most max_speed = {show_number(cfg.max_speed)} px/s, "
                             f"got {show_number(abs(complex(*e.speed)))}")
    for i, e in enumerate(explosions):
        if e.every is not None and e.every < 1.0 / cfg.max_speed:
            raise SceneError(f"explosions[{i}].every: at least one step (1/max_speed = "
                             f"{show_number(1.0 / cfg.max_speed)} s), got {show_number(e.every)}")


#: an element's name: letters, digits and _, not starting with a digit (a part of a parameter name)
_ELEMENT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _named(kind: str, elements: list) -> tuple:
    """The elements, each unnamed one named after its kind and place (``emitter0``, ``explosion2``);
    SceneError where a name is not a name or is given twice."""
    prefix, seen, named = kind[:-1], {}, []
    for i, e in enumerate(elements):
        name = e.name or f"{prefix}{i}"
        if not _ELEMENT_NAME.fullmatch(name):
            raise SceneError(f"{kind}[{i}].name: letters, digits and _, not starting with a digit, got {shown(name)}")
        if name in seen:
            raise SceneError(f"{kind}[{i}].name: {shown(name)} is the name of {kind}[{seen[name]}] too; names are "
                             f"unique per kind")
        seen[name] = i
        named.append(replace(e, name=name))
    return tuple(named)


def _at(data: dict, path: tuple[str, ...]) -> Any:
    """The value at a key path of parsed YAML, None where it is not given."""
    for key in path:
        data = data.get(key) if isinstance(data, dict) else None
    return data


def parse_force(i: int, f: Any) -> Any:
    """The force of scene-file entry ``forces[i]``; SceneError saying where and what is accepted.
    One with ``enabled: false`` is built in all the same (so it can be enabled while it runs) but
    never acts."""
    where = f"forces[{i}]"
    _check_kind(where, f, "mapping")
    kind = f.get("kind")
    if kind not in KINDS:
        raise SceneError(f"{where}.kind: must be one of {', '.join(KINDS)}, got {shown(kind)}")
    cls = KINDS[kind]
    any_kind = {**FORCE_COMMON_KEYS, **{k: t for c in KINDS.values() for k, t in c.SCENE_KEYS.items()}}
    _check_keys(where, f, any_kind)
    extra = set(f) - set(FORCE_COMMON_KEYS) - set(cls.SCENE_KEYS)
    if extra:
        raise SceneError(f"{where}: {', '.join(sorted(extra))} does not apply to {kind}")
    if "strength" in cls.SCENE_KEYS and "strength" not in f:
        raise SceneError(f"{where}: needs strength")
    region = f.get("region", {})
    _check_keys(f"{where}.region", region, _REGION)
    try:
        reg = Region(tuple(region.get("rect", (0.0, 0.0, 1.0, 1.0))), tuple(region.get("rate", (0.0,) * 4)))
        life = {"region": reg, "start": check_finite(f"{kind} start", f.get("start", 0.0)),
                "duration": None if f.get("duration") is None else check_finite(f"{kind} duration", f["duration"])}
        force = cls.from_scene(f, life)
    except (ValueError, TypeError) as exc:
        raise SceneError(f"{where}: {exc}") from None
    return force if f.get("enabled", True) else replace(force, start=MAX_SCENE_TIME, duration=0.0)


@dataclass(frozen=True)
class SceneBody:
    """A body the scene drives (Simulation.set_body): its footprint and its path, both as fractions
    of the canvas (x of its width, y of its height); the path's waypoints (t s, dx, dy), the
    footprint's offset at scene time t, joined by straight moves (before the first and after the
    last it stands at their offsets)."""

    name: str
    footprint: tuple[tuple[float, float], ...]
    path: tuple[tuple[float, float, float], ...]

    def at(self, k: int, width: int, height: int) -> np.ndarray:
        """The footprint at waypoint k, in pixels."""
        _, dx, dy = self.path[k]
        return (np.array(self.footprint) + [dx, dy]) * [width, height]


def _bodies(items: Any) -> tuple[SceneBody, ...]:
    _check_kind("driven_bodies", items, "list")
    if len(items) > MAX_BODIES:
        raise SceneError(f"driven_bodies: at most {MAX_BODIES}, got {len(items)}")
    bodies = tuple(_body(i, b) for i, b in enumerate(items))
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        raise SceneError(f"driven_bodies: two have the same name ({', '.join(sorted(names))})")
    return bodies


def _body(i: int, b: Any) -> SceneBody:
    where = f"driven_bodies[{i}]"
    _check_kind(where, b, "mapping")
    _check_keys(where, b, _BODY)
    if not isinstance(b.get("name"), str) or not b["name"] or "footprint" not in b:
        raise SceneError(f"{where}: needs a name and a footprint [[x, y], ...] (fractions of the canvas)")
    try:
        footprint = check_polygon(f"{where}.footprint", b["footprint"])
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    path = b.get("path", [[0.0, 0.0, 0.0]])
    if (not path or len(path) > MAX_ENTRIES or not all(isinstance(p, list) and len(p) == 3 and all(
            is_number(v) and abs(v) <= MAX_SCENE_TIME for v in p) for p in path)
            or any(b_[0] <= a[0] for a, b_ in zip(path, path[1:])) or path[0][0] < 0):
        raise SceneError(f"{where}.path: must be waypoints [[t, dx, dy], ...] (s, fractions of the canvas), t from 0 "
                         f"up and increasing, at most {MAX_ENTRIES}; got {shown(path)}")
    return SceneBody(b["name"], tuple(map(tuple, footprint.tolist())), tuple(tuple(float(v) for v in p) for p in path))


def _checked(where: str, check, *args):
    """Run a config check, its ValueError as a SceneError naming ``where``."""
    try:
        return check(where, *args)
    except ValueError as exc:
        raise SceneError(str(exc)) from None


def _rect_pixels(rect, width: int, height: int) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = rect
    return int(x0 * width), int(y0 * height), int(round(x1 * width)), int(round(y1 * height))


def _fractions_rect(where: str, rect: Any) -> tuple[float, float, float, float]:
    """A rectangle in fractions of the canvas, [x0, y0, x1, y1] with x0 < x1 and y0 < y1 in [0, 1]."""
    if (not isinstance(rect, list) or len(rect) != 4 or not all(is_number(v) and 0 <= v <= 1 for v in rect)
            or rect[0] >= rect[2] or rect[1] >= rect[3]):
        raise SceneError(f"{where}: must be [x0, y0, x1, y1] with 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1, "
                         f"got {shown(rect)}")
    return tuple(float(v) for v in rect)


def _check_rgb_ends(where: str, colors: Any) -> list:
    """Two RGB ends [[r, g, b], [r, g, b]], 0-255 (an emitter's colours, a material's box)."""
    if (len(colors) != 2 or not all(isinstance(c, list) and len(c) == 3 and all(
            is_int(v) and 0 <= v <= 255 for v in c) for c in colors)):
        raise SceneError(f"{where}: must be two RGB ends [[r, g, b], [r, g, b]], 0-255, got {shown(colors)}")
    return colors


def parse_material(i: int, m: Any) -> tuple[Material, tuple | None]:
    """The ``i``-th material of a scene file (parsed YAML) and its region; SceneError saying what is
    wrong."""
    where = f"materials[{i}]"
    _check_kind(where, m, "mapping")
    _check_keys(where, m, _MATERIAL)
    if "name" not in m or "repose_angle" not in m or not ("colors" in m or "region" in m):
        raise SceneError(f"{where}: needs name, repose_angle (degrees) and colors [[r, g, b], [r, g, b]] "
                         "(the box of its colours) or region [x0, y0, x1, y1] (fractions of the initial image)")
    if not _ELEMENT_NAME.fullmatch(m["name"]):
        raise SceneError(f"{where}.name: letters, digits and _, not starting with a digit, got {shown(m['name'])}")
    colors = m.get("colors")
    if colors is not None:
        _check_rgb_ends(f"{where}.colors", colors)
    region = _fractions_rect(f"{where}.region", m["region"]) if "region" in m else None
    try:
        material = Material(m["name"], m["repose_angle"], None if colors is None else tuple(tuple(c) for c in colors))
    except ValueError as exc:
        raise SceneError(f"{where}: {exc}") from None
    return material, region


def parse_emitter(i: int, e: Any) -> Emitter:
    """The ``i``-th emitter of a scene file (parsed YAML); SceneError saying what is wrong."""
    where = f"emitters[{i}]"
    _check_kind(where, e, "mapping")
    _check_keys(where, e, _EMITTER)
    if "rect" not in e or "rate" not in e:
        raise SceneError(f"{where}: needs rect [x0, y0, x1, y1] (fractions of the canvas) and rate (particles/s)")
    rect = _fractions_rect(f"{where}.rect", e["rect"])
    rate = _checked(f"{where}.rate", check_range, e["rate"], 0.0, MAX_EMITTER_RATE)
    colors = _check_rgb_ends(f"{where}.colors", e.get("colors", [list(c) for c in Emitter.colors]))
    speed = _checked(f"{where}.speed", check_vector, e.get("speed", (0.0, 0.0)), MAX_SPEED_RANGE[1])
    start = _checked(f"{where}.start", check_range, e.get("start", 0.0), 0.0, MAX_SCENE_TIME)
    stop = e.get("stop")
    if stop is not None:
        stop = _checked(f"{where}.stop", check_range, stop, 0.0, MAX_SCENE_TIME)
        if stop <= start:
            raise SceneError(f"{where}: stop must come after start, got start {show_number(start)}, "
                             f"stop {show_number(stop)}")
    return Emitter(rect, rate, tuple(tuple(c) for c in colors), speed, start, stop,
                   e.get("name", ""), e.get("enabled", True), _topic(f"{where}.follow", e.get("follow", "")),
                   e.get("material", ""))


def parse_explosion(i: int, e: Any) -> TimedExplosion:
    """The ``i``-th timed explosion of a scene file (parsed YAML); SceneError saying what is wrong."""
    where = f"explosions[{i}]"
    _check_kind(where, e, "mapping")
    _check_keys(where, e, _EXPLOSION)
    missing = [k for k in _EXPLOSION_REQUIRED if k not in e]
    if missing:
        raise SceneError(f"{where}: missing {', '.join(missing)}; an explosion needs {', '.join(_EXPLOSION_REQUIRED)}"
                         " and may repeat with every")
    for key, (low, high) in _EXPLOSION_RANGES.items():
        if key in e:
            _checked(f"{where}.{key}", check_range, e[key], low, high)
    if e["radius"] <= 0:
        raise SceneError(f"{where}.radius: must be > 0 (a fraction of the canvas width), got {shown(e['radius'])}")
    numbers = {k: float(v) for k, v in e.items() if k not in ("name", "enabled", "follow")}
    return TimedExplosion(**numbers, name=e.get("name", ""), enabled=e.get("enabled", True),
                          follow=_topic(f"{where}.follow", e.get("follow", "")))


#: a topic name as ROS takes one (relative, absolute or ~/private)
_TOPIC = re.compile(r"(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def _topic(where: str, value: str) -> str:
    if value and not _TOPIC.fullmatch(value):
        raise SceneError(f"{where}: a topic name (letters, digits, _ and /; or empty: off), got {shown(value)}")
    return value


@dataclass(frozen=True)
class Pose:
    """Where a following element is (:meth:`SceneRunner.follow`): at (x, y) px of the canvas, its
    x axis turned by ``yaw`` rad (image axes: x right, y down), moving at (vx, vy) px/s, as of
    scene time ``t`` s."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    t: float

    def at(self, t: float) -> tuple[float, float]:
        """Where it is at scene time ``t`` (carried on at its velocity)."""
        return self.x + self.vx * (t - self.t), self.y + self.vy * (t - self.t)


def load_scene_file(path: str | Path) -> Scene:
    """Read a scene file; an image path in it is relative to the file. SceneError naming the
    file for anything it cannot take: not a regular file, larger than MAX_SCENE_BYTES, not
    UTF-8, YAML beyond the bounds of :mod:`.yaml12`, or not the schema."""
    try:
        data = read_yaml_file(path, "scene file", MAX_SCENE_BYTES)
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    scene = parse_scene(data, str(path))
    folder = os.path.dirname(os.path.abspath(path))    # (abspath: no link is followed, so a loop cannot raise)
    if not scene.image.startswith("builtin:"):
        scene = replace(scene, image=os.path.join(folder, scene.image))
    if scene.walls is not None and not scene.walls.startswith("builtin:"):
        scene = replace(scene, walls=os.path.join(folder, scene.walls))
    forces = tuple(f.relative_to(folder) for f in scene.config.forces)
    scene = replace(scene.with_config(forces=forces), named_forces=tuple(   # (an entry read again reads the same files)
        replace(named, entry={**named.entry, **force.files()}) for named, force in zip(scene.named_forces, forces)))
    _check_files(scene, shown_path(path))
    return scene


def _check_files(scene: Scene, source: str) -> None:
    """SceneError unless every image file the scene names opens as an image of at most
    MAX_PIXELS (its header is read, nothing decoded): the file and the key say which."""
    named = {key: file for key, file in (("image", scene.image), ("walls", scene.walls))
             if file is not None and not file.startswith("builtin:")}
    for i, force in enumerate(scene.config.forces):
        named.update({f"forces[{i}].{key}": file for key, file in force.files().items()})
    for key, file in named.items():
        try:
            image_file_size(file)
        except ValueError as exc:
            raise SceneError(f"{source}: {key}: {exc}") from None


def builtin_scenes() -> list[str]:
    return sorted(p.stem for p in config_path("scenes").glob("*.yaml"))


def load_scene(name: str) -> Scene:
    """A built-in scene by name, or a scene file by path."""
    name = os.fspath(check_path("scene", name))
    if name.endswith((".yaml", ".yml")) or "/" in name:
        return load_scene_file(name)
    if name not in builtin_scenes():
        raise SceneError(f"unknown scene {shown(name)}; built-in: {', '.join(builtin_scenes())}, "
                         "or a path to a .yaml file")
    return load_scene_file(config_path("scenes") / f"{name}.yaml")


def default_scene() -> Scene:
    """Sand poured from a column onto a floor, blown up again and again."""
    return load_scene("default")


class SceneRunner:
    """Drives a :class:`Simulation` through a scene's timed explosions and
    emitters frame by frame, for the simulated time it steps: what falls in a
    stretch of it happens just before that stretch is stepped, and time a
    capped or cut frame drops is dropped for the scene too (so a scene does
    not depend on the machine). ``emitted`` counts the particles its emitters
    placed, so a closed scene keeps start + emitted particles."""

    def __init__(self, scene: Scene, sim) -> None:
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be a Scene (load_scene, parse_scene), got {shown(scene)}")
        self.scene = scene
        self.sim = sim
        walls = scene.wall_mask()
        if walls is not None:    # the scene's walls go up with it (sand under them moves off)
            sim.set_walls(walls)
        self.emitted = 0
        self.poses: dict[tuple[str, str], Pose] = {}    # (kind, name) → the pose a following element has
        self.exploded = 0             # timed explosions fired
        self.explosions_dropped = 0   # firings beyond MAX_FIRINGS_PER_FRAME in one stretch
        self.restart()

    @property
    def scene_time(self) -> float:
        """Simulated seconds since the scene (re)started."""
        return self.sim.sim_time - self._origin

    def follow(self, kind: str, name: str, pose: Pose) -> None:
        """The element ``name`` of ``kind`` (emitters, explosions) is at ``pose`` from now: an
        emitter's rect centred on it and turned by its yaw, what it places given the pose's velocity
        too; an explosion fired there. One that follows a topic and has no pose fresher than
        FOLLOW_STALE_S does nothing."""
        self.poses[(kind, name)] = pose

    def _pose(self, kind: str, element, t: float) -> Pose | None:
        """The pose a following element has at scene time ``t``, None if it has none fresh."""
        pose = self.poses.get((kind, element.name))
        return pose if pose is not None and 0.0 <= t - pose.t <= FOLLOW_STALE_S else None

    def schedule(self, t0: float, t1: float) -> None:
        """Queue the explosions that fire in the interval (t0, t1] of scene time."""
        for e in self.scene.explosions:
            pose = self._pose("explosions", e, t0) if e.follow else None    # (applied before the stretch)
            fires = e.fires_in(t0, t1) if pose is not None or not e.follow else 0
            self.explosions_dropped += max(0, fires - MAX_FIRINGS_PER_FRAME)
            for _ in range(min(fires, MAX_FIRINGS_PER_FRAME)):
                x, y, strength, radius = e.in_pixels(self.sim.width, self.sim.height)
                if pose is not None:
                    x, y = pose.at(t0)
                self.sim.explode(x, y, strength, radius)
                self.exploded += 1

    def advance(self, seconds: float, time_scale: float = 1.0, max_substeps: int | None = None,
                deadline: float | None = None):
        """Advance the simulation by a frame (see :meth:`Simulation.advance` for the cap and the
        deadline), the scene's explosions and emitters with it."""
        return self.sim.advance(seconds, time_scale, max_substeps, deadline, before_steps=self._happen)

    def _happen(self, t0: float, t1: float) -> None:
        """What the scene makes happen in the simulated interval (t0, t1] about to be stepped."""
        a, b = t0 - self._origin, t1 - self._origin
        self.schedule(a, b)
        self._emit(a, b)
        self._drive(a, b)

    def _drive(self, t0: float, t1: float) -> None:
        """Each body's move toward its next waypoint, sent as its segment starts within [t0, t1)."""
        w, h = self.sim.width, self.sim.height
        for body in self.scene.bodies:
            for k in range(1, len(body.path)):
                start, end = body.path[k - 1][0], body.path[k][0]
                if t0 <= start < t1 or (k == 1 and t0 == 0.0 and start < t1):
                    self.sim.set_body(body.name, body.at(k, w, h), seconds=end - t0)

    def _place_bodies(self) -> None:
        """The scene's bodies where their paths start (the sand under them moves off)."""
        for body in self.scene.bodies:
            self.sim.set_body(body.name, body.at(0, self.sim.width, self.sim.height))

    def _emit(self, t0: float, t1: float) -> None:
        """Spawn what each emitter owes for (t0, t1]; fractions carry over."""
        w, h = self.sim.width, self.sim.height
        for k, e in enumerate(self.scene.emitters):
            pose = self._pose("emitters", e, t0) if e.follow else None
            active = e.active_time(t0, t1) if pose is not None or not e.follow else 0.0
            due = e.rate * active + self._carry[k]
            n = int(due + 1e-9)    # (times are step counts over max_speed: 149.99999… is 150 due)
            self._carry[k] = max(0.0, due - n)
            if n == 0:
                continue
            rng = self._rngs[k]
            x0, y0, x1, y1 = e.pixels(w, h)
            if pose is None:
                xs, ys, speed = rng.integers(x0, x1, n), rng.integers(y0, y1, n), e.speed
            else:
                xs, ys, speed = self._turned(rng, n, x1 - x0, y1 - y0, e.speed, pose, t0)
                if xs.size == 0:
                    continue
                x0, y0, x1, y1 = int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1
            a, b = (np.array(c, np.float64) for c in e.colors)
            rgb = np.rint(a + rng.random((len(xs), 1)) * (b - a)).astype(np.uint8)
            patch = np.zeros((y1 - y0, x1 - x0, 4), np.uint8)
            patch[ys - y0, xs - x0, :3] = rgb
            patch[ys - y0, xs - x0, 3] = material_alpha(self.scene.material_index(e.material))
            self.emitted += self.sim.stamp(patch, x0, y0, speed)

    def _turned(self, rng, n: int, width: int, height: int, speed, pose: Pose, t: float):
        """``n`` pixels at random in a width×height rect centred on the pose at scene time ``t``,
        turned by its yaw (those on the canvas), and the speed they get: the pose's velocity plus
        ``speed`` turned by the yaw, at most max_speed."""
        cx, cy = pose.at(t)
        u, v = (rng.random(n) - 0.5) * width, (rng.random(n) - 0.5) * height
        c, s = np.cos(pose.yaw), np.sin(pose.yaw)
        xs, ys = np.floor(cx + c * u - s * v).astype(np.int64), np.floor(cy + s * u + c * v).astype(np.int64)
        inside = (xs >= 0) & (xs < self.sim.width) & (ys >= 0) & (ys < self.sim.height)
        vx, vy = pose.vx + c * speed[0] - s * speed[1], pose.vy + s * speed[0] + c * speed[1]
        scale = min(1.0, self.sim.config.max_speed / max(np.hypot(vx, vy), 1e-30))
        return xs[inside], ys[inside], (float(vx * scale), float(vy * scale))

    def restart(self) -> None:
        """Scene time 0 is now: the timeline starts again (after a reset), following elements wait
        for their next pose."""
        self._origin = self.sim.sim_time
        self.poses = {}
        self._carry = [0.0] * len(self.scene.emitters)
        self._rngs = [np.random.default_rng([self.sim.config.seed, k]) for k in range(len(self.scene.emitters))]
        self._place_bodies()
