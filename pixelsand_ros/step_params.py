"""What one step needs besides the state: built by the simulation, read by
either backend, so both see exactly the same numbers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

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
    #: this step's records of each force family the configuration uses (pixelsand_ros.forces),
    #: by family name, one record per force in configuration order
    forces: Mapping[str, tuple] = field(default_factory=dict)
    explosions: tuple[Explosion, ...] = field(default=())
    borders: tuple[int, int, int, int] = (0, 0, 0, 0)
    bounce: float = 0.5
    transfer_ratio: float = 0.4
