"""Per-pixel rules in compiled form: what the compiled CPU step
(``backends/cpu``) and the force families' compiled rules (``forces/*``)
share.

- :func:`jit`: numba's ``njit`` (cached on disk, no GIL, numpy's error
  model) where numba is installed, the plain function otherwise (nothing
  calls it then: the CPU backend needs numba).
- :func:`unlikely`: a condition marked as seldom true, so that what a branch on it guards is
  computed only when it is taken.
- The scalar rules every precision shares (:func:`round_half_away`,
  :func:`pixel_coin`, :func:`in_region`). A rule called per pixel takes
  scalars only: a compiled call that passes an array counts its references
  (atomically), which costs more than the rule.
- The two precisions as types: a step's constants travel in a
  :class:`Floats` or a :class:`Rgba8` record, and the arithmetic that
  differs between them (:func:`as_speed`, :func:`times`, :func:`clamp`, …)
  is chosen by that record's type when numba compiles, so one rule serves
  both precisions with no branch at run time. Each mirrors the method of the
  same name of ``backends.canvas.FloatArith`` / ``Rgba8Arith`` (the
  reference's), operation for operation. :func:`by_record` does the same
  for any record type (the CPU sweep's rules with an angle of repose).
"""

from __future__ import annotations

import sys
from typing import Callable, NamedTuple

import numpy as np

from .compile_cache import cached
from .model import COIN_MIX, COIN_SHIFTS, COIN_X, COIN_Y, MOVE_CODES_PER_PX, SPEED_CODE_MAX

try:
    import numba
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic, overload

    from . import link_only
except ImportError:     # the GL and numpy backends run without it
    numba = None

F32 = np.float32
MASK32 = 0xFFFFFFFF
HALF_MOVE = MOVE_CODES_PER_PX // 2
CODE_MAX2 = F32(SPEED_CODE_MAX * SPEED_CODE_MAX)
#: where alpha sits in an RGBA8 pixel read as one uint32
ALPHA_SHIFT = 24 if sys.byteorder == "little" else 0


def jit(fn: Callable | None = None, *, inner: bool = False, inline: bool = False,
        parallel: bool = False, counted: bool = True, addressed: bool = False) -> Callable:
    """``fn`` compiled by numba on first call (cached on disk: compile_cache.py), or ``fn`` itself
    without numba.

    ``inner``: called from compiled code only, so no Python wrapper is made for it (for a
    function of large records, boxing and unboxing them is most of what it costs to compile).
    ``inline``: inner, and inlined where it is called (a call that passes arrays counts their
    references, and passing large records costs more than a short row's work). LLVM inlines it
    (``forceinline``): numba types and lowers it once, where inlining it into numba's own IR (its
    ``inline="always"``) typed it again in every caller, and took twice as long to compile.
    ``parallel``: its ``prange`` loops run on numba's threads.
    ``counted=False``: views it makes of the arrays it is given count no references (numba's
    runtime is off in it: it cannot allocate). A view counts its parent's references atomically,
    which in a loop over rows costs more than a short row's work.
    ``addressed``: inner, and called through its address (``backends/cpu/kernels.py``), so it has
    machine code of its own; any other inner function without ``parallel`` is only linked into its
    callers and compiled no further than that (link_only.py)."""
    if fn is None:
        return lambda f: jit(f, inner=inner, inline=inline, parallel=parallel, counted=counted, addressed=addressed)
    if numba is None:
        return fn
    return cached(numba.njit(**_options(inner, inline, parallel, counted, addressed))(fn))


def _options(inner: bool, inline: bool, parallel: bool, counted: bool, addressed: bool) -> dict:
    """numba's njit options for :func:`jit`'s flags."""
    inner = inner or inline or addressed
    pipeline = link_only.LOOPS if parallel else link_only.PIPELINE if inner and not addressed else {}
    return dict(nogil=True, error_model="numpy", no_cpython_wrapper=inner, no_cfunc_wrapper=inner,
                forceinline=inline, parallel=parallel, _nrt=counted, **pipeline)


# -- rules every precision shares --------------------------------------------------------------------
@jit
def round_half_away(x):
    """float32 rounded to nearest, halves away from zero."""
    return F32(np.sign(x)) * np.floor(np.abs(x) + F32(0.5))


@jit(inner=True)
def to_code(x):
    """A float32 already scaled to speed codes, as an integer code."""
    return np.int32(round_half_away(x))


