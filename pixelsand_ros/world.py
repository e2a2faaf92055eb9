"""Where a canvas lies in a robot's world: the mapping between its pixels and a TF frame in
metres, as nav_msgs/MapMetaData places a map.

The canvas's bottom-left corner lies at ``origin`` (x, y, yaw) in the frame; its x axis (image
right) points along yaw and its up (image rows run top-down, so up is −row) 90° to the left of
it (REP 103: x forward, y left, z up). A pixel is ``resolution`` metres on a side. Pixel (i, j)
(column i, row j from the top) has its centre at (i + 0.5, j + 0.5) in pixel coordinates, which
is ((i + 0.5)·resolution, (H − j − 0.5)·resolution) from the corner along the canvas's axes.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from .validate import COORD_LIMIT, check_finite, check_range, shown

#: resolution bounds, m/px
RESOLUTION_RANGE = (1e-6, 1e6)


@dataclass(frozen=True)
class World:
    """A canvas of ``width`` × ``height`` px placed in ``frame`` (see the module docstring)."""

    frame: str
    resolution: float
    origin: tuple[float, float, float]
    width: int
    height: int

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str) or not self.frame or "\0" in self.frame:
            raise ValueError(f"world frame must be a non-empty frame name without NUL, got {shown(self.frame)}")
        check_range("resolution", self.resolution, *RESOLUTION_RANGE)
        object.__setattr__(self, "origin", check_origin("origin", self.origin))

    # -- points ------------------------------------------------------------------------------------
    def to_pixels(self, x: float, y: float) -> tuple[float, float]:
        """A point of the frame (m) in pixel coordinates (x right, y down, from the top-left corner)."""
        u, v = self._unrotate(x - self.origin[0], y - self.origin[1])
        return u / self.resolution, self.height - v / self.resolution

    def to_world(self, px, py):
        """Pixel coordinates (scalars or arrays) as points of the frame (m)."""
        u = np.asarray(px, np.float64) * self.resolution
        v = (self.height - np.asarray(py, np.float64)) * self.resolution
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        return self.origin[0] + c * u - s * v, self.origin[1] + s * u + c * v

    # -- vectors -----------------------------------------------------------------------------------
    def vector_to_pixels(self, vx: float, vy: float) -> tuple[float, float]:
        """A vector of the frame (m/s, m/s²) as the canvas's (px/s, px/s², y down)."""
        u, v = self._unrotate(vx, vy)
        return u / self.resolution, -v / self.resolution

    def length_to_pixels(self, metres: float) -> float:
        return metres / self.resolution

    def _unrotate(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        return c * x + s * y, -s * x + c * y

    # -- what a map message says -------------------------------------------------------------------
    def map_origin(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """The pose of the canvas's bottom-left corner as MapMetaData.origin takes it: position
        (x, y, 0) and orientation as a quaternion (x, y, z, w) turned by yaw about z."""
        x, y, yaw = self.origin
        return (x, y, 0.0), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def check_origin(name: str, value) -> tuple[float, float, float]:
    """[x, y, yaw]: three finite numbers (m, m, rad)."""
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name} must be three numbers [x, y, yaw] (m, m, rad), got {shown(value)}") from None
    if len(items) != 3:
        raise ValueError(f"{name} must be three numbers [x, y, yaw] (m, m, rad), got {len(items)}")
    x, y = (check_range(f"{name}[{i}]", v, -COORD_LIMIT, COORD_LIMIT) for i, v in enumerate(items[:2]))
    yaw = check_finite(f"{name}[2]", items[2])
    if abs(yaw) > 1e3:
        raise ValueError(f"{name}[2] (yaw) must be within ±1000 rad, got {shown(yaw)}")
    return (x, y, yaw)


#: a point of ~/cloud: x, y, z (m) and rgb, float32 each, as RViz's PointCloud2 display and Foxglove
#: read them (rgb: the float32 whose bits are 0x00RRGGBB)
CLOUD_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4")])
#: OccupancyGrid values (nav_msgs: 0 free, 100 occupied)
FREE, OCCUPIED = 0, 100


def cloud_points(world: World, rgba: np.ndarray) -> np.ndarray:
    """One point per particle of ``rgba`` (HxWx4, row 0 on top) at its pixel centre in the frame,
    z = 0, in row-major order of the image."""
    words = np.ascontiguousarray(rgba).view(np.uint32).reshape(-1)    # a pixel a word: one pass finds them
    colour = words.byteswap() if sys.byteorder == "big" else words    # (as little-endian: 0xAABBGGRR)
    found = np.flatnonzero(colour >= np.uint32(1 << 24))
    rows, cols = np.divmod(found, rgba.shape[1])
    x, y = world.to_world(cols + 0.5, rows + 0.5)
    points = np.empty(len(found), CLOUD_DTYPE)
    points["x"], points["y"], points["z"] = x, y, 0.0
    c = colour[found]
    red, green, blue = c & np.uint32(0xFF), c & np.uint32(0xFF00), (c >> np.uint32(16)) & np.uint32(0xFF)
    packed = (red << np.uint32(16)) | green | blue
    points["rgb"] = packed.view(np.float32)
    return points


def occupancy(rgba: np.ndarray, walls: np.ndarray | None = None) -> np.ndarray:
    """The canvas as OccupancyGrid data: int8, OCCUPIED where a particle or a wall (HxW bool) is,
    FREE elsewhere, rows bottom-up (cell (0, 0) is the canvas's bottom-left pixel, at
    MapMetaData.origin)."""
    taken = rgba[..., 3] > 0 if walls is None else (rgba[..., 3] > 0) | walls
    return np.where(taken[::-1], np.int8(OCCUPIED), np.int8(FREE)).astype(np.int8)
