"""The checks every entry point shares, and the limits they hold values to.

Each ``check_*`` function returns the value it was given (normalised where
it says so) or raises :class:`ValueError` naming the value and what is
accepted. The library, the scene parser, the force registry and the node
all validate through these, so a limit is written once. This module imports
nothing of the package: it sits under every layer.
"""

from __future__ import annotations

import math
import numbers
from typing import Sequence

#: canvas side limit without a GL context; the GL backend also checks its context's GL_MAX_TEXTURE_SIZE
MAX_SIDE = 16384
#: upper bound on pixels, whatever the side limits allow (memory guard)
MAX_PIXELS = 16384 * 16384
MAX_SPEED_RANGE = (1.0, 100_000.0)   # px/s; the step is 1/max_speed s
GRAVITY_LIMIT = 1e9                   # px/s², per component
STRENGTH_LIMIT = 1e9                  # px/s, explosions
COORD_LIMIT = 1e7                     # px: explosion centres and stamp origins beyond this are refused


def show_number(value: float) -> str:
    """A number as it must be shown in a message: exactly enough to tell it from
    a bound (``repr``), integral values without a fraction."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return repr(value) if isinstance(value, float) else str(value)


def is_int(value) -> bool:
    """An integer (numpy's too), and not a bool (YAML and ROS both hand out bools)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_number(value) -> bool:
    """A real number (an int or a float, numpy's too), and not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_int(name: str, value: int, low: int, high: int) -> int:
    """Return ``value``; ValueError unless it is an integer in [low, high]."""
    if not is_int(value):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{show_number(low)}, {show_number(high)}], got {value}")
    return value


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float; ValueError unless it is a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return number


def check_range(name: str, value: float, low: float, high: float) -> float:
    """Return ``value`` as float; ValueError unless finite and in [low, high]."""
    number = check_finite(name, value)
    if not low <= number <= high:
        raise ValueError(f"{name} must be in [{show_number(low)}, {show_number(high)}], got {show_number(number)}")
    return number


def check_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return ``value``; ValueError unless it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value


def check_vector(name: str, value: Sequence[float], limit: float) -> tuple[float, float]:
    """Return a finite 2-vector with components within ±limit."""
    try:
        x, y = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair [x, y], got {value!r}") from None
    return (check_range(f"{name}[0]", x, -limit, limit),
            check_range(f"{name}[1]", y, -limit, limit))


def check_bool(name: str, value: bool) -> bool:
    """Return ``value``; ValueError unless it is True or False."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return value
