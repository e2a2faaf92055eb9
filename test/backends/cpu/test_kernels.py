"""Compiled functions called through their address (kernels.py): the call reaches the function
with its arguments, inside a parallel loop too, and a call with other argument types than the
function was compiled for raises instead of running it; so do arguments passed packed, through
code compiled without their types."""

import numpy as np
import pytest

numba = pytest.importorskip("numba", reason="numba is not installed")

from pixelsand_ros.backends.cpu.kernels import Packed, call_at, call_packed, entry, pack, unpack  # noqa: E402


@numba.njit(no_cpython_wrapper=True)
def _add_at(a, i, v):
    a[i] += v
    return i


@numba.njit
def _call_one(where, a, i):
    return call_at(where, a, i, np.float64(2.5))


@numba.njit(parallel=True)
def _call_each(where, a):
    total = 0
    for i in numba.prange(a.shape[0]):
        total += call_at(where, a, np.int64(i), np.float64(1.0))
    return total


@numba.njit
def _call_with_a_float32(where, a, i):
    return call_at(where, a, i, np.float32(2.5))


def _entry(a: np.ndarray) -> np.ndarray:
    return entry(_add_at, (numba.typeof(a), numba.types.int64, numba.types.float64))


def test_a_call_through_the_address_runs_the_function_with_its_arguments():
    a = np.zeros(6)
    where = _entry(a)
    assert _call_one(where, a, 4) == 4 and a[4] == 2.5
    assert _call_each(where, a) == sum(range(6))
    assert a.tolist() == [1.0, 1.0, 1.0, 1.0, 3.5, 1.0]


def test_a_call_with_other_argument_types_or_another_key_raises_and_runs_nothing():
    a = np.zeros(3)
    where = _entry(a)
    with pytest.raises(TypeError, match="other argument types"):
        _call_with_a_float32(where, a, 1)
    tampered = where.copy()
    tampered[1] ^= 1
    with pytest.raises(TypeError, match="other argument types"):
        _call_one(tampered, a, 1)
    assert a.tolist() == [0.0, 0.0, 0.0]


@numba.njit(no_cpython_wrapper=True)
def _add_packed(i, packed):
    a, v = unpack(packed)
    a[i] += v
    return i


@numba.njit(parallel=True)
def _hand_on(where, n, packed):
    """Compiled for the packed arguments' address and key only, whatever their types."""
    address, key = packed
    total = 0
    for i in numba.prange(n):
        total += call_packed(where, np.int64(i), address, key)
    return total


@numba.njit
def _pack_and_hand_on(where, a, v):
    return _hand_on(where, a.shape[0], pack(a, v))


@numba.njit
def _pack_and_call_one(where, a, v):
    address, key = pack(a, v)
    return call_packed(where, np.int64(1), address, key)


def _packed_entry(a: np.ndarray) -> np.ndarray:
    return entry(_add_packed, (numba.types.int64, Packed(numba.types.Tuple((numba.typeof(a), numba.types.float64)))))


def test_packed_arguments_reach_the_function_through_code_compiled_without_their_types():
    a = np.zeros(5)
    where = _packed_entry(a)
    for _ in range(50):    # (a reference counted wrongly would free the array before long)
        assert _pack_and_hand_on(where, a, 2.0) == sum(range(5))
    assert a.tolist() == [100.0] * 5
    assert _hand_on.signatures == [_hand_on.signatures[0]]    # one compile, whatever it was handed


def test_packed_arguments_of_other_types_raise_and_run_nothing():
    a = np.zeros(3)
    where = _packed_entry(a)
    with pytest.raises(TypeError, match="other argument types"):
        _pack_and_call_one(where, a, np.float32(1.0))
    with pytest.raises(TypeError, match="other argument types"):
        _pack_and_call_one(where, a.astype(np.float32), 1.0)
    tampered = where.copy()
    tampered[1] ^= 1
    with pytest.raises(TypeError, match="other argument types"):
        _pack_and_call_one(tampered, a, 1.0)
    assert a.tolist() == [0.0, 0.0, 0.0]
