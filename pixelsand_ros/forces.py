"""Forces beyond gravity and explosions, as part of a configuration. Each
kind is compiled into the shaders only when a configuration has one.

A force acts inside its region (a rectangle in fractions of the canvas whose
edges may move at a rate per second, clamped to the canvas) and during its
lifetime (from ``start`` for ``duration`` simulated seconds; None: forever;
0: one step).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .config import check_range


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


@dataclass(frozen=True)
class ColorSort:
    """Sets the speed of a particle of colour (r, g, ·) to min(strength,
    distance) px/s toward ((1 − r/255)·W, (1 − g/255)·H): far away it travels
    at ``strength``, close by it slows as it arrives, so the sand sorts itself
    into a colour gradient. A *set* force: it comes before multiplying and
    adding ones (gravity) in the original's order."""

    strength: float
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind = "color_sort"

    def __post_init__(self) -> None:
        check_range("color_sort strength", self.strength, 0.0, 1e9)
        check_range("color_sort start", self.start, 0.0, 1e9)
        if self.duration is not None:
            check_range("color_sort duration", self.duration, 0.0, 1e9)

    def active(self, t: float, dt: float) -> bool:
        """Whether it acts in the step that starts at time t."""
        if t + 1e-12 < self.start:
            return False
        if self.duration is None:
            return True
        return t < self.start + max(self.duration, dt * 0.5)
