"""A switch of the running scene (the node's live ``scene`` parameter), ROS-free: the new scene's
simulation is made on a thread of its own while the old one runs on (its image decoded, its CPU
step compiled where it is not cached and loaded: :class:`~pixelsand_ros.handover.Preparation`, its
canvas loaded), then taken between two ticks."""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Callable

import numpy as np

from ..backends.gl.context import GLUnavailableError
from ..handover import Preparation
from ..scenes import Scene
from ..simulation import Simulation


#: the nice value of the thread that decodes and loads a switch's scene: below the frames'
SWITCH_NICE = 10


def _lower_priority() -> None:
    """Let this thread have the CPU only where the frames leave it (Linux: each thread has its own
    nice value, and the threads and processes it starts take it over); elsewhere it runs as it is."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), SWITCH_NICE)
    except (AttributeError, OSError):
        pass


class SceneSwitch:
    """A scene the node goes over to once :meth:`ready`.

    Parameters
    ----------
    name
        The scene as the parameter names it (a built-in name or a path).
    scene
        The scene as the node runs it: its configuration and image those of the parameters.
    values
        The parameters the scene gives (the simulation's settings and ``image``), as a fresh start
        with the node's command line has them.
    decode
        Its image, decoded and fitted to its canvas (slow for a big file: called on the thread).
    """

    def __init__(self, name: str, scene: Scene, values: dict[str, Any], decode: Callable[[], np.ndarray]) -> None:
        self.name, self.scene, self.values = name, scene, values
        self.initial: np.ndarray | None = None
        self.error = ""     # why it cannot be made (then ready, and simulation raises ValueError)
        self._preparation: Preparation | None = None
        self._sim: Simulation | None = None
        self._cancelled = False
        self._started = time.perf_counter()
        self._thread = threading.Thread(target=self._make, args=(decode,), name="pixelsand-switch", daemon=True)
        self._thread.start()

    @property
    def seconds(self) -> float:
        """Seconds since it was asked for."""
        return time.perf_counter() - self._started

    def ready(self) -> bool:
        """Whether taking it waits for nothing (but the making of a GL backend, on the taker's thread)."""
        return not self._thread.is_alive()

    def _make(self, decode: Callable[[], np.ndarray]) -> None:
        try:
            # (first: its compile's child takes this thread's priority, and starved below a running
            # scene on GL a cold compile took 329 s instead of some 40)
            self._preparation = Preparation(self.scene.config)    # (ValueError where it would not fit)
            _lower_priority()
            self.initial = decode()
            if self._cancelled:    # (cancel came before there was a compile to stop)
                self._preparation.cancel()
            elif self._preparation.choice.name != "gl":    # (a GL context belongs to the taker's thread)
                self._sim = self._simulation()
        except (ValueError, GLUnavailableError) as exc:
            self.error = str(exc)

    def _simulation(self) -> Simulation:
        sim = Simulation(self.scene.config, prepared=self._preparation)
        try:
            sim.load_image(self.initial)
            sim.prepare()
        except Exception:
            sim.close()
            raise
        return sim

    def simulation(self) -> Simulation:
        """The new simulation, on its image, compiled for its first steps (ValueError, nothing left
        held, where it cannot be made); waits until :meth:`ready`."""
        self._thread.join()
        if self.error:
            raise ValueError(self.error)
        sim, self._sim = self._sim, None
        return sim if sim is not None else self._simulation()

    def cancel(self) -> None:
        """Give it up: a compile under way is stopped, what was made is released."""
        self._cancelled = True
        if self._preparation is not None:
            self._preparation.cancel()
        self._thread.join(timeout=10.0)
        if self._sim is not None:
            self._sim.close()
            self._sim = None
