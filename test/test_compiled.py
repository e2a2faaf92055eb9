"""The compiled per-pixel rules' code (compiled.py): what they compute and how numba generates it
where that decides what a step costs."""

from typing import NamedTuple

import numpy as np
import pytest

numba = pytest.importorskip("numba", reason="numba is not installed")

from pixelsand_ros.compiled import Floats, by_record, clamp, jit, prefetch, unlikely  # noqa: E402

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


def test_unlikely_is_the_condition_from_python_and_compiled():
    assert [unlikely(c) for c in (True, False)] == [True, False]
    assert [_unlikely(c) for c in (True, False)] == [True, False]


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
