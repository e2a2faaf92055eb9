"""Noise wind ("windy ways"): a static flow field carved from gradient noise."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..validate import check_finite, check_int, check_range, check_vector, shown
from .base import Region, Timed

#: field forces (noise winds and collects) a configuration may hold together
MAX_FIELDS = 8


def gradient_noise(width: int, height: int, cell: float, seed: int, tile: bool = False) -> np.ndarray:
    """Perlin gradient noise in [0, 1], HxW: a seeded random unit gradient at
    each lattice point ``cell`` px apart, blended with the quintic fade.
    Unlike value noise it is not flat across cell edges, so the valleys it
    carves wind instead of following the lattice. ``tile``: the lattice wraps
    around the canvas (a whole number of cells, each stretched to fit)."""
    if tile:
        nx, ny = max(1, round(width / cell)), max(1, round(height / cell))
        sx, sy = width / nx, height / ny
    else:
        nx, ny = width // int(cell) + 2, height // int(cell) + 2
        sx = sy = float(cell)
    angle = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, (ny + 1, nx + 1))
    gx, gy = np.cos(angle), np.sin(angle)
    if tile:     # the last lattice row and column are the first again
        gx[-1], gy[-1], gx[:, -1], gy[:, -1] = gx[0], gy[0], gx[:, 0], gy[:, 0]
    u, v = (np.arange(width) + 0.5) / sx, (np.arange(height) + 0.5) / sy
    i, j = np.floor(u).astype(int), np.floor(v).astype(int)
    fx, fy = (u - i)[None, :], (v - j)[:, None]

    def corner(di: int, dj: int) -> np.ndarray:
        rows, cols = j[:, None] + dj, i[None, :] + di
        return gx[rows, cols] * (fx - di) + gy[rows, cols] * (fy - dj)

    def fade(t: np.ndarray) -> np.ndarray:
        return t * t * t * (t * (t * 6 - 15) + 10)

    ux, uy = fade(fx), fade(fy)
    top = corner(0, 0) + (corner(1, 0) - corner(0, 0)) * ux
    bottom = corner(0, 1) + (corner(1, 1) - corner(0, 1)) * ux
    value = top + (bottom - top) * uy          # within ±√2/2
    return np.clip(0.5 + value / np.sqrt(2.0), 0.0, 1.0)


@dataclass(frozen=True)
class NoiseWind(Timed):
    """"Windy ways": a smooth gradient noise n(x, y) in [0, 1] with a cell size
    of ``cell`` px, its valleys (pixels lower than both neighbours ``k`` px away
    along some direction, for some k <= ``window``) cut to 0 to carve tracks.
    A particle gains strength·√n px/s² toward its lowest neighbour plus
    strength·(1 − √n) along the wind: the angle ``angle`` (radians, 0 = +x,
    π/2 = down) or, when ``point`` is given, away from that point (fractions of
    the canvas). Sand gathers in the tracks and streams along them. With
    ``tile`` the noise wraps around the canvas (cells stretched to fit a whole
    number of them), so a shifted canvas sees no seam."""

    strength: float
    cell: int = 24
    angle: float = 0.0
    point: tuple[float, float] | None = None
    window: int = 3
    seed: int = 0
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    tile: bool = False
    kind: ClassVar[str] = "noise_wind"
    SCENE_KEYS: ClassVar[dict[str, str]] = {"strength": "number", "cell": "int", "angle": "number",
                                            "point": "pair", "window": "int", "seed": "int", "tile": "bool"}
    MAX_COUNT: ClassVar[int] = MAX_FIELDS

    def __post_init__(self) -> None:
        self._check_common()
        check_range("noise_wind cell", self.cell, 2, 4096)
        check_int("noise_wind window", self.window, 1, 64)
        check_range("noise_wind angle", self.angle, -1e3, 1e3)
        check_int("noise_wind seed", self.seed, 0, 2**63 - 1)
        if self.point is not None:
            object.__setattr__(self, "point", check_vector("noise_wind point", self.point, 10.0))
        if not isinstance(self.tile, bool):
            raise ValueError(f"noise_wind tile must be true or false, got {shown(self.tile)}")

    def noise(self, width: int, height: int) -> np.ndarray:
        """The carved noise n, HxW in [0, 1]."""
        n = gradient_noise(width, height, self.cell, self.seed, self.tile)
        padded = np.pad(n, self.window, mode="wrap" if self.tile else "edge")
        w = self.window
        valley = np.zeros_like(n, bool)
        for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
            for k in range(1, w + 1):
                ahead = padded[w + k * dy:w + k * dy + height, w + k * dx:w + k * dx + width]
                behind = padded[w - k * dy:w - k * dy + height, w - k * dx:w - k * dx + width]
                valley |= (n < ahead) & (n < behind)
        return np.where(valley, 0.0, n)

    def field(self, width: int, height: int) -> np.ndarray:
        """The acceleration, HxWx2 float32 px/s² (x right, y down)."""
        n = self.noise(width, height)
        padded = np.pad(n, 1, mode="edge")
        best, low = n.copy(), np.zeros((height, width, 2))
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if (dx, dy) == (0, 0):
                    continue
                other = padded[1 + dy:1 + dy + height, 1 + dx:1 + dx + width]
                lower = other < best
                best = np.where(lower, other, best)
                low[lower] = np.array((dx, dy)) / np.hypot(dx, dy)
        if self.point is None:
            wind = np.broadcast_to(np.array((np.cos(self.angle), np.sin(self.angle))), (height, width, 2))
        else:
            ys, xs = np.mgrid[0:height, 0:width] + 0.5
            d = np.stack([xs - self.point[0] * width, ys - self.point[1] * height], -1)
            r = np.hypot(d[..., 0], d[..., 1])[..., None]
            wind = np.divide(d, r, out=np.zeros_like(d), where=r > 0)
        root = np.sqrt(n)[..., None]
        return (self.strength * (root * low + (1 - root) * wind)).astype(np.float32)

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "NoiseWind":
        return cls(check_finite("noise_wind strength", entry["strength"]), cell=entry.get("cell", 24),
                   angle=check_finite("noise_wind angle", entry.get("angle", 0.0)),
                   point=None if "point" not in entry else tuple(entry["point"]),
                   window=entry.get("window", 3), seed=entry.get("seed", 0), tile=entry.get("tile", False), **life)

    def layer(self, width: int, height: int, seed: int) -> np.ndarray:
        """HxWx4 float32 as the backends read it: pull x, pull y (px/s²), 0 (no brake), 0."""
        out = np.zeros((height, width, 4), np.float32)
        out[..., :2] = self.field(width, height)
        return out

    def brake_factor(self, dt: float) -> float:
        return 1.0     # no brake: a wind only pulls
