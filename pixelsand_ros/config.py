"""Simulation configuration and the validation every entry point shares.

Each ``check_*`` function raises :class:`ValueError` naming the value and what
is accepted; the library, the CLI and the node all validate through them.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Sequence

from .model import BORDER_CODES

PRECISIONS = ("float", "rgba8")
#: the backends by name: OpenGL compute, the compiled CPU step, the numpy reference
BACKENDS = ("gl", "cpu", "numpy")
#: what ``backend`` takes: a backend, or auto (GL on a hardware renderer, else the CPU backend)
BACKEND_CHOICES = ("auto",) + BACKENDS
#: most worker threads the CPU backend takes
MAX_THREADS = 256
BORDER_KINDS = tuple(BORDER_CODES)

MAX_SPEED_RANGE = (1.0, 100_000.0)        # px/s; the step is 1/max_speed s
GRAVITY_LIMIT = 1e9                        # px/s², per component
#: Canvas side limit without a GL context; the GL backend also checks its
#: context's GL_MAX_TEXTURE_SIZE.
MAX_SIDE = 16384
#: Upper bound on pixels, whatever the side limits allow (memory guard).
MAX_PIXELS = 16384 * 16384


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


def check_size(width: int, height: int, max_side: int = MAX_SIDE) -> tuple[int, int]:
    """Return (width, height); ValueError unless both are ints in [1, max_side]."""
    for name, value in (("width", width), ("height", height)):
        check_int(name, value, 1, max_side)
    if width * height > MAX_PIXELS:
        raise ValueError(f"width*height must be at most {MAX_PIXELS}, got {width * height}")
    return width, height


def check_vector(name: str, value: Sequence[float], limit: float) -> tuple[float, float]:
    """Return a finite 2-vector with components within ±limit."""
    try:
        x, y = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair [x, y], got {value!r}") from None
    return (check_range(f"{name}[0]", x, -limit, limit),
            check_range(f"{name}[1]", y, -limit, limit))


def check_borders(value: Sequence[str]) -> tuple[str, str, str, str]:
    """Return 4 border kinds (left, right, top, bottom); one kind means all four."""
    if isinstance(value, str):
        value = (value,)
    kinds = tuple(value)
    if len(kinds) == 1:
        kinds = kinds * 4
    if len(kinds) != 4:
        raise ValueError("borders must be 1 or 4 kinds (left, right, top, bottom), "
                         f"got {len(kinds)}")
    for side, kind in zip(("left", "right", "top", "bottom"), kinds):
        check_choice(f"borders ({side})", kind, BORDER_KINDS)
    return kinds  # type: ignore[return-value]


def check_seed(seed: int) -> int:
    """Return ``seed``; ValueError unless it is a non-negative 63-bit int."""
    if not is_int(seed) or not 0 <= seed < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2**63), got {seed!r}")
    return seed


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines a simulation. Validated on construction.

    Parameters
    ----------
    width, height
        Canvas size in pixels.
    max_speed
        Bound on |v| in px/s; one step lasts 1/max_speed s.
    precision
        ``"float"`` (32-bit speed and move) or ``"rgba8"`` (the original's
        8-bit encoding).
    gravity
        Uniform acceleration (x right, y down) in px/s².
    transfer_ratio
        Share of a blocked mover's speed passed to the particle it hits.
    seed
        Seeds the tie-break rotation; same seed, same inputs, same state.
    borders
        Kind of each side (left, right, top, bottom): closed, open or bounce.
    bounce
        Factor applied to the reflected speed component at bounce sides.
    backend
        ``"auto"`` (GL where the GL renderer is a hardware one, the compiled
        CPU backend where it is software or missing), ``"gl"`` (OpenGL
        compute), ``"cpu"`` (the step compiled for the CPU with numba) or
        ``"numpy"`` (the reference).
    threads
        Worker threads of the CPU backend; 0: every core the process may use.
    sliding
        Granular sliding: a particle whose vertical move is blocked by a
        particle may take a free diagonal instead, so sand forms piles.
    resting
        The rest rule: a particle pushed into a closed wall or into a
        resting particle loses the speed component into it (vertically only
        where sliding would find no free diagonal either). One so pressed
        and left with at most one 8-bit speed code (max_speed/127) rests:
        its speed is zeroed and it does not move. It stays resting while the
        supports take every speed it is given. Resting particles are solid
        for the next step, so a settled pile is a fixed point: nothing in it
        changes until something pushes it. Explosions wake what they push;
        pinned particles rest.
    skip_idle
        GL and CPU backends: run the step only where a particle that is not
        resting is near (GL: tiles with one in or next to them; CPU: rows
        with one within two rows), so with ``resting`` a settled pile costs
        nothing, and a step with nothing to do is left out whole. Never
        changes the result; off is for measuring what it saves.
    forces
        Forces beyond gravity and explosions (:mod:`pixelsand_ros.forces`);
        only the kinds listed are compiled in. At most one colour sort;
        accelerate and pin up to four each; noise winds and collects up to
        eight together (each a field of its own, applied in the order given).
    """

    width: int = 320
    height: int = 240
    max_speed: float = 240.0
    precision: str = "float"
    gravity: tuple[float, float] = (0.0, 300.0)
    transfer_ratio: float = 0.4
    seed: int = 0
    borders: tuple[str, str, str, str] = field(default=("closed",) * 4)
    bounce: float = 0.5
    backend: str = "auto"
    threads: int = 0
    sliding: bool = False
    resting: bool = False
    skip_idle: bool = True
    forces: tuple = ()

    def __post_init__(self) -> None:
        check_size(self.width, self.height)
        set_ = object.__setattr__  # frozen: normalise in place once
        set_(self, "max_speed", check_range("max_speed", self.max_speed, *MAX_SPEED_RANGE))
        check_choice("precision", self.precision, PRECISIONS)
        set_(self, "gravity", check_vector("gravity", self.gravity, GRAVITY_LIMIT))
        set_(self, "transfer_ratio", check_range("transfer_ratio", self.transfer_ratio, 0.0, 1.0))
        check_seed(self.seed)
        set_(self, "borders", check_borders(self.borders))
        set_(self, "bounce", check_range("bounce", self.bounce, 0.0, 1.0))
        check_choice("backend", self.backend, BACKEND_CHOICES)
        check_int("threads", self.threads, 0, MAX_THREADS)
        from .forces import FIELD_KINDS, MAX_FIELDS, MAX_PER_KIND
        kinds = [getattr(f, "kind", None) for f in self.forces]
        over = [k for k in set(kinds) if kinds.count(k) > MAX_PER_KIND.get(k, 1)]
        if sum(k in FIELD_KINDS for k in kinds) > MAX_FIELDS:
            over.append("noise_wind + collect")
        if None in kinds or over:
            limits = ", ".join(f"{k} up to {n}" for k, n in MAX_PER_KIND.items())
            raise ValueError(f"forces must be pixelsand_ros.forces objects, at most one of each kind ({limits}, "
                             f"noise_wind and collect up to {MAX_FIELDS} together); "
                             f"got {kinds}")
        for flag in ("sliding", "resting", "skip_idle"):
            if not isinstance(getattr(self, flag), bool):
                raise ValueError(f"{flag} must be true or false, got {getattr(self, flag)!r}")
