"""A running scene's emitters, timed explosions and forces by name, each setting of each one a
parameter that may change while it runs (the node's ``emitters.NAME.rate``,
``explosions.NAME.every``, ``forces.NAME.strength`` …), checked exactly as the scene file's entry is.
A force's parameters are its kind's scene-file keys (those it has a value for), ``enabled`` and
``region``; a new value of one changes the scene's configuration (``Simulation.set_forces``).

A change takes effect from the next stretch of steps; an emitter keeps its random stream and its
carried fraction through it, so setting a value and setting it back, with no step between, leaves
the frames as if nothing had changed.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from .config import Setting
from .forces import KINDS
from .scenes import (MAX_EMITTER_RATE, MAX_SCENE_TIME, Emitter, Scene, SceneError, TimedExplosion, check_with_config,
                     parse_emitter, parse_explosion, parse_force)
from .validate import STRENGTH_LIMIT, shown

#: each kind's settings by field (the parameter ``KIND.NAME.FIELD`` has this row, named)
FIELDS: dict[str, dict[str, Setting]] = {
    "emitters": {
        "rate": Setting("double", "particles it places a simulated second", "1/s", bounds=(0.0, MAX_EMITTER_RATE)),
        "rect": Setting("double[]", "where it places them: [x0, y0, x1, y1], fractions of the canvas",
                        constraint="0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1"),
        "speed": Setting("double[]", "the speed it gives them [x, y]", "px/s", constraint="two numbers, |v| <= max_speed"),
        "colors": Setting("int[]", "the two RGB ends their colours are drawn between [r, g, b, r, g, b]",
                          constraint="six integers, each in [0, 255]"),
        "enabled": Setting("bool", "whether it emits"),
        "follow": Setting("string", "a geometry_msgs/PoseStamped topic its rect follows (centred on the pose, turned "
                                    "by its yaw, what it places given the pose's velocity); empty: it stays put",
                          constraint="a topic name, or empty"),
    },
    "explosions": {
        "strength": Setting("double", "its strength", "px/s", bounds=(-STRENGTH_LIMIT, STRENGTH_LIMIT)),
        "radius": Setting("double", "its radius, a fraction of the canvas width", constraint="> 0, at most 100"),
        "every": Setting("double", "how often it fires again; 0: once", "s", bounds=(0.0, MAX_SCENE_TIME)),
        "enabled": Setting("bool", "whether it fires"),
        "follow": Setting("string", "a geometry_msgs/PoseStamped topic it fires at; empty: at its x, y",
                          constraint="a topic name, or empty"),
    },
}


#: a force's parameter type by its scene-file key's type, and the bounds a parameter row needs (the
#: force's own checks are the scene file's)
_FORCE_TYPES = {"number": ("double", (-1e9, 1e9)), "int": ("int", (-2**31, 2**31 - 1)), "pair": ("double[]", None),
                "string": ("string", None), "list": ("int[]", None), "bool": ("bool", None)}
#: what every force has as parameters
FORCE_COMMON = {
    "enabled": Setting("bool", "whether it acts"),
    "region": Setting("double[]", "where it acts: [x0, y0, x1, y1], fractions of the canvas (its edges' rate stays)",
                      constraint="0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1"),
}


def force_fields(kind: str) -> dict[str, Setting]:
    """A force kind's parameters by field: FORCE_COMMON and its scene-file keys."""
    own = {key: Setting(_FORCE_TYPES[t][0], f"its {key}, as a scene file's {kind} entry has it",
                        bounds=_FORCE_TYPES[t][1], constraint=f"what a scene file's {kind} takes (docs/SCENES.md)")
           for key, t in KINDS[kind].SCENE_KEYS.items()}
    return {**FORCE_COMMON, **own}


def _force_parameters(scene: Scene) -> dict[str, tuple[Setting, Any]]:
    found = {}
    for named, force in zip(scene.named_forces, scene.config.forces):
        for field, setting in force_fields(force.kind).items():
            if field == "enabled":
                value = bool(named.entry.get("enabled", True))
            elif field == "region":
                value = [float(v) for v in named.entry.get("region", {}).get("rect", (0.0, 0.0, 1.0, 1.0))]
            else:
                value = getattr(force, field)
            if value is None:    # (a key it has no value for: accelerate's angle beside a vector)
                continue
            name = f"forces.{named.name}.{field}"
            found[name] = (replace(setting, name=name), _as_parameter(setting.type, value))
    return found


def _as_parameter(kind: str, value: Any) -> Any:
    """A force's field as a parameter of type ``kind`` holds it."""
    if kind == "double[]":
        return [float(v) for v in value]
    if kind == "int[]":
        return [int(v) for v in value]
    return {"double": float, "int": int, "bool": bool, "string": str}[kind](value)


def _value(element: Emitter | TimedExplosion, field: str) -> Any:
    """A field's value as a parameter holds it (lists, 0 for no repeat, colours flat)."""
    value = getattr(element, field)
    if field == "colors":
        return [int(c) for end in value for c in end]
    if field == "every":
        return 0.0 if value is None else float(value)
    return [float(v) for v in value] if isinstance(value, tuple) else value


