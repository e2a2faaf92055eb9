"""Materials: sand of several angles of repose side by side (SimConfig.materials).

A scene's base sand has ``repose_angle``; up to :data:`MAX_EXTRA` more materials each have an angle
of their own. A particle carries its material in its alpha, which moves with its colour on every
backend at no cost: material i is alpha 255 − i (the base sand, 0, is 255), so the picture looks
the same. Which particles are of which material: those whose colour lies in a material's box of
colours (``colors``: two RGB ends, inclusive, as an emitter's), those a scene's region names (in
its initial image), and those an emitter with ``material:`` places.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import REPOSE_RANGE, REPOSE_WINDOW, RING, lean, repose_depths, tilted_depths
from .validate import check_range, shown

#: materials a scene may list besides its base sand (4 in all)
MAX_EXTRA = 3


@dataclass(frozen=True)
class Material:
    """A sand of its own: its name, its angle of repose (degrees) and, optionally, the box of colours
    (two RGB ends, inclusive) that are of it wherever they appear."""

    name: str
    repose_angle: float
    colors: tuple[tuple[int, int, int], tuple[int, int, int]] | None = None

    def __post_init__(self) -> None:
        angle = check_range(f"material {self.name!r}: repose_angle", self.repose_angle, *REPOSE_RANGE)
        object.__setattr__(self, "repose_angle", angle)
        if self.colors is not None:
            ends = np.asarray(self.colors)
            if ends.shape != (2, 3) or not np.isin(ends.dtype.kind, ("i", "u")) or (ends < 0).any() \
                    or (ends > 255).any():
                raise ValueError(f"material {self.name!r}: colors must be two RGB ends, each three integers "
                                 f"in [0, 255], got {shown(self.colors)}")
            object.__setattr__(self, "colors", tuple(tuple(int(c) for c in end) for end in ends))


def check_materials(materials: tuple, repose_angle: float) -> None:
    """ValueError unless ``materials`` are at most MAX_EXTRA Materials with distinct names beside a
    base sand that has an angle of repose."""
    if not materials:
        return
    if not repose_angle:
        raise ValueError("materials need repose_angle: the base sand's angle (the materials are the others)")
    if len(materials) > MAX_EXTRA:
        raise ValueError(f"at most {MAX_EXTRA} materials besides the base sand, got {len(materials)}")
    if not all(isinstance(m, Material) for m in materials):
        raise ValueError(f"materials must be Material entries, got {shown(materials)}")
    names = [m.name for m in materials]
    if len(set(names)) != len(names):
        raise ValueError(f"material names must be distinct, got {', '.join(names)}")


def alpha(index: int) -> int:
    """The alpha that marks material ``index`` (0: the base sand)."""
    return 255 - index


def indices(alphas: np.ndarray, count: int) -> np.ndarray:
    """Each particle's material from its alpha, with ``count`` materials in all (any alpha that names
    none is the base sand's): the rule every backend applies."""
    index = 255 - alphas.astype(np.int64)
    return np.where(index < count, index, 0)


def leaning(repose_angle: float, materials: tuple, gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each step's gravity increment (``gravity``, Nx2), what the angle of repose reads of it off the
    grid's axes, as the compiled step and the shaders take it: (lean, Nx3 int64: the sign gravity leans
    with (0: along an axis, or no angle of repose), the ring index of its major axis's direction, that
    axis; tilted, Nx2xMxK: model.tilted_depths of the base sand and of each material for j from 2;
    first, Nx2xM: for j = 1)."""
    count = 1 + len(materials) if repose_angle else 0
    lean_rows = np.zeros((len(gravity), 3), np.int64)
    tilted = np.zeros((len(gravity), 2, count, REPOSE_WINDOW - 1), np.int64)
    first = np.zeros((len(gravity), 2, count), np.int64)
    if not repose_angle:
        return lean_rows, tilted, first
    for row in np.unique(np.asarray(gravity), axis=0):
        steps = (np.asarray(gravity) == row).all(axis=1)
        tilt = lean(row)
        if not tilt.sign:
            continue
        down = RING.index((0, int(np.sign(row[1]))) if tilt.major else (int(np.sign(row[0])), 0))
        angles = (repose_angle, *(m.repose_angle for m in materials))
        table = np.array([tilted_depths(a, tilt.tilt) for a in angles], np.int64).transpose(1, 0, 2)    # 2xMxW
        lean_rows[steps] = (tilt.sign, down, tilt.major)
        tilted[steps], first[steps] = table[..., 1:], table[..., 0]
    return lean_rows, tilted, first


def depth_table(repose_angle: float, materials: tuple) -> np.ndarray:
    """model.repose_depths of the base sand and of each material, one row each (int64); no rows
    without an angle of repose."""
    if not repose_angle:
        return np.zeros((0, 0), np.int64)
    return np.array([repose_depths(a) for a in (repose_angle, *(m.repose_angle for m in materials))], np.int64)


def classify(rgba: np.ndarray, materials: tuple) -> np.ndarray:
    """``rgba`` with each particle's alpha marking its material by colour: the first material whose box
    holds its colour; the base sand where none does. A particle whose alpha already marks a material
    (a region, an emitter's) keeps it. Returns ``rgba`` itself without materials."""
    if not materials:
        return rgba
    out = np.array(rgba, np.uint8)
    filled = out[..., 3] > 0
    marked = filled & (out[..., 3] >= alpha(len(materials))) & (out[..., 3] < 255)
    todo = filled & ~marked
    out[todo, 3] = 255
    rgb = out[..., :3]
    for i, m in reversed(list(enumerate(materials, start=1))):    # the first listed wins
        if m.colors is None:
            continue
        lo, hi = np.minimum(*m.colors), np.maximum(*m.colors)
        inside = todo & (rgb >= lo).all(axis=-1) & (rgb <= hi).all(axis=-1)
        out[inside, 3] = alpha(i)
    return out