@jit(inline=True, counted=False)
def pixel_coin(x, y, salt):
    """model.pixel_coin for one pixel: 0 or 1, in uint32 arithmetic that wraps, as the model's (so that a
    vector loop takes 8 lanes at a time, sweep.easy_span's)."""
    h = np.uint32(x) * np.uint32(COIN_X) + np.uint32(y) * np.uint32(COIN_Y) + np.uint32(salt & MASK32)
    h = np.uint32(h) ^ (np.uint32(h) >> np.uint32(COIN_SHIFTS[0]))
    h = np.uint32(np.uint32(h) * np.uint32(COIN_MIX))
    h = h ^ (h >> np.uint32(COIN_SHIFTS[1]))
    return np.int64((h >> np.uint32(COIN_SHIFTS[2])) & np.uint32(1))


@jit(inner=True)
def rect(region):
    """A region's row of 4 (x0, y0, x1, y1) as a tuple: per-pixel tests take scalars, not arrays
    (a compiled call that passes an array counts its references)."""
    return region[0], region[1], region[2], region[3]


@jit(inner=True)
def in_region(x, y, r):
    """Whether pixel (x, y) lies in the region r = (x0, y0, x1, y1) (a tuple), end exclusive."""
    return r[0] <= x < r[2] and r[1] <= y < r[3]


def unlikely(condition: bool) -> bool:
    """``condition``, marked as seldom true where numba compiles it, so that the code under a branch on
    it runs only when it is taken: LLVM would otherwise compute it every time and select its result
    (a square root and a division a particle for the clamp)."""
    return condition


if numba is not None:
    @intrinsic
    def _expect_false(typingctx, condition):
        def codegen(context, builder, signature, args):
            i1 = ir.IntType(1)
            expect = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i1, [i1, i1]), "llvm.expect.i1")
            return builder.call(expect, [args[0], i1(0)])
        return types.boolean(types.boolean), codegen

    @overload(unlikely, inline="always")    # (inlined in numba's IR: the hint must reach the branch's function)
    def _unlikely(condition):
        return lambda condition: _expect_false(condition)


def prefetch(row, x) -> None:
    """Ask for the cache line that holds ``row[x]`` (a 1-D array) ahead of its use, where numba
    compiles it; nothing is read, so ``x`` may lie anywhere in ``row``."""


if numba is not None:
    @intrinsic
    def _prefetch(typingctx, row, x):
        def codegen(context, builder, signature, args):
            array = context.make_array(signature.args[0])(context, builder, args[0])
            index = context.cast(builder, args[1], signature.args[1], types.intp)
            at = cgutils.get_item_pointer(context, builder, signature.args[0], array, [index])
            i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
            fetch = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                                   "llvm.prefetch.p0i8")
            builder.call(fetch, [builder.bitcast(at, i8p), i32(0), i32(3), i32(1)])    # read, keep, data
            return context.get_dummy_value()
        return types.none(row, x), codegen

    @overload(prefetch, inline="always")
    def _prefetch_overload(row, x):
        return lambda row, x: _prefetch(row, x)


# -- the two precisions --------------------------------------------------------------------------------
class Floats(NamedTuple):
    """float precision: float32 px/s and px, and a step's constants."""

    max2: np.float32       # max_speed²
    target: np.float32     # what a clamped speed is scaled to (model.clamp_target)
    half_dt: np.float32    # half the step's length
    rest2: np.float32      # the rest rule's speed² (model.rest_speed2)


class Rgba8(NamedTuple):
    """rgba8 precision: integer speed and move codes (model.py), and a step's constants."""

    scale: np.float32      # px/s → speed codes
    push_cap: np.float32   # an explosion's push is capped at 2·max_speed px/s


def by_precision(name: str, floats: Callable, rgba8: Callable) -> Callable:
    """A compiled function whose first argument is a Floats or Rgba8 record and whose body is
    ``floats`` or ``rgba8`` (plain functions of the same arguments), picked by that type when
    numba compiles the caller. Called from Python it runs the body directly."""
    def dispatch(prec, *args):
        return (floats if isinstance(prec, Floats) else rgba8)(prec, *args)
    dispatch.__name__ = dispatch.__qualname__ = name
    if numba is not None:
        body = numba.njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **link_only.PIPELINE)
        bodies = {Floats: body(floats), Rgba8: body(rgba8)}

        @overload(dispatch)
        def _typed(record, *args):
            return _named_call(bodies[record.instance_class], f"{name}_{record.instance_class.__name__}")
    return dispatch


def _named_call(body: Callable, qualname: str) -> Callable:
    """``body``'s call, as an @overload's implementation named ``qualname``. numba names a compiled
    function by its qualified name and a number it counts up in each process, and links the functions
    a cached library holds by those names: implementations that shared one name (a lambda's) and their
    argument types could take each other's place in another process (a sweep ran another rule's body).
    Named by their function and record type, each is its own wherever it was compiled."""
    def call(record, *args):
        return body(record, *args)
    call.__name__ = call.__qualname__ = qualname
    return call


