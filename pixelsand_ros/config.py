"""The simulation's configuration, each field declared once.

Every field of :class:`SimConfig` carries a :class:`Setting` (its dataclass
metadata): what it accepts, what it means, whether it may change on a
running simulation, and whether it is a scene-file key and a node
parameter. The scene parser, the node's parameter table (and with it the
params file and the README's table) and the validation here all read those
settings, so a new field is one declaration.
"""

from __future__ import annotations

import functools
import textwrap
from dataclasses import dataclass, field, fields, replace
from typing import Any, Callable

from .forces import check_forces
from .materials import check_materials
from .model import BORDER_CODES, REPOSE_RANGE, StepConstants, step_constants
from .validate import (GRAVITY_LIMIT, MAX_PIXELS, MAX_SIDE, MAX_SPEED_RANGE, check_bool, check_choice, check_int,
                       check_range, check_vector, show_number, shown)

PRECISIONS = ("float", "rgba8")
#: the backends by name: OpenGL compute, the compiled CPU step, the numpy reference
BACKENDS = ("gl", "cpu", "numpy")
#: what ``backend`` takes: a backend, or auto (GL on a hardware renderer, else the CPU backend)
BACKEND_CHOICES = ("auto",) + BACKENDS
#: most worker threads the CPU backend takes
MAX_THREADS = 256
BORDER_KINDS = tuple(BORDER_CODES)
SIDES = ("left", "right", "top", "bottom")


@dataclass(frozen=True)
class Setting:
    """One setting: its type (as a ROS parameter names types), what it means,
    what it accepts and where it may be set.

    ``bounds`` (numbers) and ``choices`` (strings, or each item of a string
    array) are checked by :meth:`validate` and shown by ``ros2 param
    describe``; ``constraint`` says in words what they cannot (array lengths,
    paths); ``check`` (name, value) → normalised value adds a test of its own.
    ``live``: may change while running. ``scene``: its key path in a scene
    file ("canvas.width"), None if scene files do not set it. ``param``: a
    node parameter. ``details``: what the SimConfig docstring says beyond
    the description.
    """

    type: str
    description: str
    unit: str = ""
    live: bool = True
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    constraint: str = ""
    check: Callable[[str, Any], Any] | None = None
    scene: str | None = None
    param: bool = True
    name: str = ""
    #: more than the one-line description, for the SimConfig docstring only
    details: str = ""

    def validate(self, value: Any, name: str | None = None) -> Any:
        """``value`` normalised (numbers as float, pairs as tuples), or ValueError saying what is
        wrong with it and what is accepted."""
        name = name or self.name
        if self.type.startswith("string") and _has_nul(value):
            raise ValueError(f"{name} must not contain a NUL character, got {shown(value)}")
        if self.type == "int":
            value = check_int(name, value, *self.bounds)
        elif self.type == "double":
            value = check_range(name, value, *self.bounds)
        elif self.type == "bool":
            value = check_bool(name, value)
        elif self.type == "string" and self.choices is not None:
            value = check_choice(name, value, self.choices)
        return value if self.check is None else self.check(name, value)

    def constraints(self) -> str:
        """The accepted values in words, for the descriptor and the docs."""
        parts = []
        if self.bounds is not None:
            low, high = (show_number(b) for b in self.bounds)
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


def _has_nul(value) -> bool:
    """Whether a string, or a string in a list, holds a NUL (a ROS string ends there: what was sent
    would not be what is used)."""
    items = [value] if isinstance(value, str) else value if isinstance(value, (list, tuple)) else []
    return any(isinstance(v, str) and "\0" in v for v in items)


def check_borders(name: str, value) -> tuple[str, str, str, str]:
    """Return 4 border kinds (left, right, top, bottom); one kind means all four."""
    if isinstance(value, str):
        value = (value,)
    try:
        kinds = tuple(value)
    except TypeError:
        raise ValueError(f"{name} must be 1 or 4 kinds (left, right, top, bottom), each one of "
                         f"{', '.join(BORDER_KINDS)}; got {shown(value)}") from None
    if len(kinds) == 1:
        kinds = kinds * 4
    if len(kinds) != 4:
        raise ValueError(f"{name} must be 1 or 4 kinds (left, right, top, bottom), got {len(kinds)}")
    for side, kind in zip(SIDES, kinds):
        check_choice(f"{name} ({side})", kind, BORDER_KINDS)
    return kinds  # type: ignore[return-value]


def _repose_angle(name: str, value: float) -> float:
    if value != 0.0 and not REPOSE_RANGE[0] <= value <= REPOSE_RANGE[1]:
        raise ValueError(f"{name} must be 0 (off) or in [{show_number(REPOSE_RANGE[0])}, "
                         f"{show_number(REPOSE_RANGE[1])}] deg, got {show_number(value)}")
    return value


