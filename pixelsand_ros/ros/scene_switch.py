"""A switch of the running scene (the node's live ``scene`` parameter), ROS-free: the new scene's
simulation is made ready while the old one runs on (its CPU step compiled and loaded in the
background: :class:`~pixelsand_ros.handover.Preparation`), then taken between two ticks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..handover import Preparation
from ..scenes import Scene
from ..simulation import Simulation


@dataclass
class SceneSwitch:
    """A scene the node goes over to once :meth:`ready`.

    Attributes
    ----------
    name
        The scene as the parameter names it (a built-in name or a path).
    scene
        The scene as the node runs it: its configuration and image those of the parameters.
    values
        The parameters the scene gives (the simulation's settings and ``image``), as a fresh start
        with the node's command line has them.
    initial
        Its image, decoded and fitted to its canvas.
    preparation
        Its backend, being made ready.
    """

    name: str
    scene: Scene
    values: dict[str, Any]
    initial: np.ndarray
    preparation: Preparation

    def ready(self) -> bool:
        """Whether taking it waits for nothing (its CPU step is compiled and loaded)."""
        return self.preparation.done()

    def simulation(self) -> Simulation:
        """The new simulation, on its image, compiled for its first steps (ValueError where it
        cannot be made: nothing is left held)."""
        sim = Simulation(self.scene.config, prepared=self.preparation)
        try:
            sim.load_image(self.initial)
            sim.prepare()
        except Exception:
            sim.close()
            raise
        return sim

    def cancel(self) -> None:
        """Give it up: a compile under way is stopped."""
        self.preparation.cancel()