def by_record(name: str, bodies: dict[type, Callable]) -> Callable:
    """A function whose body is picked by the type of its first argument, a record (a key of
    ``bodies``: functions of the same parameters, compiled with :func:`jit`), when numba compiles the
    caller: a caller compiled for one type types and compiles that body alone (a branch on a flag
    would compile both). Compiled code calls it as ``jit(inline=True, counted=False)`` would have it
    (inlined by LLVM: inlined into numba's IR instead, it was typed again at every call, which cost
    more than the body saved). Called from Python it runs the body."""
    def dispatch(record, *args):
        return bodies[type(record)](record, *args)
    dispatch.__name__ = dispatch.__qualname__ = name
    if numba is not None:
        @overload(dispatch, jit_options=_options(inner=True, inline=True, parallel=False, counted=False,
                                                 addressed=False))
        def _typed(record, *args):
            return _named_call(bodies[record.instance_class], f"{name}_{record.instance_class.__name__}")
    return dispatch


def _zero_f(prec):
    return F32(0)


def _zero_c(prec):
    return np.int32(0)


#: 0 in the precision's speed type
zero = by_precision("zero", _zero_f, _zero_c)


def _identity_f(prec):
    return F32(-0.0)


#: the precision's speeds' additive identity: x + it is x for every x (for floats −0, as +0 + −0 is +0 and
#: −0 + −0 is −0; +0 would turn −0 into +0)
additive_identity = by_precision("additive_identity", _identity_f, _zero_c)


def _as_speed_f(prec, v):
    return v


def _as_speed_c(prec, v):
    return to_code(v * prec.scale)


#: a float32 px/s speed (change) as the precision stores it
as_speed = by_precision("as_speed", _as_speed_f, _as_speed_c)


def _times_f(prec, factor, v):
    return v * factor


def _times_c(prec, factor, v):
    return to_code(F32(v) * factor)


#: a speed times a float32 factor (a multiply force)
times = by_precision("times", _times_f, _times_c)


def _transfer_f(prec, ratio, v):
    return ratio * v


def _transfer_c(prec, ratio, v):
    return to_code(ratio * F32(v))


#: the share ``ratio`` of a speed that a blocked mover passes on
transfer = by_precision("transfer", _transfer_f, _transfer_c)


def _reflect_f(prec, factor, v):
    return -(factor * v)


def _reflect_c(prec, factor, v):
    return -to_code(factor * F32(v))


#: a speed component reflected off a wall and scaled by ``factor``
reflect = by_precision("reflect", _reflect_f, _reflect_c)


def _clamp_f(prec, vx, vy):
    m2 = vx * vx + vy * vy
    if unlikely(m2 > prec.max2):
        s = np.divide(prec.target, np.sqrt(m2))    # (not /: numba checks that for a zero, an exit that keeps
        # a loop off vectors)
        return vx * s, vy * s
    return vx, vy


def _clamp_c(prec, vx, vy):
    fx, fy = F32(vx), F32(vy)
    m2 = fx * fx + fy * fy
    if unlikely(m2 > CODE_MAX2):
        s = np.divide(F32(SPEED_CODE_MAX), np.sqrt(m2))
        return np.int32(np.trunc(fx * s)), np.int32(np.trunc(fy * s))
    return np.int32(vx), np.int32(vy)


#: a speed with its magnitude limited to max_speed
clamp = by_precision("clamp", _clamp_f, _clamp_c)


def _slow_f(prec, vx, vy):
    return vx * vx + vy * vy <= prec.rest2


def _slow_c(prec, vx, vy):
    return max(abs(vx), abs(vy)) <= 1


#: at most the rest rule's speed
slow = by_precision("slow", _slow_f, _slow_c)


def _accumulate_f(prec, m, v0, v1):
    m = m + (v0 + v1) * prec.half_dt
    step = np.int64(m >= F32(0.5)) - np.int64(m <= F32(-0.5))
    return step, m - F32(step)


def _accumulate_c(prec, m, v0, v1):
    m = m + 2 * v1
    step = np.int64(m >= HALF_MOVE) - np.int64(m <= -HALF_MOVE)
    return step, np.int32(m - step * MOVE_CODES_PER_PX)


#: move += the step's travel from the speeds before (v0) and after (v1) the forces; returns
#: (intent −1/0/1, the move after giving up that pixel)
accumulate = by_precision("accumulate", _accumulate_f, _accumulate_c)


def _push_f(prec, vx, vy, f, ux, uy):
    return vx + f * ux, vy + f * uy


def _push_c(prec, vx, vy, f, ux, uy):
    f = min(max(f, -prec.push_cap), prec.push_cap)
    return vx + to_code(f * ux * prec.scale), vy + to_code(f * uy * prec.scale)


#: a speed plus an explosion's push ``f`` along (ux, uy), before the clamp
push = by_precision("push", _push_f, _push_c)
