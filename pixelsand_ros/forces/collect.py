"""Collect to image: sand flows to the nearest part of a target picture and fills it."""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from ..images import resolve_image
from ..validate import check_finite, check_range
from .base import Region, Timed
from .noise_wind import MAX_FIELDS


def nearest_target(inside: np.ndarray) -> np.ndarray:
    """HxWx2 (x, y) of the nearest pixel of ``inside`` to every pixel, exactly
    (Euclidean; scipy's distance transform). Pixels of ``inside`` are their own."""
    from scipy import ndimage    # (here: scipy.ndimage takes a start ~0.1 s to import, and most scenes need none)
    _, (ys, xs) = ndimage.distance_transform_edt(~inside, return_indices=True)
    return np.stack([xs, ys], -1)


def _toward(near: np.ndarray, strength: float) -> np.ndarray:
    """HxWx2 float64: ``strength`` along the unit vector from each pixel to ``near`` (0 where it is there)."""
    h, w = near.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w]
    d = np.stack([near[..., 0] - xs, near[..., 1] - ys], -1).astype(np.float64)
    r = np.hypot(d[..., 0], d[..., 1])[..., None]
    return np.divide(d, r, out=np.zeros_like(d), where=r > 0) * strength


@dataclass(frozen=True)
class Collect(Timed):
    """Collect to image: outside the target's opaque pixels a particle gains
    ``strength`` px/s² straight toward the nearest target pixel; inside, it
    gains ``strength`` away from the nearest pixel outside (deeper into the
    picture) and its speed is braked by the factor (1 − brake·dt) every step,
    so it creeps inward at about strength/brake px/s. ``target`` is
    builtin:NAME or a PNG path, fitted to the canvas. Scattered sand flows into
    the picture and fills it from the middle out, instead of stopping at the
    edge it came in by (which stacks the sand behind it into spikes)."""

    target: str
    strength: float
    brake: float = 30.0
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind: ClassVar[str] = "collect"
    SCENE_KEYS: ClassVar[dict[str, str]] = {"strength": "number", "target": "string", "brake": "number"}
    MAX_COUNT: ClassVar[int] = MAX_FIELDS

    def __post_init__(self) -> None:
        self._check_common()
        check_range("collect brake", self.brake, 0.0, 1e4)
        if not isinstance(self.target, str) or not self.target:
            raise ValueError("collect target must be builtin:NAME or a PNG path")

    def inside(self, width: int, height: int, seed: int = 0) -> np.ndarray:
        return resolve_image(self.target, width, height, seed)[..., 3] > 0

    def field(self, width: int, height: int, seed: int = 0) -> np.ndarray:
        """HxWx3 float32: the pull (px/s², x right, y down); channel 2 is 1
        inside the target (where the brake acts)."""
        inside = self.inside(width, height, seed)
        out = np.zeros((height, width, 3), np.float32)
        out[..., 2] = inside
        if not inside.any():
            return out
        pull = _toward(nearest_target(inside), self.strength)
        if not inside.all():
            deeper = -_toward(nearest_target(~inside), self.strength)
            pull = np.where(inside[..., None], deeper, pull)
        out[..., :2] = pull
        return out

    def relative_to(self, folder) -> "Collect":
        if self.target.startswith("builtin:"):
            return self
        return replace(self, target=os.path.join(folder, self.target))    # (no link followed: a loop cannot raise)

    def files(self) -> dict[str, str]:
        return {} if self.target.startswith("builtin:") else {"target": self.target}

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "Collect":
        if "target" not in entry:
            raise ValueError("collect needs a target image (builtin:NAME or a PNG path)")
        return cls(entry["target"], check_finite("collect strength", entry["strength"]),
                   check_finite("collect brake", entry.get("brake", 30.0)), **life)

    def layer(self, width: int, height: int, seed: int) -> np.ndarray:
        """HxWx4 float32 as the backends read it: pull x, pull y (px/s²), brake mask, 0."""
        out = np.zeros((height, width, 4), np.float32)
        out[..., :3] = self.field(width, height, seed)
        return out

    def brake_factor(self, dt: float) -> float:
        """The multiply inside the target in a step of dt seconds (float32-exact)."""
        return float(np.float32(max(0.0, 1.0 - self.brake * dt)))
