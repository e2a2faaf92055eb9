"""The frame loop: what a tick of the node does to the simulation, ROS-free.

It owns the simulation's timeline (the scene's runner), the explosions
queued between frames, the pause switch and the images being decoded for a
reset; the node's inputs feed it and its timer calls :meth:`FrameLoop.tick`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable

import numpy as np

from ..scenes import Scene, SceneRunner
from ..simulation import Simulation

#: explosions kept between two frames; a flood beyond this drops the oldest (counted)
MAX_QUEUED_EXPLOSIONS = 64
#: a tick steps for at most this share of a frame period, and never longer than TICK_BUDGET_MAX_S
TICK_BUDGET_SHARE = 0.8
TICK_BUDGET_MAX_S = 0.5
#: a stall longer than this (s), or than STALL_PERIODS frame periods where those are longer, is not
#: replayed: the rest of it is dropped and counted
MAX_TICK_S = 1.0
STALL_PERIODS = 2.0
#: with max_substeps_per_frame 0 (the default), a tick may run this many frame periods' steps
AUTO_CAP_PERIODS = 2.0
#: time a tick's budget left unstepped is owed to the next ticks up to this many frame periods (so a
#: burst of costly frames is made up by the cheap ones after it); beyond that it is dropped and counted
CATCH_UP_PERIODS = 1.0


def step_cap(setting: int, max_speed: float, time_scale: float, rate: float) -> int:
    """The steps a tick may run: ``setting``, or where it is 0, the steps of AUTO_CAP_PERIODS frame
    periods at ``rate`` and ``time_scale`` (so a scene of any max_speed runs in real time where the
    machine keeps up, and a late tick makes up at most a period)."""
    return setting or max(1, math.ceil(AUTO_CAP_PERIODS * max_speed * time_scale / rate))


class Loader:
    """Prepares what a tick will apply (decodes and fits images, resamples maps) on a worker
    thread, so the executor keeps ticking; the newest request replaces one still waiting or
    under way, counted in ``counters[replaced]``."""

    def __init__(self, counters: dict[str, int], replaced: str = "images_replaced") -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pixelsand-load")
        self._job: tuple[str, Future] | None = None
        self._counters, self._replaced = counters, replaced

    def submit(self, tag: str, work: Callable[[], np.ndarray]) -> None:
        self.drop()    # replaced before it was applied: its work is cancelled or discarded
        self._job = (tag, self._pool.submit(work))

    def take(self) -> tuple[str, np.ndarray | None, str] | None:
        """(tag, image, "") of a finished job, (tag, None, reason) of a failed one, or None."""
        if self._job is None or not self._job[1].done():
            return None
        (tag, job), self._job = self._job, None
        try:
            return tag, job.result(), ""
        except ValueError as exc:
            return tag, None, str(exc)

    def drop(self) -> None:
        """Cancel the job waiting or under way (counted as replaced)."""
        if self._job is not None:
            self._job[1].cancel()
            self._job = None
            self._counters[self._replaced] += 1

    @property
    def busy(self) -> bool:
        return self._job is not None

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class FrameLoop:
    """Advances the simulation frame by frame through its scene.

    Parameters
    ----------
    sim, scene
        The simulation and the scene it runs (timed explosions, emitters).
    initial, image_spec
        The image a reset goes back to, and what named it (the ``image`` parameter).
    counters
        The node's counters, which it adds to.
    param
        The node's live parameters by name (rate, time_scale, max_substeps_per_frame).
    now
        The node's clock now (s): the first tick steps the time since.
    on_load
        Called after each load (the publisher drops its trails and shows the new canvas).
    """

    def __init__(self, sim: Simulation, scene: Scene, initial: np.ndarray, image_spec: str, counters: dict[str, int],
                 param: Callable[[str], Any], now: float, on_load: Callable[[], None] = lambda: None) -> None:
        self.sim = sim
        self.runner = SceneRunner(scene, sim)
        self.initial, self.image_spec = initial, image_spec
        self.counters = counters
        self.param = param
        self.on_load = on_load
        self.loader = Loader(counters)
        self.paused = False
        self.dropped_s = 0.0      # simulated seconds dropped (so simulated + dropped + behind·time_scale = wall·time_scale)
        self.behind_s = 0.0       # real seconds owed to the next ticks (CATCH_UP_PERIODS)
        self._last_tick = now     # the clock at the last tick, s
        self._explosions: deque[tuple[float, float, float, float]] = deque()

    def queue_explosion(self, x: float, y: float, strength: float, radius: float) -> None:
        """An explosion for the next frame (checked by the caller); a flood drops the oldest."""
        self.counters["explosions_received"] += 1
        if len(self._explosions) == MAX_QUEUED_EXPLOSIONS:
            self._explosions.popleft()
            self.counters["explosions_dropped"] += 1
        self._explosions.append((x, y, strength, radius))

    def advance(self, seconds: float, budgeted: bool = True) -> int:
        """One frame of ``seconds``: the queued explosions, then the steps that fit the tick's
        budget, with the time earlier ticks owe (what does not fit is owed to the next ticks, up to
        CATCH_UP_PERIODS; the rest is dropped and counted), or with ``budgeted=False`` all of the
        frame's (a frame asked for by hand: ~/step). Returns the steps run."""
        while self._explosions:
            self.sim.explode(*self._explosions.popleft())
            self.counters["explosions_applied"] += 1
        rate, time_scale = self.param("rate"), self.param("time_scale")
        owed, deadline = 0.0, None
        if budgeted:
            owed, self.behind_s = self.behind_s, 0.0
            deadline = time.perf_counter() + min(TICK_BUDGET_SHARE / rate, TICK_BUDGET_MAX_S)
        cap = step_cap(self.param("max_substeps_per_frame"), self.sim.config.max_speed, time_scale, rate)
        result = self.runner.advance(seconds + owed, time_scale, cap, deadline=deadline)
        kept = min(result.dropped_s / time_scale, CATCH_UP_PERIODS / rate) if budgeted and time_scale > 0 else 0.0
        if budgeted:
            self.behind_s = kept
        self.dropped_s += result.dropped_s - kept * time_scale
        self.counters["ticks_cut"] += int(result.cut)
        return result.steps

    def tick(self, now: float) -> tuple[str, str] | None:
        """A timer tick at ``now`` (the node's clock, s): apply an image that finished decoding,
        then advance by the time since the last tick unless paused. Returns (tag, reason) of an
        image that failed to decode."""
        elapsed, self._last_tick = now - self._last_tick, now
        self.counters["ticks_while_loading"] += int(self.loader.busy)
        failed = self._apply_loaded()
        if not self.paused and elapsed > 0:
            due = min(elapsed, max(MAX_TICK_S, STALL_PERIODS / self.param("rate")))
            self.dropped_s += (elapsed - due) * self.param("time_scale")    # (so simulated + dropped = wall)
            self.advance(due)
        return failed

    def pause(self, on: bool, now: float) -> None:
        """Pause or resume at ``now``: the time until the next tick is not stepped, nor what was owed."""
        self.paused = on
        self._last_tick = now
        self._forgive()

    def _forgive(self) -> None:
        """What the ticks owe is dropped (counted)."""
        self.dropped_s += self.behind_s * self.param("time_scale")
        self.behind_s = 0.0

    def _apply_loaded(self) -> tuple[str, str] | None:
        done = self.loader.take()
        if done is None:
            return None
        tag, image, reason = done
        if image is None:
            return tag, reason
        try:
            self.load(image)
        except ValueError as exc:    # (the walls leave no room for its sand)
            return tag, str(exc)
        self.counters["images_loaded"] += 1
        if tag.startswith("image:"):   # the initial image from now on
            self.image_spec, self.initial = tag[len("image:"):], image
        return None

    def load(self, rgba: np.ndarray) -> None:
        """Start again from an image: queued explosions and the scene's timeline go too."""
        self.sim.load_image(rgba)
        self.counters["explosions_dropped"] += len(self._explosions)
        self._explosions.clear()
        self.runner.restart()
        self.on_load()

    def reset(self) -> None:
        self.load(self.initial)

    def switch(self, sim: Simulation, scene: Scene, initial: np.ndarray, image_spec: str) -> None:
        """Go on with another simulation and scene (a scene switch; ``sim`` holds ``initial``
        already): the explosions queued for the old canvas and an image decoding for it are dropped
        (counted), the pause and the clock of the last tick carry over."""
        self._forgive()    # (owed to the old canvas)
        self.sim, self.initial, self.image_spec = sim, initial, image_spec
        self.runner = SceneRunner(scene, sim)
        self.counters["explosions_dropped"] += len(self._explosions)
        self._explosions.clear()
        self.loader.drop()

    def values(self) -> dict[str, Any]:
        """Its figures for ~/stats and /diagnostics."""
        return {"steps": self.sim.steps, "sim_time": round(self.sim.sim_time, 6), "dropped_s": round(self.dropped_s, 4),
                "behind_s": round(self.behind_s, 4),
                "paused": int(self.paused), "idle": int(self.sim.idle),
                "active_fraction": round(self.sim.active_fraction(), 4), "emitted": self.runner.emitted,
                "scene_explosions_dropped": self.runner.explosions_dropped,
                "explosions_queued": len(self._explosions), "loading": int(self.loader.busy),
                "displaced": self.sim.displaced, "bodies": len(self.sim.bodies)}

    def close(self) -> None:
        self.loader.close()
