"""The compiled per-pixel rules' code (compiled.py): what they compute and how numba generates it
where that decides what a step costs."""

from typing import NamedTuple

import numpy as np
import pytest

numba = pytest.importorskip("numba", reason="numba is not installed")

from pixelsand_ros import model  # noqa: E402
from pixelsand_ros.compiled import (Floats, Rgba8, additive_identity, by_record, clamp, jit, pixel_coin,  # noqa: E402
                                    prefetch, unlikely)

PREC = Floats(max2=np.float32(100.0), target=np.float32(9.999), half_dt=np.float32(0.01), rest2=np.float32(1.0))


@numba.njit
def _unlikely(flag):
    return unlikely(flag)


@numba.njit
def _fetched_sum(row):
    for x in (0, row.shape[0] - 1):
        prefetch(row, x)
    return row.sum()


@numba.njit
def _clamp(prec, vx, vy):
    return clamp(prec, vx, vy)


@numba.njit
def _plus_identity(prec, values):
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        out[i] = values[i] + additive_identity(prec)
    return out


@numba.njit
def _coins(xs, ys, salt):
    out = np.zeros(xs.shape[0], np.int64)
    for i in range(xs.shape[0]):
        out[i] = pixel_coin(xs[i], ys[i], salt)
    return out


def test_unlikely_is_the_condition_from_python_and_compiled():
    assert [unlikely(c) for c in (True, False)] == [True, False]
    assert [_unlikely(c) for c in (True, False)] == [True, False]


def test_adding_the_additive_identity_changes_no_bit():
    """sweep.easy_span adds it to the force phase's speeds (one expression with gravity's sum): for floats it
    must be −0, which keeps −0 (a reflected speed) as it is, where +0 would turn it into +0."""
    floats = np.array([0.0, -0.0, 1.5, -1.5, 1e-45, -1e-45, 3e38, np.inf, -np.inf, np.nan], np.float32)
    assert _plus_identity(PREC, floats).tobytes() == floats.tobytes()
    codes = np.array([0, 1, -1, 127, -127, 2 ** 31 - 1, -2 ** 31], np.int32)
    assert (_plus_identity(Rgba8(scale=np.float32(1.0), push_cap=np.float32(480.0)), codes) == codes).all()


def test_the_compiled_coin_is_the_models_coin():
    """pixel_coin (uint32 arithmetic, so that sweep.easy_span's loop takes it on vectors) gives
    model.pixel_coin's bit for pixels across a canvas of the largest size and for salts of every width
    model.step_salts makes, either side."""
    rng = np.random.default_rng(4)
    xs, ys = rng.integers(0, 1 << 14, 4096), rng.integers(0, 1 << 14, 4096)
    for salt in (0, 1, 0x7FFFFFFF, 0xFFFFFFFF, *model.step_salts(3, np.arange(6))):
        expected = model.pixel_coin(xs, ys, int(salt))
        assert 1000 < expected.sum() < 3096    # (both sides come up)
        np.testing.assert_array_equal(_coins(xs, ys, np.int64(salt)), expected)


def test_prefetch_changes_nothing_from_python_and_compiled():
    """A hint only: at a row's first and last element, in any dtype the sweep's rows have."""
    for dtype in (np.uint8, np.bool_, np.uint32, np.uint64):
        row = np.arange(37).astype(dtype)
        assert prefetch(row, 36) is None
        assert _fetched_sum(row) == row.sum()


def test_the_clamp_scales_a_speed_over_max_speed_to_the_target_and_leaves_the_rest():
    f32 = np.float32
    assert _clamp(PREC, f32(3.0), f32(4.0)) == (f32(3.0), f32(4.0))
    s = PREC.target / np.sqrt(f32(300.0) * f32(300.0) + f32(400.0) * f32(400.0))
    assert _clamp(PREC, f32(300.0), f32(400.0)) == (f32(300.0) * s, f32(400.0) * s)


class _Plain(NamedTuple):
    table: np.ndarray


class _Tabled(_Plain):
    __slots__ = ()


@numba.njit
def _untabled(rules, x):
    return x


@numba.njit
def _tabled(rules, x):
    return rules.table[x]


_look_up = by_record("look_up", {_Plain: _untabled, _Tabled: _tabled})


@numba.njit
def _caller(x, rules):
    return _look_up(rules, x) + 1


def test_a_record_type_picks_the_body_and_a_caller_compiles_that_body_alone():
    """by_record: the caller compiled for one record type types and compiles only the body of that
    type, so a rule a configuration lacks costs its compile nothing."""
    table = np.array([10, 20, 30], np.int64)
    assert _caller(2, _Plain(table)) == 3 and _untabled.signatures and not _tabled.signatures
    assert _caller(2, _Tabled(table)) == 31 and len(_tabled.signatures) == 1


_look_down = by_record("look_down", {_Plain: _untabled, _Tabled: jit(lambda rules, x: -rules.table[x])})


@numba.njit
def _both(x, rules):
    return _look_up(rules, x) + _look_down(rules, x)


def test_each_picked_body_is_named_by_its_function_and_record_type():
    """Two by_record functions of the same argument types: the code each calls is named after it and
    the record type. numba tells functions of one name apart by a number it counts in each process
    only, and a library loaded from the disk cache is linked by those names: where both were one
    lambda's, a sweep compiled in one process and linked in another ran the other one's body."""
    table = np.array([10, 20, 30], np.int64)
    assert _both(1, _Tabled(table)) == 0
    (compiled,) = _both.overloads.values()
    linked = {library.name for library in compiled.library._linking_libraries}    # (numba's: what it links in)
    assert {"look_up__Tabled", "look_down__Tabled"} <= linked, linked