def _gravity(name: str, value) -> tuple[float, float]:
    return check_vector(name, value, GRAVITY_LIMIT)


def setting(default: Any, *args, **kwargs) -> Any:
    """A SimConfig field with its :class:`Setting`."""
    return field(default=default, metadata={"setting": Setting(*args, **kwargs)})


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines a simulation, validated on construction. The parameters below
    are generated from each field's :class:`Setting` (:func:`_document`)."""

    width: int = setting(320, "int", "canvas width", "px", False, (1, MAX_SIDE), scene="canvas.width")
    height: int = setting(240, "int", "canvas height", "px", False, (1, MAX_SIDE), scene="canvas.height")
    max_speed: float = setting(240.0, "double", "bound on |v|; one step lasts 1/max_speed s", "px/s", False,
                               MAX_SPEED_RANGE, scene="max_speed")
    precision: str = setting("float", "string", "32-bit speed and move, or the original's 8-bit encoding",
                             live=False, choices=PRECISIONS, scene="precision")
    gravity: tuple[float, float] = setting(
        (0.0, 300.0), "double[]", "uniform acceleration [x, y], x right, y down (plus ~/force; taken from ~/imu "
        "instead once it speaks while imu_scale > 0)", "px/s²",
        constraint=f"two numbers, each in [-{show_number(GRAVITY_LIMIT)}, {show_number(GRAVITY_LIMIT)}], also "
                   "with ~/force added", check=_gravity, scene="gravity")
    transfer_ratio: float = setting(0.4, "double", "share of a blocked mover's speed passed to the particle it hits",
                                    bounds=(0.0, 1.0), scene="transfer_ratio")
    seed: int = setting(0, "int", "seed of the tie-break order (same seed and inputs: same frames)", live=False,
                        bounds=(0, 2**63 - 1), scene="seed")
    borders: tuple[str, str, str, str] = setting(
        ("closed",) * 4, "string[]", "left, right, top, bottom (one value: all four sides)", choices=BORDER_KINDS,
        constraint="1 or 4 values", check=check_borders, scene="borders")
    bounce: float = setting(0.5, "double", "factor on the reflected speed at bounce borders", bounds=(0.0, 1.0),
                            scene="bounce")
    backend: str = setting("auto", "string", "auto: OpenGL on a hardware GL renderer, else the compiled CPU backend; "
                           "or gl, cpu, numpy (the reference) by name", live=False, choices=BACKEND_CHOICES)
    threads: int = setting(0, "int", "worker threads of the CPU backend; 0 = every core the process may use",
                           live=False, bounds=(0, MAX_THREADS))
    max_memory: float = setting(0.0, "double", "most memory the backends may take; a larger canvas is refused at "
                                "start; 0 = what the machine has available then", "GiB", live=False,
                                bounds=(0.0, 2.0**20))
    sliding: bool = setting(False, "bool",
                            "granular sliding: blocked sand takes a free move 45° off its own, so it piles",
                            live=False, scene="sliding",
                            details="A particle whose unit move is blocked by a particle may take a free move 45° "
                                    "off it instead (the side first by a per-pixel coin), so sand forms piles "
                                    "whichever way gravity points.")
    resting: bool = setting(False, "bool", "the rest rule: settled sand rests until pushed and costs nothing",
                            live=False, scene="resting",
                            details="A particle pushed into a closed wall or into a resting particle loses the "
                                    "speed component into it (only where sliding would find neither move 45° off "
                                    "it free either). One so pressed and left with at most one 8-bit speed code "
                                    "(max_speed/127) rests: its speed is zeroed and it does not move, while its "
                                    "supports take every speed it is given. Resting particles are solid, so a "
                                    "settled pile is a fixed point until something pushes it; explosions wake what "
                                    "they push; particles a force holds (the hold phase) rest.")
    repose_angle: float = setting(
        0.0, "double", "the sand's angle of repose: heaps, slopes and walls shed sand steeper than it; 0 = off "
        "(sliding alone: 45° for sand that arrives slowly)", "deg", live=False,
        bounds=(0.0, REPOSE_RANGE[1]), check=_repose_angle,
        constraint=f"0 (off) or at least {show_number(REPOSE_RANGE[0])}; needs sliding and resting",
        scene="repose_angle",
        details="A particle whose move along an axis is blocked, with both moves 45° off it blocked too, steps "
                "sideways (the side first by the sliding coin) where the surface beside it falls away more "
                "steeply than the angle within model.REPOSE_WINDOW pixels; the supports and walls do not hold "
                "such a particle, nor one that a pixel 45° off its move would not hold (empty, or a particle "
                "that is not resting: sand beside flowing sand flows), so it does not rest. Only occupancy and "
                "rest flags are read (model.repose_depths), so the rule is the same integers on every backend. "
                "Under gravity off the grid's axes it reads slopes in gravity's frame (materials.leaning): a "
                "move along gravity's major axis sheds toward the side gravity leans to past the angle less the "
                "tilt, toward the other past the angle plus it; a move with gravity does not turn against it; "
                "only a support along the major axis rests a grain, and lands it. Heaps take the angle while "
                "gravity is turned off the axes by no more than the angle (docs/ACCURACY.md, Granular "
                "behaviour).")
    walls: bool = setting(False, "bool", "the wall rule: cells set as walls block sand", live=False, param=False,
                          details="Compiles in the rule for walls inside the canvas (Simulation.set_walls, a "
                                  "scene's walls: image, the node's ~/walls map); a scene with walls: sets it. A "
                                  "speed component into a wall cell is taken as a closed border takes it, except "
                                  "that with sliding, where a cell 45° off it is free (a slope), the move is blocked "
                                  "and slides as off a particle. Walls are not particles and never move.")
    skip_idle: bool = setting(True, "bool", "leave out what cannot change (never changes the result)", live=False,
                              param=False,
                              details="GL and CPU backends: run the step only where a particle that is not resting "
                                      "is near (GL: tiles of 16x8 px; CPU: cells of 4 px of a row, within two "
                                      "pixels, 18 with an angle of repose), so with resting a settled pile costs "
                                      "nothing, and a step with nothing to do is left out whole. Off is for "
                                      "measuring what it saves.")
    #: forces beyond gravity and explosions (pixelsand_ros.forces): only the kinds listed are compiled in
    forces: tuple = ()
    #: sands of other angles of repose beside the base sand's (pixelsand_ros.materials.Material)
    materials: tuple = ()

    def __post_init__(self) -> None:
        for name, spec in settings().items():    # frozen: normalise in place once
            object.__setattr__(self, name, spec.validate(getattr(self, name)))
        if self.width * self.height > MAX_PIXELS:
            raise ValueError(f"width*height must be at most {MAX_PIXELS}, got {self.width * self.height}")
        check_forces(self.forces)
        check_materials(self.materials, self.repose_angle)
        if self.repose_angle and not (self.sliding and self.resting):
            raise ValueError(f"repose_angle {show_number(self.repose_angle)} needs sliding: true and resting: true "
                             "(the angle is the one sliding sand comes to rest at); set both or repose_angle 0")

    @property
    def step_constants(self) -> StepConstants:
        """The numbers every backend's step derives from ``max_speed``."""
        return step_constants(self.max_speed)


