"""Constants and small rules of the step shared by every backend.

Every backend imports these (the shaders get them written in as constants,
the compiled step as globals), so that they cannot drift apart: the
neighbour ring, the intent codes, the tie-break rotation and the 8-bit
speed/move encoding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: The 8 neighbour offsets (dx, dy), y down, in ring order. The gather scan
#: starts at a position of this ring and runs in a direction, both drawn per
#: step (:func:`scan_order`), so no direction is favoured.
RING: tuple[tuple[int, int], ...] = (
    (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
)

#: Granular sliding: a unit move in ring direction k that a particle blocks turns by 45° to a free
#: neighbouring direction, k + SLIDE_TURN first where the pixel's coin (pixel_coin) is 1 and
#: k - SLIDE_TURN first where it is 0 (for a move down: the down-right diagonal first on a 1).
SLIDE_TURN = -1

#: The angle of repose (SimConfig.repose_angle): the degrees it takes, and how far sideways (px) a
#: particle looks for the surface falling away (the angle's resolution is about 1/REPOSE_WINDOW).
REPOSE_RANGE = (15.0, 45.0)
REPOSE_WINDOW = 16


def repose_depths(angle: float) -> tuple[int, ...]:
    """For the angle of repose ``angle`` (degrees), one depth d_j for each j = 2 .. REPOSE_WINDOW:
    a particle whose move along an axis is blocked steps sideways where, j pixels to that side with
    the row between free, the pixel d_j deeper along the move is free too (the surface falls there
    by more than d_j = floor(j·tan(angle)) + 1, steeper than the angle). j = 1 is the 45° slide's
    own pixel. Integers worked out once here, so every backend applies the same rule."""
    return tuple(depth(j, angle) for j in range(2, REPOSE_WINDOW + 1))


#: the steepest threshold a tilted side of the angle of repose takes (its tangent stays finite)
TILTED_MAX = 89.0


def depth(j: int, angle: float) -> int:
    """How much deeper than the row (px) the surface j px to the side must lie for a slope steeper
    than ``angle`` (degrees, any in (-90, 90)): floor(j·tan(angle)) + 1; j = 1 is the diagonal's, whose
    own pixel lies 1 deeper (steeper than 45°: more, a pixel free that far below it too)."""
    slope = math.tan(math.radians(min(angle, TILTED_MAX)))
    return math.floor(j * slope - 1e-9) + 1 if j == 1 else math.floor(j * slope + 1e-9) + 1


@dataclass(frozen=True)
class Lean:
    """Gravity off the grid's axes, as the angle of repose reads it: ``major`` its larger component's axis
    (0: x, 1: y; y where they are equal), ``sign`` the sign of the smaller one (0: along an axis, where
    nothing of this applies) and ``tilt`` its angle from the major axis (degrees, 0-45)."""

    major: int
    sign: int
    tilt: float


def lean(gravity) -> Lean:
    """The :class:`Lean` of a step's gravity increment (gx, gy)."""
    gx, gy = float(gravity[0]), float(gravity[1])
    major = 1 if abs(gy) >= abs(gx) else 0
    minor = gx if major else gy
    big = abs(gy if major else gx)
    tilt = math.degrees(math.atan2(abs(minor), big)) if big else 0.0
    return Lean(major, int(np.sign(minor)) if big else 0, tilt)


def tilted_depths(angle: float, tilt: float) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """For a move along gravity's major axis under gravity tilted by ``tilt``: the depths of
    :func:`repose_depths` for j = 1 .. REPOSE_WINDOW (j = 1: the diagonal's), toward the side gravity
    leans to (the surface there holds at ``angle`` - tilt) and toward the other (``angle`` + tilt), so
    that a slope holds at ``angle`` against gravity's own direction on both sides."""
    return tuple(tuple(depth(j, angle + sign * tilt) for j in range(1, REPOSE_WINDOW + 1)) for sign in (-1, 1))


