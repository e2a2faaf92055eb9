"""Forces beyond gravity and explosions, as part of a configuration.

The registry: :data:`FAMILIES` lists how each kind of force runs (its
module's :class:`~pixelsand_ros.forces.base.Family`: per-step records, GLSL
function per phase, numpy update, compiled rule), found in the modules of
this package and put in the order they run (``Family.order``); :data:`KINDS`
the force dataclasses by their scene-file name. The simulation, every
backend and the scene parser loop over these; a kind a configuration does not
use is not compiled in. A new force is one module here (its dataclass, its
family and its compiled rule), its GLSL file ``shaders/forces/<name>.glsl``
and its tests: nothing else names it.
"""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np

from ..validate import shown
from .base import NO_REGION, PHASES, Family, Region, StepClock, Timed
from .collect import nearest_target
from .field import field_ticks
from .noise_wind import gradient_noise


def _registry() -> tuple[Family, ...]:
    """One instance of every family defined in this package's modules, in ascending order."""
    found: list[Family] = []
    for module_info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{module_info.name}")
        found += [cls() for cls in vars(module).values()
                  if isinstance(cls, type) and issubclass(cls, Family) and cls.__module__ == module.__name__
                  and cls.name]
    found.sort(key=lambda family: family.order)
    for a, b in zip(found, found[1:]):
        if a.order == b.order:    # their relative order would be an accident of file names
            raise RuntimeError(f"force families {a.name} and {b.name} share order {a.order}")
    return tuple(found)


#: every force family, in the order their phases run within a step (Family.order)
FAMILIES: tuple[Family, ...] = _registry()
#: force dataclasses by their scene-file kind
KINDS: dict[str, type] = {cls.kind: cls for family in FAMILIES for cls in family.kinds}
globals().update({cls.__name__: cls for cls in KINDS.values()})    # pixelsand_ros.forces.<Kind>


def active_families(forces) -> list[tuple[Family, list]]:
    """(family, its forces in configuration order) for each family a configuration uses."""
    return [(family, members) for family in FAMILIES if (members := family.members(forces))]


def same_build(old, new, width: int, height: int, seed: int) -> bool:
    """Whether a backend built for forces ``old`` runs forces ``new`` as one built for them would:
    the same kinds in the same order, the same GLSL defines and coin, the same static field
    layers; then only their per-step records differ (the simulation makes those each step)."""
    if [f.kind for f in old] != [f.kind for f in new]:
        return False
    for (family, a), (_, b) in zip(active_families(old), active_families(new)):
        if family.defines(a) != family.defines(b) or family.uses_coin(a) != family.uses_coin(b):
            return False
        if family.layered and a != b and any(not np.array_equal(x, y) for x, y in zip(
                family.field_layers(a, width, height, seed), family.field_layers(b, width, height, seed))):
            return False
    return True


def limits() -> str:
    """How many forces of each kind (and family) a configuration may hold, in words."""
    parts = [f"{kind} up to {cls.MAX_COUNT}" for kind, cls in KINDS.items()]
    parts += [f"{' and '.join(cls.kind for cls in family.kinds)} up to {family.max_members} together"
              for family in FAMILIES if family.max_members is not None]
    return ", ".join(parts)


def check_forces(forces) -> None:
    """ValueError unless ``forces`` is a sequence of force objects within :func:`limits`."""
    try:
        kinds = [getattr(f, "kind", None) for f in forces]
    except TypeError:
        raise ValueError(f"forces must be a sequence of pixelsand_ros.forces objects, got {shown(forces)}") from None
    over = [k for k in set(kinds) if k in KINDS and kinds.count(k) > KINDS[k].MAX_COUNT]
    over += [" + ".join(cls.kind for cls in family.kinds) for family in FAMILIES
             if family.max_members is not None and len(family.members(forces)) > family.max_members]
    if None in kinds or any(k not in KINDS for k in kinds) or over:
        raise ValueError(f"forces must be pixelsand_ros.forces objects, {limits()}; got {kinds}")


__all__ = ["Family", "FAMILIES", "KINDS", "NO_REGION", "PHASES", "Region", "StepClock", "Timed",
           "active_families", "check_forces", "field_ticks", "same_build", "gradient_noise", "limits", "nearest_target",
           *(cls.__name__ for cls in KINDS.values())]