#: what the SimConfig docstring says of its fields that are no settings
_OTHER_FIELDS = {"forces": ("tuple", "Forces beyond gravity and explosions (:mod:`pixelsand_ros.forces`); only the "
                            "kinds listed are compiled in, each kind up to its own limit "
                            "(``pixelsand_ros.forces.limits()``), applied in the order given within a kind."),
                 "materials": ("tuple", "Up to three sands with angles of repose of their own beside the base sand's "
                               "``repose_angle`` (:class:`pixelsand_ros.materials.Material`); a particle carries "
                               "its material in its alpha.")}


def _document(cls: type) -> None:
    """Append a numpy-style Parameters section, made from the settings, to ``cls``'s docstring."""
    lines = ["", "    Parameters", "    ----------"]
    for name, spec in settings().items():
        text = spec.description[0].upper() + spec.description[1:]
        text = f"{text}. {spec.details}" if spec.details else f"{text}."
        accepted = spec.constraints().replace("read-only: fixed at start", "").strip("; ")
        text += (f" Accepts {accepted}." if accepted else "") + (" Live: Simulation.configure changes it."
                                                                 if spec.live else "")
        lines += [f"    {name} : {spec.type}",
                  *textwrap.wrap(text, 96, initial_indent=" " * 8, subsequent_indent=" " * 8)]
    for name, (kind, text) in _OTHER_FIELDS.items():
        lines += [f"    {name} : {kind}", *textwrap.wrap(text, 96, initial_indent=" " * 8, subsequent_indent=" " * 8)]
    cls.__doc__ = cls.__doc__.rstrip() + "\n" + "\n".join(lines) + "\n    "


@functools.lru_cache(maxsize=None)
def settings() -> dict[str, Setting]:
    """Each SimConfig field's Setting, named after the field, in field order."""
    return {f.name: replace(f.metadata["setting"], name=f.name) for f in fields(SimConfig) if "setting" in f.metadata}


_document(SimConfig)
