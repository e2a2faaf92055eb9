"""Scenes: a configuration, an initial image and timed inputs.

Only the built-in default scene exists so far; scene files come later.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .config import SimConfig
from .images import resolve_image


@dataclass(frozen=True)
class TimedExplosion:
    """An explosion at simulated time ``at`` s, repeated every ``every`` s if given.

    ``x``, ``y`` and ``radius`` are fractions of the canvas (radius of its
    width), so a scene keeps its look at any canvas size; strength is px/s.
    """

    at: float
    x: float
    y: float
    strength: float
    radius: float
    every: float | None = None

    def in_pixels(self, width: int, height: int) -> tuple[float, float, float, float]:
        return self.x * width, self.y * height, self.strength, self.radius * width

    def fires_in(self, t0: float, t1: float) -> int:
        """How many times it fires in the simulated interval (t0, t1]."""
        if self.every is None:
            return int(t0 < self.at <= t1)
        first = max(0, int(np.floor((t0 - self.at) / self.every)) + 1)
        last = int(np.floor((t1 - self.at) / self.every))
        return max(0, last - first + 1)


@dataclass(frozen=True)
class Scene:
    """What to simulate: configuration, initial image and scheduled explosions."""

    name: str
    config: SimConfig
    image: str = "builtin:pour"
    explosions: tuple[TimedExplosion, ...] = field(default=())

    def initial_image(self) -> np.ndarray:
        return resolve_image(self.image, self.config.width, self.config.height, self.config.seed)

    def with_config(self, **changes) -> "Scene":
        return replace(self, config=replace(self.config, **changes))


def default_scene() -> Scene:
    """Sand poured from a column onto a floor, blown up again and again."""
    cfg = SimConfig(width=320, height=240, max_speed=240.0, gravity=(0.0, 300.0),
                    transfer_ratio=0.4, seed=1, sliding=True)
    return Scene(
        name="default",
        config=cfg,
        image="builtin:pour",
        explosions=(
            TimedExplosion(at=2.5, x=0.5, y=0.9, strength=3000.0, radius=0.25, every=6.0),
            TimedExplosion(at=4.5, x=0.31, y=0.95, strength=700.0, radius=0.14, every=6.0),
            TimedExplosion(at=6.5, x=0.69, y=0.95, strength=700.0, radius=0.14, every=6.0),
        ),
    )


SCENES = {"default": default_scene}


def load_scene(name: str) -> Scene:
    """A scene by name."""
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; known: {', '.join(sorted(SCENES))}")
    return SCENES[name]()


class SceneRunner:
    """Drives a :class:`Simulation` through a scene's timed explosions frame by frame."""

    def __init__(self, scene: Scene, sim) -> None:
        self.scene = scene
        self.sim = sim
        self.restart()

    def schedule(self, t0: float, t1: float) -> None:
        """Queue the explosions that fire in the interval (t0, t1] of scene time."""
        for e in self.scene.explosions:
            for _ in range(e.fires_in(t0, t1)):
                self.sim.explode(*e.in_pixels(self.sim.width, self.sim.height))

    def advance(self, seconds: float, time_scale: float = 1.0, max_substeps: int | None = None):
        """Queue what fires during the frame, then advance the simulation by it."""
        end = self.sim.sim_time - self._origin + seconds * time_scale
        if end > self._until:   # time dropped by a capped frame is not replayed
            self.schedule(self._until, end)
            self._until = end
        return self.sim.advance(seconds, time_scale, max_substeps)

    def restart(self) -> None:
        """Scene time 0 is now: the timeline starts again (after a reset)."""
        self._origin = self.sim.sim_time
        self._until = 0.0    # explosions up to this scene time are queued
