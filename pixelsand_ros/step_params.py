"""What one step needs besides the state: built by the simulation, read by
either backend, so both see exactly the same numbers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Explosion:
    """A one-shot radial push: centre (px), strength (px/s at the centre), radius (px)."""

    x: float
    y: float
    strength: float
    radius: float


@dataclass(frozen=True)
class StepParams:
    """Per-step inputs.

    ``gravity`` is the speed increment of this step: float32 px/s in float
    precision, integer speed codes in rgba8 precision (already accumulated
    so small accelerations are not lost).
    """

    scan_order: int            # the gather scan: start and direction (model.scan_order)
    gravity: np.ndarray
    salt: int = 0
    #: colour sort: (strength px/s, region x0, y0, x1, y1 px, jitter); an
    #: empty region when it does not act this step
    color_sort: tuple[float, tuple[int, int, int, int], float] | None = None
    #: field forces (noise winds, collects) in configuration order: (time it acts for this step s,
    #: region px, brake factor); an empty region when it does not act this step
    field_forces: tuple[tuple[float, tuple[int, int, int, int], float], ...] = field(default=())
    #: accelerate forces in configuration order: (speed increment of this step as gravity's, region px)
    accelerations: tuple[tuple[np.ndarray, tuple[int, int, int, int]], ...] = field(default=())
    #: pin forces in configuration order: ((r, g, b, 1) or (0, 0, 0, 0) for any colour, region px)
    pins: tuple[tuple[tuple[int, int, int, int], tuple[int, int, int, int]], ...] = field(default=())
    explosions: tuple[Explosion, ...] = field(default=())
    borders: tuple[int, int, int, int] = (0, 0, 0, 0)
    bounce: float = 0.5
    transfer_ratio: float = 0.4
