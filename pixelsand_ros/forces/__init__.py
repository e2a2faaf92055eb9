"""Forces beyond gravity and explosions, as part of a configuration.

The registry: :data:`FAMILIES` lists how each kind of force runs (its
module's :class:`~pixelsand_ros.forces.base.Family`: per-step records, GLSL
snippet and defines, numpy update, compiled rule), and :data:`KINDS` the
force dataclasses by their scene-file name. The simulation, every backend
and the scene parser loop over these; a kind a configuration does not use is
not compiled in. A new force is one module here (its dataclass, its family
and its compiled rule), its GLSL file in ``shaders/forces/``, an entry
below, and its tests.
"""

from __future__ import annotations

from .accelerate import Accelerate, AccelerateFamily
from .base import NO_REGION, PHASES, Family, Region, StepClock, Timed
from .collect import Collect, nearest_target
from .color_sort import ColorSort, ColorSortFamily
from .field import FieldFamily, field_ticks
from .noise_wind import MAX_FIELDS, NoiseWind, gradient_noise
from .pin import Pin, PinFamily

#: in the order their phases run within a step (within "add": accelerations, then fields)
FAMILIES: tuple[Family, ...] = (ColorSortFamily(), AccelerateFamily(), FieldFamily(), PinFamily())
#: force dataclasses by their scene-file kind
KINDS: dict[str, type] = {cls.kind: cls for family in FAMILIES for cls in family.kinds}
#: how many of each kind a configuration may hold
MAX_PER_KIND = {kind: cls.MAX_COUNT for kind, cls in KINDS.items()}
#: kinds that act through a static field (one layer of the field texture each)
FIELD_KINDS = tuple(cls.kind for cls in FieldFamily.kinds)


def active_families(forces) -> list[tuple[Family, list]]:
    """(family, its forces in configuration order) for each family a configuration uses."""
    return [(family, members) for family in FAMILIES if (members := family.members(forces))]


__all__ = ["Accelerate", "Collect", "ColorSort", "Family", "FAMILIES", "FIELD_KINDS", "KINDS", "MAX_FIELDS",
           "MAX_PER_KIND", "NO_REGION", "NoiseWind", "PHASES", "Pin", "Region", "StepClock", "Timed",
           "active_families", "field_ticks", "gradient_noise", "nearest_target"]
