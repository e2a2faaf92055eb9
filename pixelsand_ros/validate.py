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
import os
import reprlib
from typing import Any, Sequence

#: canvas side limit without a GL context; the GL backend also checks its context's GL_MAX_TEXTURE_SIZE
MAX_SIDE = 16384
#: upper bound on pixels, whatever the side limits allow (memory guard)
MAX_PIXELS = 16384 * 16384
MAX_SPEED_RANGE = (1.0, 100_000.0)   # px/s; the step is 1/max_speed s
GRAVITY_LIMIT = 1e9                   # px/s², per component
STRENGTH_LIMIT = 1e9                  # px/s, explosions
COORD_LIMIT = 1e7                     # px: explosion centres and stamp origins beyond this are refused


class _Short(reprlib.Repr):
    """repr cut short: a few items of each container, a few levels deep, long strings and
    numbers elided (and an integer too long for ``repr`` itself described)."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxstring, self.maxother, self.maxlong = 2, 60, 60, 40
        self.maxlist = self.maxtuple = self.maxdict = self.maxset = self.maxfrozenset = 5

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 128:    # (an int of more than 4300 digits has no repr at all)
            digits = int(x.bit_length() * math.log10(2)) + 1     # (this or one more: bits say too little)
            digits -= abs(x) < 10 ** (digits - 1)
            return f"{'-' if x < 0 else ''}an integer of {digits} digits"
        return super().repr_int(x, level)


_SHORT = _Short()


def shown(value: Any) -> str:
    """A value as a message shows it: its repr, cut short, so that a 30 MB string, a list of a
    million items or a huge integer makes a one-line message."""
    return _SHORT.repr(value)


def shown_path(path: Any) -> str:
    """A path as a message shows it: quoted, and cut in the middle past 200 characters."""
    text = repr(str(path))
    return text if len(text) <= 200 else text[:100] + "…" + text[-99:]


def show_number(value: float) -> str:
    """A number as it must be shown in a message: exactly enough to tell it from
    a bound (``repr``), integral values without a fraction."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return repr(value) if isinstance(value, float) else shown(value)


def is_int(value) -> bool:
    """An integer (numpy's too), and not a bool (YAML and ROS both hand out bools)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_number(value) -> bool:
    """A real number (an int or a float, numpy's too), and not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_int(name: str, value: int, low: int, high: int) -> int:
    """Return ``value``; ValueError unless it is an integer in [low, high]."""
    if not is_int(value):
        raise ValueError(f"{name} must be an integer, got {shown(value)}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{show_number(low)}, {show_number(high)}], got {show_number(value)}")
    return value


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float; ValueError unless it is a finite number that a float holds
    (an integer or a Fraction beyond ±1.8e308 is refused like infinity)."""
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(f"{name} must be a finite number within ±1.8e308, got {shown(value)}") from None
    except (TypeError, ValueError, ArithmeticError):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}")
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
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {shown(value)}")
    return value


def check_path(name: str, value: Any) -> Any:
    """Return ``value``; ValueError unless it is a path: a str or an os.PathLike, without NUL."""
    if isinstance(value, (str, os.PathLike)):
        text = os.fspath(value)
        if isinstance(text, str) and "\0" not in text:
            return value
    raise ValueError(f"{name} must be a file path (a string without NUL), got {shown(value)}")


def check_rgba(name: str, value: Any) -> Any:
    """Return ``value``; ValueError unless it is a non-empty HxWx4 uint8 numpy array."""
    import numpy as np
    if not (isinstance(value, np.ndarray) and value.ndim == 3 and value.shape[2] == 4 and value.dtype == np.uint8
            and value.size):
        got = f"{value.dtype} {value.shape}" if isinstance(value, np.ndarray) else shown(value)
        raise ValueError(f"{name} must be a non-empty HxWx4 uint8 numpy array, got {got}")
    return value


def check_size(name: str, width: Any, height: Any) -> tuple[int, int]:
    """Return (width, height); ValueError unless both are integers in [1, MAX_SIDE] and the
    pixels at most MAX_PIXELS."""
    check_int(f"{name} width", width, 1, MAX_SIDE)
    check_int(f"{name} height", height, 1, MAX_SIDE)
    if width * height > MAX_PIXELS:
        raise ValueError(f"{name} must have at most {MAX_PIXELS} pixels, got {width}x{height}")
    return int(width), int(height)


def check_vector(name: str, value: Sequence[float], limit: float) -> tuple[float, float]:
    """Return a finite 2-vector with components within ±limit."""
    try:
        x, y = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair [x, y], got {shown(value)}") from None
    return (check_range(f"{name}[0]", x, -limit, limit),
            check_range(f"{name}[1]", y, -limit, limit))


def check_bool(name: str, value: bool) -> bool:
    """Return ``value``; ValueError unless it is True or False."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {shown(value)}")
    return value
