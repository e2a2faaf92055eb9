"""The checks of :class:`~pixelsand_ros.simulation.Simulation`'s arguments: each returns the value
normalised, or raises ValueError saying what was wrong and what is accepted, before anything
changes."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .backends import Explosion
from .validate import COORD_LIMIT, MAX_SIDE, STRENGTH_LIMIT, check_range, check_vector, is_int, shown


def check_image(rgba, height: int, width: int) -> None:
    """A whole canvas: HxWx4 uint8."""
    want = (height, width, 4)
    if not isinstance(rgba, np.ndarray):
        raise ValueError(f"image must be a numpy array of shape {want} and dtype uint8, got {type(rgba).__name__}")
    if rgba.dtype != np.uint8:
        raise ValueError(f"image must have dtype uint8, got {rgba.dtype}")
    if rgba.shape != want:
        raise ValueError(f"image must have shape {want} (height, width, RGBA), got {rgba.shape}")


def check_speed(speed, rgba: np.ndarray, max_speed: float) -> np.ndarray:
    """Initial speeds for ``rgba``: HxWx2 float, finite, |v| <= max_speed; zero where not given
    or where the pixel is empty."""
    h, w = rgba.shape[:2]
    if speed is None:
        return np.zeros((h, w, 2), np.float32)
    if not isinstance(speed, np.ndarray) or speed.shape != (h, w, 2) or speed.dtype.kind != "f":
        raise ValueError(f"speed must be a float numpy array of shape {(h, w, 2)}, got "
                         f"{getattr(speed, 'shape', type(speed).__name__)} {getattr(speed, 'dtype', '')}")
    speed = speed.astype(np.float32)
    if not np.isfinite(speed).all():
        raise ValueError("speed must be finite everywhere")
    top = float(np.sqrt((speed.astype(np.float64) ** 2).sum(-1)).max(initial=0.0))
    if top > max_speed:
        raise ValueError(f"speed magnitudes must be at most max_speed={max_speed:g}, got {top:g}")
    return np.where(rgba[..., 3:4] > 0, speed, np.float32(0)).astype(np.float32)


def check_explosion(x: float, y: float, strength: float, radius: float) -> Explosion:
    """An explosion's centre (px), strength (px/s) and radius (px, > 0)."""
    x = check_range("explosion x", x, -COORD_LIMIT, COORD_LIMIT)
    y = check_range("explosion y", y, -COORD_LIMIT, COORD_LIMIT)
    strength = check_range("explosion strength", strength, -STRENGTH_LIMIT, STRENGTH_LIMIT)
    radius = check_range("explosion radius", radius, 0.0, COORD_LIMIT)
    if radius <= 0:
        raise ValueError(f"explosion radius must be > 0, got {radius:g}")
    return Explosion(x, y, strength, radius)


def check_shift(dx, dy) -> tuple[int, int]:
    for name, v in (("dx", dx), ("dy", dy)):
        if not is_int(v):
            raise ValueError(f"shift {name} must be an integer number of pixels, got {shown(v)}")
    return int(dx), int(dy)


def check_stamp(rgba, x, y, speed: Sequence[float], max_speed: float) -> tuple[int, int, np.ndarray]:
    """A stamp: an image of any size (sides up to MAX_SIDE) placed at integer (x, y), moving at
    ``speed`` (at most max_speed); returns x, y and the speed as float32."""
    if not isinstance(rgba, np.ndarray) or rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4 \
            or min(rgba.shape[:2]) < 1:
        raise ValueError("stamp must be a numpy array of shape (height, width, 4) and dtype uint8, got "
                         f"{getattr(rgba, 'shape', type(rgba).__name__)} {getattr(rgba, 'dtype', '')}")
    if max(rgba.shape[:2]) > MAX_SIDE:
        raise ValueError(f"stamp sides must be at most {MAX_SIDE}, got {rgba.shape[1]}x{rgba.shape[0]}")
    for name, v in (("x", x), ("y", y)):
        if not is_int(v) or abs(v) > COORD_LIMIT:
            raise ValueError(f"stamp {name} must be an integer within ±{COORD_LIMIT:g}, got {shown(v)}")
    vx, vy = check_vector("stamp speed", speed, max_speed)
    if math.hypot(vx, vy) > max_speed:
        raise ValueError(f"stamp speed must be at most max_speed={max_speed:g} px/s, got {math.hypot(vx, vy):g}")
    return int(x), int(y), np.array((vx, vy), np.float32)


def check_buffer(what: str, buffer, sizes: dict[str, int], pixels: int) -> None:
    """A buffer for ``read_into``: writable, exactly ``pixels`` · sizes[what] bytes."""
    if not isinstance(what, str) or what not in sizes:
        raise ValueError(f"what must be one of {', '.join(sizes)}, got {shown(what)}")
    want = pixels * sizes[what]
    try:
        view = memoryview(buffer)
    except TypeError:
        raise ValueError(f"buffer must be a writable bytes-like object, got {shown(buffer)}") from None
    if view.readonly or view.nbytes != want:
        raise ValueError(f"buffer must be writable and hold exactly {want} bytes for {what}, "
                         f"got {view.nbytes}{' read-only' if view.readonly else ''}")


def check_walled(walled: bool) -> None:
    """Walls and bodies need a simulation made with the wall rule."""
    if not walled:
        raise ValueError("walls and bodies need the wall rule compiled in: make the simulation with "
                         "SimConfig(walls=True) (a scene with walls: has it)")


def check_walls(mask, height: int, width: int, walled: bool) -> np.ndarray:
    """Wall cells: an HxW bool array (or 0/1 integers), on a simulation made with the wall rule."""
    check_walled(walled)
    want = (height, width)
    if not isinstance(mask, np.ndarray) or mask.shape != want:
        raise ValueError(f"walls must be a numpy array of shape {want} (height, width), got "
                         f"{getattr(mask, 'shape', type(mask).__name__)}")
    if mask.dtype != bool and not (mask.dtype.kind in "iu" and np.isin(mask, (0, 1)).all()):
        raise ValueError(f"walls must be bool (or integers 0 and 1), got dtype {mask.dtype}")
    return np.ascontiguousarray(mask, bool).copy()