#: Intent / delete-signal codes besides a ring index 0..7.
NONE = 8      # no move (or a move blocked by a wall)
LEAVE = 9     # moves out through an open side and is gone

#: Border kinds, in the order the shaders encode them.
BORDER_CODES = {"closed": 0, "open": 1, "bounce": 2}

#: The GL intent textures store code + INTENT_BIAS for a particle and 0 for an
#: empty pixel, in the bits CODE_MASK; REST_BIT flags a particle resting.
INTENT_BIAS = 1
CODE_MASK = 15
REST_BIT = 16

#: 8-bit mode: speed codes s in [-127, 127] (1 code = max_speed/127 px/s),
#: move codes m (1 code = 1/254 px, so one step of speed s moves 2s codes
#: exactly); both stored as byte = code + 128.
SPEED_CODE_MAX = 127
MOVE_CODES_PER_PX = 254
CODE_OFFSET = 128


def opposite(index: int) -> int:
    """Ring index of the offset pointing the other way."""
    return (index + 4) % 8


def _step_hashes(seed: int, steps: np.ndarray) -> np.ndarray:
    """A splitmix64-style mix of seed and each step (uint64 arithmetic, which wraps): consecutive
    steps get unrelated values, and the same (seed, step) always the same one."""
    u = np.uint64
    with np.errstate(over="ignore"):
        z = (np.full(len(steps), seed, u) * u(0x9E3779B97F4A7C15) + np.asarray(steps, u) * u(0xBF58476D1CE4E5B9)
             + u(0x94D049BB133111EB))
        z = (z ^ (z >> u(30))) * u(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> u(27))) * u(0x94D049BB133111EB)
    return z ^ (z >> u(31))


def scan_rotations(seed: int, steps: np.ndarray) -> np.ndarray:
    """Start position (ring index) of the gather scan of each step."""
    return (_step_hashes(seed, steps) % np.uint64(8)).astype(np.int64)


#: bit of a scan order that makes the gather scan run counter-clockwise
SCAN_BACKWARDS = 8


def scan_orders(seed: int, steps: np.ndarray) -> np.ndarray:
    """The gather scan of each step: its start (bits 0-2, :func:`scan_rotations`)
    and its direction (bit 3: counter-clockwise). A scan that always runs one
    way favours one of two contenders 3:1 for most starts; with the direction
    drawn too, a contender ring distance d after the other wins (8 − d)/8 of
    the clockwise scans and d/8 of the others: one half in all."""
    return (_step_hashes(seed, steps) % np.uint64(16)).astype(np.int64)


def scan_ring(j: int, order: int) -> int:
    """Ring index of the j-th neighbour (0..7) a gather scan of ``order`` looks at."""
    return ((order - j) if order & SCAN_BACKWARDS else (order + j)) & 7


def step_salts(seed: int, steps: np.ndarray) -> np.ndarray:
    """32-bit per-step salt of the per-pixel hash (granular sliding's coin), for each step."""
    u = np.uint64
    with np.errstate(over="ignore"):
        salt = (scan_rotations(seed, steps).astype(u) * u(0x01000193) + np.asarray(steps, u) * u(0x9E3779B1)
                + u(seed) * u(0x85EBCA77))
    return (salt & u(0xFFFFFFFF)).astype(np.int64)


#: the per-pixel coin's hash: multipliers of x, y and the mix, and its three shifts
COIN_X, COIN_Y, COIN_MIX = 0x9E3779B1, 0x85EBCA77, 0x2C1B3C6D
COIN_SHIFTS = (15, 12, 16)


def pixel_coin(x, y, salt: int):
    """One pseudo-random bit per pixel: 0 or 1, the same in numpy and GLSL
    (uint32 arithmetic that wraps)."""
    with np.errstate(over="ignore"):
        h = (np.uint32(x) * np.uint32(COIN_X) + np.uint32(y) * np.uint32(COIN_Y)
             + np.uint32(salt))
        h = h ^ (h >> np.uint32(COIN_SHIFTS[0]))
        h = h * np.uint32(COIN_MIX)
        h = h ^ (h >> np.uint32(COIN_SHIFTS[1]))
    return ((h >> np.uint32(COIN_SHIFTS[2])) & np.uint32(1)).astype(np.int32)


