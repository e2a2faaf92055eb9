"""A simulation's simulated time: the steps run, the fraction of a step carried between frames,
the 8-bit carries of sub-code accelerations, the explosions queued for the next step, and the
inputs of each batch of steps made from them."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .backends import Explosion, StepBatch
from .config import SimConfig
from .forces import StepClock, active_families
from .model import BORDER_CODES, SPEED_CODE_MAX, scan_orders, step_salts

#: rgba8: at most this many speed codes of gravity in one step (2·max_speed)
GRAVITY_CODES_CAP = 2 * SPEED_CODE_MAX


class Timeline:
    """Where a simulation is in simulated time, and what its next steps take."""

    def __init__(self, config: SimConfig):
        self.steps = 0                          # steps run since construction
        self.carry = 0.0                        # fraction of a step carried between frames
        self.gravity_carry = np.zeros(2)        # rgba8: sub-quantum gravity not yet applied
        self.accel_carry: dict[object, np.ndarray] = {}   # the same, per key a force family names (StepClock)
        self.pending: list[Explosion] = []      # explosions for the next step
        self._families = active_families(config.forces)

    def set_forces(self, config: SimConfig) -> None:
        """The configuration's forces changed (their kinds and order kept): records from them now on."""
        self._families = active_families(config.forces)

    def restart(self) -> None:
        """After a load: no explosion queued, no carry (the step count goes on)."""
        self.pending.clear()
        self.gravity_carry[:] = 0.0
        self.accel_carry.clear()

    def frame_steps(self, seconds: float, time_scale: float, max_speed: float) -> tuple[int, float]:
        """The whole steps a frame of ``seconds`` takes, and the fraction it leaves to the next
        frame (the caller keeps it in :attr:`carry` once it accepts the frame)."""
        wanted = seconds * time_scale * max_speed + self.carry
        n = math.floor(wanted)
        return n, wanted - n

    def next_batch(self, cfg: SimConfig, n: int) -> StepBatch:
        """The inputs of the next ``n`` steps (the step count moves past them)."""
        steps = np.arange(self.steps, self.steps + n)
        explosions, self.pending = tuple(self.pending), []
        if cfg.precision == "float":    # the same increment every step
            gravity = np.tile(self._increment(cfg, cfg.gravity, self.gravity_carry), (n, 1))
        else:
            gravity = np.array([self._increment(cfg, cfg.gravity, self.gravity_carry) for _ in range(n)])
        forces = {family.name: [] for family, _ in self._families}
        for step in steps if self._families else ():
            clock = self._clock(cfg, int(step))
            for (family, members), records in zip(self._families, forces.values()):
                records.append(family.records(members, clock))
        self.steps += n
        return StepBatch(gravity=gravity, scan_order=scan_orders(cfg.seed, steps), salt=step_salts(cfg.seed, steps),
                         forces=forces, explosions=explosions, borders=tuple(BORDER_CODES[b] for b in cfg.borders),
                         bounce=cfg.bounce, transfer_ratio=cfg.transfer_ratio)

    def _clock(self, cfg: SimConfig, step: int) -> StepClock:
        """What the force families' records of a step are made from."""
        def carried(accel: Sequence[float], key) -> np.ndarray:   # an acceleration's rgba8 carry, by key
            return self._increment(cfg, accel, self.accel_carry.setdefault(key, np.zeros(2)))
        return StepClock(t=step / cfg.max_speed, dt=float(cfg.step_constants.dt), step=step, width=cfg.width,
                         height=cfg.height, max_speed=cfg.max_speed, rgba8=cfg.precision == "rgba8",
                         increment=carried)

    @staticmethod
    def _increment(cfg: SimConfig, accel: Sequence[float], carry: np.ndarray) -> np.ndarray:
        """One step's speed increment of a uniform acceleration (px/s²)."""
        dt = cfg.step_constants.dt
        if cfg.precision == "float":
            return np.array(accel, np.float32) * dt
        # 8-bit speeds: carry what is below one code until it adds up to one,
        # so small accelerations still act (DESIGN.md §1).
        carry += np.array(accel) * (float(dt) * SPEED_CODE_MAX / cfg.max_speed)
        whole = np.clip(np.trunc(carry), -GRAVITY_CODES_CAP, GRAVITY_CODES_CAP)
        carry -= np.trunc(carry)
        return whole.astype(np.int32)
