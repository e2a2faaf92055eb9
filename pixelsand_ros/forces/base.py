"""What every force shares: its region and lifetime, the per-step clock it
reads, and the :class:`Family` interface through which the backends, the
simulation and the scene parser run a kind of force without knowing it.

A force acts inside its region (a rectangle in fractions of the canvas whose
edges may move at a rate per second, clamped to the canvas) and during its
lifetime (from ``start`` for ``duration`` simulated seconds; None: forever;
0: one step).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from ..validate import check_range, shown

#: the phases of the force step, in the order they run: the original's (set, multiply, add; gravity
#: comes between multiply and add), then hold (after walls and the clamp). Declared here only.
PHASES = ("set", "multiply", "add", "hold")


@dataclass(frozen=True)
class Region:
    """x0, y0, x1, y1 as fractions of the canvas; ``rate``: how fast each edge moves, per second."""

    rect: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0)
    rate: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not all(isinstance(v, (tuple, list)) and len(v) == 4 for v in (self.rect, self.rate)):
            raise ValueError(f"region rect and rate must be 4 numbers each (x0, y0, x1, y1), got "
                             f"{shown(self.rect)} and {shown(self.rate)}")
        for i, v in enumerate(self.rect):
            check_range(f"region rect[{i}]", v, 0.0, 1.0)
        for i, v in enumerate(self.rate):
            check_range(f"region rate[{i}]", v, -100.0, 100.0)
        if self.rect[0] >= self.rect[2] or self.rect[1] >= self.rect[3]:
            raise ValueError(f"region rect must have x0 < x1 and y0 < y1, got {self.rect}")

    def pixels(self, t: float, width: int, height: int) -> tuple[int, int, int, int]:
        """The region at time t in pixels, end exclusive (empty if it has closed)."""
        edges = [min(1.0, max(0.0, e + r * t)) for e, r in zip(self.rect, self.rate)]
        x0, x1 = round(edges[0] * width), round(edges[2] * width)
        y0, y1 = round(edges[1] * height), round(edges[3] * height)
        return (x0, y0, max(x0, x1), max(y0, y1))


#: the region of a force that does not act (x0, y0, x1, y1: empty)
NO_REGION = (0, 0, 0, 0)


class Timed:
    """A strength, a region and a lifetime. Each force dataclass declares the
    fields (strength, region, start, duration) and, for scene files, the keys
    of its own (``SCENE_KEYS``: key → schema type) and how to build itself
    from them (``from_scene``)."""

    kind: ClassVar[str] = ""
    #: scene-file keys of this kind besides kind, region, start and duration
    SCENE_KEYS: ClassVar[dict[str, str]] = {}
    #: at most this many per configuration
    MAX_COUNT: ClassVar[int] = 1

    def _check_common(self) -> None:
        check_range(f"{self.kind} strength", self.strength, 0.0, 1e9)
        check_range(f"{self.kind} start", self.start, 0.0, 1e9)
        if self.duration is not None:
            check_range(f"{self.kind} duration", self.duration, 0.0, 1e9)

    def active(self, t: float, dt: float) -> bool:
        """Whether it acts in the step that starts at time t."""
        if t + 1e-12 < self.start:
            return False
        if self.duration is None:
            return True
        return t < self.start + max(self.duration, dt * 0.5)

    def region_at(self, t: float, dt: float, width: int, height: int) -> tuple[int, int, int, int]:
        """Its region in pixels for the step that starts at time t; empty when it does not act."""
        return self.region.pixels(t, width, height) if self.active(t, dt) else NO_REGION

    def relative_to(self, folder) -> "Timed":
        """The force with the file paths it names taken relative to ``folder`` (a scene file's)."""
        return self

    def files(self) -> dict[str, str]:
        """The image files it reads, by its scene-file key (none but built-in images: {})."""
        return {}

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "Timed":
        """The force from a scene-file entry (keys checked against SCENE_KEYS);
        ``life`` holds its region, start and duration."""
        raise NotImplementedError


@dataclass(frozen=True)
class StepClock:
    """What a family needs to make a step's records: the step's start time
    and length, its index (``step``, from 0 at construction), the canvas, the precision, and the simulation's
    rgba8 carry of sub-code accelerations (``increment(accel, key)``: this
    step's speed increment of an acceleration, its carry kept under ``key``)."""

    t: float
    dt: float
    step: int
    width: int
    height: int
    max_speed: float
    rgba8: bool
    increment: Callable[[tuple[float, float], Any], np.ndarray]

    def region(self, force: Timed) -> tuple[int, int, int, int]:
        return force.region_at(self.t, self.dt, self.width, self.height)


class Family:
    """One kind of force (or several sharing one mechanism) as every backend
    runs it. A family is one module of this package and one GLSL file,
    ``shaders/forces/<name>.glsl``, linked by :attr:`name`; the registry
    (:data:`pixelsand_ros.forces.FAMILIES`) finds it, so nothing outside
    those two files names it.

    - its per-step inputs (:meth:`records`), made once by the simulation;
    - the phases it takes part in: the keys of :attr:`compiled_rules`, a
      subset of :data:`PHASES`. For each one its GLSL file defines
      ``SVEC2 <name>_<phase>(ivec2 p, uvec4 c, SVEC2 v)`` (the speed after
      it; hold: ``bool <name>_hold(ivec2 p, uvec4 c)``, whether it holds the
      particle still), with the uniforms :meth:`set_uniforms` sets and the
      #defines :meth:`defines` gives;
    - the numpy reference: ``reference_<phase>``;
    - the compiled CPU step: its records packed for a batch of steps
      (:meth:`pack`, into its own ``Pack`` record type) and one compiled rule
      per phase (``compiled_rules``), called once a band with ``(pack, k,
      band)``: the pack, the step's index in the batch and the band's
      particles (``backends.cpu.forcing.Particles``). A speed rule changes
      ``band.speed`` in place, a hold rule sets ``band.held``. It loops over
      the band's particles itself::

          for y in range(band.y0, band.y1):
              for j in range(band.counts[y]):
                  x = band.columns[y, j]

      and tests them with scalars only (``compiled.in_region``): a compiled
      call that passes an array counts its references, per call.

    What else it needs it declares here, and each backend provides it:
    static field layers (:attr:`layered`, :meth:`field_layers`: the
    reference's ``b.layers[name]``, GL's image unit ``<name>_layers``, the
    CPU pack's ``layers``), the per-pixel coin (:meth:`uses_coin`: GLSL's
    ``pixel_coin(p)``; the CPU band's and the reference's ``salt``), how many
    of its kinds a configuration may hold together (:attr:`max_members`).

    All three backends use the same float32 operations in the same order.
    Within each phase the families run in ascending :attr:`order`: float sums
    do not commute, so that order is part of the model (changing it changes
    the bytes of every scene with both families), and the registry refuses
    two families of one order. A family with no force in a configuration is
    left out entirely."""

    #: its key in StepParams.forces, its GLSL file's name and the prefix of its GLSL functions
    name: ClassVar[str] = ""
    #: where it runs among the families within a phase (ascending; see the class docstring)
    order: ClassVar[int] = 0
    #: the force dataclasses it runs
    kinds: ClassVar[tuple[type, ...]] = ()
    #: its records for the compiled step (a NamedTuple of arrays, :meth:`pack`)
    Pack: ClassVar[type] = tuple
    #: phase -> its compiled per-particle rule (pixelsand_ros.compiled.jit); its keys are its phases
    compiled_rules: ClassVar[dict[str, Callable]] = {}
    #: it reads static HxWx4 float32 field layers (:meth:`field_layers`)
    layered: ClassVar[bool] = False
    #: at most this many of its kinds together in a configuration (None: only each kind's MAX_COUNT)
    max_members: ClassVar[int | None] = None
    #: its speed increments add to gravity's, so a settled tile depends on their values, not their signs
    adds_to_gravity: ClassVar[bool] = False

    @property
    def phases(self) -> tuple[str, ...]:
        """The phases it takes part in, in the order they run."""
        return tuple(phase for phase in PHASES if phase in self.compiled_rules)

    def uses_coin(self, forces: list) -> bool:
        """Whether its rules read the per-pixel coin (model.pixel_coin) with these forces."""
        return False

    def members(self, forces) -> list:
        """The forces of a configuration it runs, in configuration order."""
        return [f for f in forces if isinstance(f, self.kinds)]

    def records(self, forces: list, clock: StepClock) -> tuple:
        """This step's inputs, one record per force."""
        raise NotImplementedError

    def defines(self, forces: list) -> dict[str, object]:
        """GLSL defines of a configuration with these forces (never empty)."""
        raise NotImplementedError

    def set_uniforms(self, set_uniform: Callable[[str, object], None], records: tuple, rgba8: bool) -> None:
        """Hand a step's records to the GLSL (``set_uniform(name, value)``)."""
        raise NotImplementedError

    def settle_key(self, records: tuple, salt: int) -> tuple:
        """What a settled tile's fixed point depends on in these records."""
        return records

    def field_layers(self, forces: list, width: int, height: int, seed: int) -> list[np.ndarray]:
        """Static HxWx4 float32 fields a :attr:`layered` family reads (one texture layer each)."""
        return []

    def pack(self, steps: Sequence[tuple], rgba8: bool, layers: np.ndarray) -> tuple:
        """The records of consecutive steps (one tuple of records per step) as the compiled step
        reads them: typed arrays whose first axis is the step in the batch, in this family's
        ``Pack`` record; ``layers`` are its static fields stacked (:meth:`field_layers`)."""
        raise NotImplementedError

    # the numpy reference, one per phase: vx, vy in, vx, vy out (hold: the mask of particles held
    # still, or None); ``b`` is the reference backend (its ``layers[name]``, ``arith``, ``in_region``)
    def reference_set(self, b, records: tuple, vx, vy, salt: int):
        return vx, vy

    def reference_multiply(self, b, records: tuple, vx, vy, salt: int):
        return vx, vy

    def reference_add(self, b, records: tuple, vx, vy, salt: int):
        return vx, vy

    def reference_hold(self, b, records: tuple):
        return None


def array_uniform(values: list) -> object:
    """A uniform array's value as moderngl takes it: a one-element array bare."""
    return values[0] if len(values) == 1 else values
