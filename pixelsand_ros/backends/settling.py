"""What a step may leave out, for the backends that skip settled regions (GL's
tiles, the compiled CPU backend's cells).

The rule: nothing changes where no particle that is not resting lies within
:data:`REACH` pixels (rows and columns), as long as the forces a settled
region's fixed point depends on (:func:`forces_key`) stay as they were; a
region stops running only once both buffers of the ping-pong pair hold its
settled content. A particle moves at most a pixel a step, and only one that
is not resting moves, pushes, or takes a support away (read a pixel off);
the second pixel is the support of a support. Each backend applies the rule
at its own grain (GL: tiles of a workgroup, whose two passes read a pixel's
ring; the CPU backend: cells of a row, cpu/cells.py)."""

from __future__ import annotations

import numpy as np

from ..config import SimConfig
from ..forces import FAMILIES
from ..model import REPOSE_WINDOW, lean
from .interface import StepBatch, StepParams

FAMILY_BY_NAME = {family.name: family for family in FAMILIES}
#: pixels around a particle that is not resting that a step may change (its pushes reach one, the
#: supports it reads another)
REACH = 2


def reach(cfg: SimConfig) -> int:
    """:data:`REACH` for a configuration: with an angle of repose, a resting particle reads the
    occupancy up to REPOSE_WINDOW pixels sideways and the last depth (at most one more) along its
    move, which a particle a pixel beyond may change."""
    return REPOSE_WINDOW + 2 if cfg.repose_angle else REACH


def forces_key(p: StepParams, reposing: bool = False) -> tuple[tuple, tuple]:
    """What a settled region's fixed point depends on, as (uniform, other): the
    forces of a step's force phase (scan order, salt and transfer ratio only
    matter where something moves). A resting particle has no speed, so of
    gravity alone only the sign of each component matters: the support rule
    takes what points into a support, whatever its size, and a zero
    increment (8-bit steps between carried codes) changes nothing at all;
    but with an angle of repose (``reposing``) under gravity off the grid's
    axes, its direction too (materials.leaning)."""
    keys = {name: FAMILY_BY_NAME[name].settle_key(records, p.salt) for name, records in p.forces.items()}
    adding = tuple(keys[name] for name in keys if FAMILY_BY_NAME[name].adds_to_gravity)
    leans = reposing and lean(p.gravity).sign != 0
    uniform = (tuple(p.gravity.tolist()), adding) if adding else \
        tuple(p.gravity.tolist()) if leans else tuple(np.sign(p.gravity).tolist())
    others = tuple((name, key) for name, key in keys.items() if not FAMILY_BY_NAME[name].adds_to_gravity)
    return uniform, (others, tuple(p.borders), p.bounce)


def forces_keys(batch: StepBatch, reposing: bool = False) -> list[tuple[tuple, tuple]]:
    """:func:`forces_key` of each step of a batch; with gravity alone, without making the steps."""
    if batch.forces or (reposing and (batch.gravity != 0).all(axis=1).any()):    # (model.lean: leaning gravity)
        return [forces_key(p, reposing) for p in batch]
    others = ((), tuple(batch.borders), batch.bounce)
    signs = np.sign(batch.gravity)
    if (signs == signs[0]).all():
        return [(tuple(signs[0].tolist()), others)] * len(batch)
    return [(tuple(row), others) for row in signs.tolist()]


def neutral(uniform: tuple) -> bool:
    return uniform == (0.0, 0.0) or uniform == (0, 0)


def leaves_settled(key: tuple[tuple, tuple], last: tuple[tuple, tuple] | None) -> bool:
    """Whether a step with forces ``key`` leaves a region settled under ``last`` as it is."""
    return last is not None and key[1] == last[1] and (neutral(key[0]) or key[0] == last[0])


def settled_under(key: tuple[tuple, tuple], last: tuple[tuple, tuple] | None) -> tuple[tuple, tuple]:
    """What a region is settled under after a step with forces ``key`` (a neutral uniform force
    keeps the last one's)."""
    return key if last is None or not neutral(key[0]) else (last[0], key[1])