def step_dt(max_speed: float) -> np.float32:
    """The step length 1/max_speed as the float32 every backend uses."""
    return np.float32(1.0 / max_speed)


def rest_speed2(max_speed: float) -> np.float32:
    """Squared speed (float32) at or below which a particle pressed into a
    support comes to rest under the rest rule: one 8-bit speed code,
    max_speed/127, at which a particle takes 127 steps to move a pixel.
    Float speeds that transfers shrink geometrically would otherwise never
    reach exactly 0 (they stall at the smallest denormal)."""
    v = np.float32(max_speed) / np.float32(SPEED_CODE_MAX)
    return np.float32(v * v)


def clamp_target(max_speed: float) -> np.float32:
    """Speed a clamped particle is scaled to: a hair under max_speed, so the
    float32 rounding of the scaling can never leave |v| above the bound."""
    return np.float32(max_speed * (1.0 - 1e-6))


@dataclass(frozen=True)
class StepConstants:
    """Every number a step derives from ``max_speed``, as the float32 each backend uses (the
    reference's arithmetic, the compiled step's precision records, GL's uniforms): worked out
    here once (:func:`step_constants`), so that no backend derives one of its own."""

    max_speed: np.float32
    dt: np.float32             # the step's length, 1/max_speed s
    half_dt: np.float32        # half of it (the move's integrator)
    max2: np.float32           # max_speed²: a speed² above it is clamped
    clamp_target: np.float32   # what a clamped speed is scaled to (clamp_target)
    rest2: np.float32          # the rest rule's speed² (rest_speed2)
    code_scale: np.float32     # px/s → 8-bit speed codes
    push_cap: np.float32       # rgba8: an explosion's push is capped at 2·max_speed px/s


@lru_cache(maxsize=64)
def step_constants(max_speed: float) -> StepConstants:
    """The step's constants for ``max_speed`` (px/s)."""
    ms = np.float32(max_speed)
    dt = step_dt(max_speed)
    return StepConstants(max_speed=ms, dt=dt, half_dt=np.float32(dt * np.float32(0.5)), max2=np.float32(ms * ms),
                         clamp_target=clamp_target(max_speed), rest2=rest_speed2(max_speed),
                         code_scale=np.float32(SPEED_CODE_MAX / max_speed), push_cap=np.float32(2) * ms)


def speed_to_codes(v: np.ndarray, max_speed: float) -> np.ndarray:
    """px/s → 8-bit speed codes (round to nearest, clipped to the code range)."""
    codes = np.floor(np.asarray(v, np.float64) * SPEED_CODE_MAX / max_speed + 0.5)
    return np.clip(codes, -SPEED_CODE_MAX, SPEED_CODE_MAX).astype(np.int32)


def codes_to_speed(codes: np.ndarray, max_speed: float) -> np.ndarray:
    """8-bit speed codes → px/s as float32."""
    return (codes.astype(np.float32) * np.float32(max_speed / SPEED_CODE_MAX)).astype(np.float32)


def speed_color(speed: np.ndarray, max_speed: float) -> np.ndarray:
    """The original's colour encoding of speed: r, g = 0.5 + v/(2·max_speed).

    Returns HxWx4 uint8 (b = 0, a = 255) from HxWx2 float px/s.
    """
    h, w = speed.shape[:2]
    out = np.zeros((h, w, 4), np.uint8)
    rg = 0.5 + speed.astype(np.float32) / np.float32(2.0 * max_speed)
    out[..., :2] = np.clip(np.rint(rg * 255.0), 0, 255).astype(np.uint8)
    out[..., 3] = 255
    return out
