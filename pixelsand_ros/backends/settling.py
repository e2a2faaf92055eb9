"""When a settled region stays settled: what its fixed point depends on in a
step's forces. The backends that leave settled regions out (GL's tiles, the
compiled CPU backend's rows) decide by these."""

from __future__ import annotations

import numpy as np

from ..forces import FAMILIES
from .interface import StepParams

FAMILY_BY_NAME = {family.name: family for family in FAMILIES}


def forces_key(p: StepParams) -> tuple[tuple, tuple]:
    """What a settled region's fixed point depends on, as (uniform, other): the
    forces of a step's force phase (scan order, salt and transfer ratio only
    matter where something moves). A resting particle has no speed, so of
    gravity alone only the sign of each component matters: the support rule
    takes what points into a support, whatever its size, and a zero
    increment (8-bit steps between carried codes) changes nothing at all."""
    keys = {name: FAMILY_BY_NAME[name].settle_key(records, p.salt) for name, records in p.forces.items()}
    adding = tuple(keys[name] for name in keys if FAMILY_BY_NAME[name].adds_to_gravity)
    uniform = (tuple(p.gravity.tolist()), adding) if adding else tuple(np.sign(p.gravity).tolist())
    others = tuple((name, key) for name, key in keys.items() if not FAMILY_BY_NAME[name].adds_to_gravity)
    return uniform, (others, tuple(p.borders), p.bounce)


def neutral(uniform: tuple) -> bool:
    return uniform == (0.0, 0.0) or uniform == (0, 0)


def leaves_settled(key: tuple[tuple, tuple], last: tuple[tuple, tuple] | None) -> bool:
    """Whether a step with forces ``key`` leaves a region settled under ``last`` as it is."""
    return last is not None and key[1] == last[1] and (neutral(key[0]) or key[0] == last[0])


def settled_under(key: tuple[tuple, tuple], last: tuple[tuple, tuple] | None) -> tuple[tuple, tuple]:
    """What a region is settled under after a step with forces ``key`` (a neutral uniform force
    keeps the last one's)."""
    return key if last is None or not neutral(key[0]) else (last[0], key[1])
