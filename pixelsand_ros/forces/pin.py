"""Pin: holds particles still (obstacles), after every other force."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from ..compiled import in_region, jit, rect
from ..validate import is_int, shown
from .base import Family, Region, StepClock, Timed, array_uniform


@dataclass(frozen=True)
class Pin(Timed):
    """Holds particles still inside its region: speed and sub-pixel move set
    to 0 after every other force, so they never move but still block and
    take pushes (which they then drop). ``color`` (r, g, b) pins only
    particles of exactly that colour, None every particle. Obstacles (the
    glass of the hourglass scene) are pinned particles."""

    color: tuple[int, int, int] | None = None
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind: ClassVar[str] = "pin"
    strength: ClassVar[float] = 0.0
    SCENE_KEYS: ClassVar[dict[str, str]] = {"color": "list"}
    MAX_COUNT: ClassVar[int] = 4

    def __post_init__(self) -> None:
        if self.color is not None and (not isinstance(self.color, (tuple, list)) or len(self.color) != 3 or not all(
                is_int(c) and 0 <= c <= 255 for c in self.color)):
            raise ValueError(f"pin color must be three integers [r, g, b] in 0-255, got {shown(self.color)}")
        self._check_common()

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "Pin":
        return cls(color=None if "color" not in entry else tuple(entry["color"]), **life)


@dataclass(frozen=True)
class PinRecord:
    color: tuple[int, int, int, int]     # (r, g, b, 1): that colour only; (0, 0, 0, 0): any
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act


class PinPack(NamedTuple):
    """The records of a batch of steps for the compiled step: per step and force, its colour
    (r, g, b, 1; or 0, 0, 0, 0: any) and its region (x0, y0, x1, y1 px)."""

    color: np.ndarray
    region: np.ndarray


@jit(inner=True)
def pinned(pack, k, band):
    """Marks the particles a pin force holds, over a band (mirrors pin_hold in pin.glsl and reference_hold)."""
    columns, counts, color, held = band.columns, band.counts, band.color, band.held
    for i in range(pack.region.shape[1]):
        region, c = rect(pack.region[k, i]), pack.color[k, i]
        any_color, r, g, b = c[3] == 0, c[0], c[1], c[2]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                if in_region(x, y, region) and (any_color or (color[y, x, 0] == r and color[y, x, 1] == g
                                                              and color[y, x, 2] == b)):
                    held[y, x] = True


class PinFamily(Family):
    name = "pin"
    order = 40
    kinds = (Pin,)
    Pack = PinPack
    compiled_rules = {"hold": pinned}

    def records(self, forces: list, clock: StepClock) -> tuple:
        return tuple(PinRecord(tuple(int(v) for v in ((0, 0, 0, 0) if f.color is None else (*f.color, 1))),
                               clock.region(f)) for f in forces)

    def defines(self, forces: list) -> dict[str, object]:
        return {"PIN_COUNT": len(forces)}

    def set_uniforms(self, set_uniform, records: tuple, rgba8: bool) -> None:
        set_uniform("u_pin_color", array_uniform([r.color for r in records]))
        set_uniform("u_pin_region", array_uniform([r.region for r in records]))

    def pack(self, steps, rgba8: bool, layers: np.ndarray) -> "PinPack":
        n, count = len(steps), len(steps[0])
        return PinPack(np.array([[r.color for r in records] for records in steps], np.int64).reshape(n, count, 4),
                       np.array([[r.region for r in records] for records in steps], np.int64).reshape(n, count, 4))

    def reference_hold(self, b, records: tuple):
        """Pixels a pin force holds this step (mirrors pin_hold in pin.glsl)."""
        held = np.zeros(b.color.shape[:2], bool)
        for r in records:
            match = b.in_region(r.region)
            if r.color[3]:
                match &= (b.color[..., :3] == np.array(r.color[:3], np.uint8)).all(-1)
            held |= match
        return held
