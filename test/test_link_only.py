"""Functions compiled only to be linked into their callers (link_only.py): their callers run them as
ever, they have no machine code of their own, the disk cache keeps them and a caller compiled in a
later process links the cached copy; a function called through its address cannot be one. The parts
numba makes of a parallel loop are compiled the same way."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

numba = pytest.importorskip("numba", reason="numba is not installed")

from pixelsand_ros import link_only  # noqa: E402
from pixelsand_ros.backends.cpu.kernels import entry  # noqa: E402
from pixelsand_ros.link_only import SUPPORTED, LinkOnlyCompiler, LinkOnlyLoopsCompiler  # noqa: E402


def test_the_installed_numba_has_what_link_only_functions_need():
    """(without it every function compiles as numba does: slower to compile, the same results)"""
    assert SUPPORTED


def _scaled_sum(a, f):
    total = np.float32(0)
    for x in a:
        total += x * f
    return total


_linked = numba.njit(no_cpython_wrapper=True, pipeline_class=LinkOnlyCompiler)(_scaled_sum)
_own = numba.njit(no_cpython_wrapper=True)(_scaled_sum)


@numba.njit
def _call_linked(a):
    return _linked(a, np.float32(0.5))


@numba.njit
def _call_own(a):
    return _own(a, np.float32(0.5))


def _address(dispatcher, signature: tuple) -> int:
    """The address of the function's code in numba's JIT engine, 0 where there is none."""
    dispatcher.compile(signature)
    result = dispatcher.overloads[signature]
    return result.library.get_pointer_to_function(result.fndesc.mangled_name)


def test_a_link_only_function_has_no_code_of_its_own_and_runs_in_its_caller():
    a = np.arange(1, 9, dtype=np.float32) / np.float32(3)
    signature = (numba.typeof(a), numba.types.float32)
    # (before any caller is compiled: a caller that does not inline it defines its symbol too)
    assert _address(_linked, signature) == 0
    assert _address(_own, signature) != 0    # (what the check sees of a function compiled as numba does)
    assert _call_linked(a) == _call_own(a) == _scaled_sum(a, np.float32(0.5))


def test_a_link_only_function_is_refused_as_a_kernel():
    types = (numba.typeof(np.zeros(2, np.float32)), numba.types.float32)
    with pytest.raises(ValueError, match=r"has no code of its own.*addressed=True"):
        entry(_linked, types)


def _rows_scaled(a, f):
    total = np.float32(0)
    for y in numba.prange(a.shape[0]):
        for x in range(a.shape[1]):
            a[y, x] *= f
            total += a[y, x]
    return total


def test_a_parallel_loops_parts_have_no_code_of_their_own_and_the_loop_runs(monkeypatch):
    """The loop's body, its gufunc wrapper and the wrapper that hands it to the threads are only linked
    into the function with the loop (which has its code, as ever): the same results as numba's own."""
    made = []

    class Recorded(link_only.LinkOnlyLibrary):
        def __init__(self, codegen, name, **kwargs):
            made.append(name)
            super().__init__(codegen, name, **kwargs)

    monkeypatch.setattr(link_only, "LinkOnlyLibrary", Recorded)
    linked = numba.njit(parallel=True, pipeline_class=LinkOnlyLoopsCompiler)(_rows_scaled)
    own = numba.njit(parallel=True)(_rows_scaled)
    a = np.arange(64, dtype=np.float32).reshape(8, 8) / np.float32(7)
    b = a.copy()
    assert linked(a, np.float32(1.5)) == own(b, np.float32(1.5))
    assert np.array_equal(a, b)
    assert [next(p for p in link_only.PARALLEL_PARTS if name.startswith(p)) for name in made] == \
        list(link_only.PARALLEL_PARTS)    # each part once, and nothing else
    assert _address(linked, (numba.typeof(a), numba.types.float32)) != 0


MODULE = textwrap.dedent('''
    import numpy as np
    from numba import prange
    from pixelsand_ros.compiled import jit

    @jit(inner=True)
    def twice(x):
        return x * np.int64(2)

    @jit
    def first(x):
        return twice(x) + np.int64(1)

    @jit
    def second(x):
        return twice(x) - np.int64(1)

    @jit(parallel=True)
    def third(x):
        total = np.int64(0)
        for i in prange(x):
            total += twice(np.int64(i))    # (the loop index is uint64 in the loop numba makes)
        return total
''')
RUN = ("import json, sys\nsys.path.insert(0, sys.argv[1])\nimport helpers\ncaller = getattr(helpers, sys.argv[2])\n"
       "value = caller(20)\n"
       "print(json.dumps([value, sum(helpers.twice.stats.cache_hits.values()), "
       "sum(helpers.twice.stats.cache_misses.values())]))\n")


def test_the_cache_keeps_a_link_only_function_for_a_caller_compiled_later(tmp_path):
    """The first process compiles ``twice`` (no machine code) and caches it; the second compiles
    another caller of it and links the copy it loads, as does a third, whose caller is a parallel loop."""
    (tmp_path / "helpers.py").write_text(MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run(caller: str) -> list:
        done = subprocess.run([sys.executable, "-c", RUN, str(tmp_path), caller], env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    assert run("first") == [41, 0, 1]      # compiled, and saved
    assert run("second") == [39, 1, 0]     # loaded from the cache into a new caller
    assert run("third") == [380, 1, 0]     # and into a parallel loop's body
    assert run("third") == [380, 0, 0]     # the loop loaded whole, its parts in it
