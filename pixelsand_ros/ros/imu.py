"""Gravity from an accelerometer (``~/imu``): which way is down in the image.

An accelerometer at rest measures the reaction to gravity, pointing up
(sensor_msgs/Imu, REP 145), so the gravity it means is minus its reading.
Two of its axes, each possibly flipped, are taken to point along image x
(right) and image y (down); the reading projected onto them, times a scale
in px/s² per m/s², is the canvas's gravity. ROS-free, so the node's
parameter table can name what it accepts.
"""

from __future__ import annotations

from typing import Sequence

from ..validate import shown

#: the axes of the IMU's frame, each possibly flipped
AXES = ("x", "-x", "y", "-y", "z", "-z")
#: a REP 103 body (x forward, y left, z up) seen from behind: image right is the body's right (-y),
#: image down is the body's down (-z); at rest the sand falls down the image, rolled right it slides right
DEFAULT_AXES = ("-y", "-z")


def check_axes(name: str, value: Sequence[str]) -> tuple[str, str]:
    """The two IMU axes along image x and y, or ValueError saying what is accepted."""
    items = tuple(value) if isinstance(value, (list, tuple)) else (value,)
    if len(items) != 2 or not all(isinstance(a, str) and a in AXES for a in items):
        raise ValueError(f"{name} must be two IMU axes, for image x (right) and image y (down), each one of "
                         f"{', '.join(AXES)}; got {shown(list(items))}")
    if items[0][-1] == items[1][-1]:
        raise ValueError(f"{name} must name two different IMU axes; got {shown(list(items))}")
    return items  # type: ignore[return-value]


def image_gravity(accel: Sequence[float], axes: Sequence[str], scale: float) -> tuple[float, float]:
    """The gravity (px/s², x right, y down) that an accelerometer reading (m/s²) means.

    Parameters
    ----------
    accel
        linear_acceleration (x, y, z) of the IMU's frame, m/s².
    axes
        The IMU axes that point along image x and image y (see :data:`AXES`).
    scale
        px/s² per m/s².
    """
    def along(axis: str) -> float:
        sign = -1.0 if axis.startswith("-") else 1.0
        return sign * accel["xyz".index(axis[-1])]
    return (-scale * along(axes[0]), -scale * along(axes[1]))
