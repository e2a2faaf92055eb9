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
from ..model import REPOSE_WINDOW, depth, lean
from .interface import StepBatch, StepParams

FAMILY_BY_NAME = {family.name: family for family in FAMILIES}
#: pixels around a particle that is not resting that a step may change (its pushes reach one, the
#: supports it reads another)
REACH = 2


def reach(cfg: SimConfig) -> int:
    """:data:`REACH` for a configuration: with an angle of repose, a resting particle reads the
    occupancy up to REPOSE_WINDOW pixels sideways and the last depth (at most one more) along its
    move, which a particle a pixel beyond may change. (Under gravity off the grid's axes the
    threshold on the side it does not lean to is steeper and may read deeper: :func:`reach_along`.)"""
    return REPOSE_WINDOW + 2 if cfg.repose_angle else REACH


def steepest(cfg: SimConfig) -> float:
    """The steepest angle of repose of a configuration's sand (degrees; 0 without the rule)."""
    return max((cfg.repose_angle, *(m.repose_angle for m in cfg.materials))) if cfg.repose_angle else 0.0


def reach_along(steepest_angle: float, tilt: float) -> int:
    """The reach along gravity's major axis (px) of the angle of repose under gravity tilted ``tilt``:
    :func:`reach`'s, or, where its steepest tilted threshold (``steepest_angle`` + tilt,
    model.tilted_depths: past about 47°) reads deeper than that covers, as deep and a pixel more. A step
    under such gravity must reach that far there (the backends' masks and tile lists do)."""
    return max(REPOSE_WINDOW + 2, depth(REPOSE_WINDOW, steepest_angle + tilt) + 1)


def step_reach(cfg: SimConfig, gravity) -> tuple[int, int]:
    """How far (rows, columns: px) a step under ``gravity`` may change sand around a particle that is not
    resting: :func:`reach` both ways, or farther along gravity's major axis where its angle of repose reads
    deeper there (:func:`reach_along`). What both skipping backends spread their busy cells and tiles by."""
    base = reach(cfg)
    angle = steepest(cfg)
    off_axis = lean(gravity) if angle else None
    if off_axis is None or not off_axis.sign:
        return base, base
    along = reach_along(angle, off_axis.tilt)
    return (along, base) if off_axis.major == 1 else (base, along)


def forces_key(p: StepParams, reposing: bool = False) -> tuple[tuple, tuple]:
    """What a settled region's fixed point depends on, as (uniform, other): the
    forces of a step's force phase (scan order, salt and transfer ratio only
    matter where something moves). A resting particle has no speed, so of
    gravity alone only the sign of each component matters: the support rule
    takes what points into a support, whatever its size, and a zero
    increment (8-bit steps between carried codes) changes nothing at all;
    but with an angle of repose (``reposing``) under gravity off the grid's axes,
    its direction too (materials.leaning; how far such a step reaches is
    :func:`step_reach`'s)."""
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