def parameters(scene: Scene) -> dict[str, tuple[Setting, Any]]:
    """``KIND.NAME.FIELD`` → (its Setting, named so, its value now), for every element of the scene."""
    found = {}
    for kind, fields in FIELDS.items():
        for element in getattr(scene, kind):
            for field, setting in fields.items():
                name = f"{kind}.{element.name}.{field}"
                found[name] = (replace(setting, name=name), _value(element, field))
    return {**found, **_force_parameters(scene)}


def _entry(element: Emitter | TimedExplosion) -> dict[str, Any]:
    """The element as its scene-file entry (parsed YAML)."""
    if isinstance(element, Emitter):
        entry = {"rect": list(element.rect), "rate": element.rate, "colors": [list(c) for c in element.colors],
                 "speed": list(element.speed), "start": element.start, "stop": element.stop}
    else:
        entry = {"at": element.at, "x": element.x, "y": element.y, "strength": element.strength,
                 "radius": element.radius, "every": element.every}
    return {**{k: v for k, v in entry.items() if v is not None}, "name": element.name, "enabled": element.enabled,
            "follow": element.follow}


def with_parameter(scene: Scene, name: str, value: Any) -> Scene:
    """The scene with the parameter ``KIND.NAME.FIELD`` set to ``value``; ValueError saying what is
    wrong and what is accepted (as for the scene file's entry), and the scene unchanged."""
    kind, element_name, field = (name.split(".") + ["", "", ""])[:3] if name.count(".") == 2 else ("", "", "")
    if kind == "forces":
        return _with_force(scene, name, element_name, field, value)
    if kind not in FIELDS or field not in FIELDS[kind]:
        raise ValueError(f"{name}: no such scene element parameter; accepted: emitters.NAME.("
                         f"{'|'.join(FIELDS['emitters'])}), explosions.NAME.({'|'.join(FIELDS['explosions'])}) "
                         "and forces.NAME.FIELD")
    elements = list(getattr(scene, kind))
    index = next((i for i, e in enumerate(elements) if e.name == element_name), None)
    if index is None:
        raise ValueError(f"{name}: the scene has no {kind[:-1]} {shown(element_name)}; its {kind}: "
                         f"{', '.join(e.name for e in elements) or 'none'}")
    entry, value = _entry(elements[index]), _as_list(value)
    if field == "colors":
        flat = list(value) if isinstance(value, (list, tuple)) else None
        value = [flat[:3], flat[3:]] if flat is not None and len(flat) == 6 else value
    if field == "every" and value == 0:
        entry.pop("every", None)
    else:
        entry[field] = value
    parse = parse_emitter if kind == "emitters" else parse_explosion
    try:
        elements[index] = replace(parse(index, entry), name=element_name)
        changed = replace(scene, **{kind: tuple(elements)})
        check_with_config(changed.config, changed.emitters, changed.explosions)
    except SceneError as exc:
        raise _refused(name, field, exc, f"{kind}[{index}]") from None
    return changed


def _as_list(value: Any) -> Any:
    """A parameter's value, an array as a list (rclpy gives arrays as array.array)."""
    return list(value) if not isinstance(value, (str, bool, int, float)) and hasattr(value, "__len__") else value


def _refused(name: str, field: str, exc: ValueError, where: str) -> ValueError:
    """The scene file's reason for refusing an entry, said of the parameter ``name``."""
    reason = str(exc).replace(f"{where}.", "").replace(f"{where}: ", "")
    return ValueError(f"{name}: {reason.split(': ', 1)[-1] if reason.startswith(field + ': ') else reason}")


def _with_force(scene: Scene, name: str, force_name: str, field: str, value: Any) -> Scene:
    """The scene with field ``field`` of its force ``force_name`` set to ``value`` (its entry read
    again, as the scene file's is)."""
    names = [named.name for named in scene.named_forces]
    if force_name not in names:
        raise ValueError(f"{name}: the scene has no force {shown(force_name)}; its forces: {', '.join(names) or 'none'}")
    index = names.index(force_name)
    kind = scene.config.forces[index].kind
    if field not in force_fields(kind):
        raise ValueError(f"{name}: a {kind} force has no {shown(field)}; its parameters: "
                         f"{', '.join(force_fields(kind))}")
    entry, value = dict(scene.named_forces[index].entry), _as_list(value)
    if field == "region":
        entry["region"] = {**entry.get("region", {}), "rect": value}
    else:
        entry[field] = value
    try:
        force = parse_force(index, entry)
        forces = scene.config.forces[:index] + (force,) + scene.config.forces[index + 1:]
        named = scene.named_forces[:index] + (replace(scene.named_forces[index], entry=entry),) + \
            scene.named_forces[index + 1:]
        return replace(scene.with_config(forces=forces), named_forces=named)
    except ValueError as exc:    # (SceneError, and SimConfig's own checks)
        raise _refused(name, field, exc, f"forces[{index}]") from None
