"""Forces beyond gravity and explosions, as part of a configuration. Each
kind is compiled into the shaders only when a configuration has one.

A force acts inside its region (a rectangle in fractions of the canvas whose
edges may move at a rate per second, clamped to the canvas) and during its
lifetime (from ``start`` for ``duration`` simulated seconds; None: forever;
0: one step).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .config import GRAVITY_LIMIT, check_range, check_vector


@dataclass(frozen=True)
class Region:
    """x0, y0, x1, y1 as fractions of the canvas; ``rate``: how fast each edge moves, per second."""

    rect: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0)
    rate: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.rect) != 4 or len(self.rate) != 4:
            raise ValueError("region rect and rate must be 4 numbers: x0, y0, x1, y1")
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
    """What every force shares: a strength, a region and a lifetime. The
    dataclasses below declare the fields (strength, region, start, duration)."""

    kind: str = ""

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


def find(forces, kinds) -> "Timed | None":
    """The force of one of ``kinds`` in a configuration's forces, or None."""
    return next((f for f in forces if f.kind in kinds), None)


@dataclass(frozen=True)
class ColorSort(Timed):
    """Sets the speed of a particle of colour (r, g, ·) to min(strength,
    distance) px/s toward ((1 − r/255)·W, (1 − g/255)·H): far away it travels
    at ``strength``, close by it slows as it arrives, so the sand sorts itself
    into a colour gradient. A *set* force: it comes before multiplying and
    adding ones (gravity) in the original's order. ``jitter`` (0 in the
    original) adds a sideways component of jitter times that speed, to one
    side or the other by a coin per pixel and step: the speed toward the place
    stays what it was, and grains that meet head-on slip past each other
    instead of blocking each other for good."""

    strength: float
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    jitter: float = 0.0
    kind = "color_sort"

    def __post_init__(self) -> None:
        self._check_common()
        check_range("color_sort jitter", self.jitter, 0.0, 10.0)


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
    kind = "noise_wind"

    def __post_init__(self) -> None:
        self._check_common()
        check_range("noise_wind cell", self.cell, 2, 4096)
        check_range("noise_wind window", self.window, 1, 64)
        check_range("noise_wind angle", self.angle, -1e3, 1e3)
        if self.point is not None:
            check_range("noise_wind point x", self.point[0], -10.0, 10.0)
            check_range("noise_wind point y", self.point[1], -10.0, 10.0)
        if not isinstance(self.tile, bool):
            raise ValueError(f"noise_wind tile must be true or false, got {self.tile!r}")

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


@dataclass(frozen=True)
class Accelerate(Timed):
    """Uniform acceleration (gravity, wind) inside its region: ``vector``
    (ax, ay) px/s², or ``magnitude`` px/s² along ``angle`` (radians, 0 = +x,
    π/2 = down). An *add* force, applied after gravity; in 8-bit precision
    its sub-code increments are carried between steps as gravity's are.
    A configuration may hold up to ``MAX_PER_KIND["accelerate"]`` of them."""

    vector: tuple[float, float] | None = None
    angle: float | None = None
    magnitude: float | None = None
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind = "accelerate"

    def __post_init__(self) -> None:
        polar = (self.angle, self.magnitude)
        if (self.vector is None) == (polar == (None, None)) or (self.vector is None and None in polar):
            raise ValueError("accelerate takes either vector [ax, ay] or both angle and magnitude")
        if self.vector is not None:   # frozen: normalise in place once
            object.__setattr__(self, "vector", check_vector("accelerate vector", self.vector, GRAVITY_LIMIT))
        else:
            check_range("accelerate angle", self.angle, -1e3, 1e3)
            check_range("accelerate magnitude", self.magnitude, -GRAVITY_LIMIT, GRAVITY_LIMIT)
        self._check_common()

    @property
    def strength(self) -> float:   # what Timed checks
        return float(np.hypot(*self.acceleration))

    @property
    def acceleration(self) -> tuple[float, float]:
        """(ax, ay) in px/s²."""
        if self.vector is not None:
            return (float(self.vector[0]), float(self.vector[1]))
        return (self.magnitude * float(np.cos(self.angle)), self.magnitude * float(np.sin(self.angle)))


@dataclass(frozen=True)
class Pin(Timed):
    """Holds particles still inside its region: speed and sub-pixel move set
    to 0 after every other force, so they never move but still block and
    take pushes (which they then drop). ``color`` (r, g, b) pins only
    particles of exactly that colour, None every particle. Obstacles (the
    glass of the hourglass scene) are pinned particles. Up to
    ``MAX_PER_KIND["pin"]`` per configuration."""

    color: tuple[int, int, int] | None = None
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind = "pin"
    strength = 0.0

    def __post_init__(self) -> None:
        if self.color is not None and (len(self.color) != 3 or not all(
                isinstance(c, (int, np.integer)) and not isinstance(c, bool) and 0 <= c <= 255 for c in self.color)):
            raise ValueError(f"pin color must be three integers [r, g, b] in 0-255, got {self.color!r}")
        self._check_common()


#: kinds a configuration may hold several of (each other kind at most once)
MAX_PER_KIND = {"accelerate": 4, "pin": 4, "noise_wind": 8, "collect": 8}
#: field forces (noise_wind and collect) a configuration may hold together
MAX_FIELDS = 8

def field_ticks(strength: float, max_speed: float, dt: float, codes: bool) -> int:
    """Steps between applications of a field force: 1, or in 8-bit precision
    as many as it takes a pull of ``strength`` to make one speed code
    (max_speed/127), applied with that many steps' time, so it acts in kicks
    instead of rounding away. Weaker parts of the field still round away."""
    if not codes or strength == 0:
        return 1
    return max(1, -(-int(np.ceil(max_speed / 127.0 / (strength * dt)))))


def nearest_target(inside: np.ndarray) -> np.ndarray:
    """HxWx2 (x, y) of the nearest pixel of ``inside`` to every pixel, exactly
    (Euclidean; scipy's distance transform). Pixels of ``inside`` are their own."""
    from scipy import ndimage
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
    kind = "collect"

    def __post_init__(self) -> None:
        self._check_common()
        check_range("collect brake", self.brake, 0.0, 1e4)
        if not isinstance(self.target, str) or not self.target:
            raise ValueError("collect target must be builtin:NAME or a PNG path")

    def inside(self, width: int, height: int, seed: int = 0) -> np.ndarray:
        from .images import resolve_image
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


#: kinds that act through a static field (one layer of the field texture each)
FIELD_KINDS = ("noise_wind", "collect")


def field_texture(force, width: int, height: int, seed: int = 0) -> np.ndarray:
    """HxWx4 float32 the backends read: pull x, pull y (px/s²), brake mask, 0."""
    out = np.zeros((height, width, 4), np.float32)
    if force.kind == "collect":
        out[..., :3] = force.field(width, height, seed)
    else:
        out[..., :2] = force.field(width, height)
    return out


def brake_factor(force, dt: float) -> float:
    """The multiply applied inside a collect target in a step of dt seconds (float32)."""
    if force.kind != "collect":
        return 1.0
    return float(np.float32(max(0.0, 1.0 - force.brake * dt)))
