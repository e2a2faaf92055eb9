"""The compile cache (compile_cache.py) recovers from damaged files: an index or a data file that
is truncated, garbage or empty is removed with a warning and the function compiled again, so the
next start works (it used to fail every start with UnpicklingError or EOFError)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .marks import fast_only

pytest.importorskip("numba", reason="numba is not installed")

#: a compiled rule of the package, small enough to compile in a second, and its cache's hits
CODE = ("import json\nfrom pixelsand_ros.compiled import round_half_away\n"
        "print(json.dumps([float(round_half_away(2.5)), sum(sum(s.cache_hits.values()) "
        "for s in [round_half_away.stats])]))\n")


def _run(env: dict) -> tuple[list, str]:
    done = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), done.stderr


#: what a file damaged to garbage holds
GARBAGE = b"\x80\x04garbage" * 8


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    path.write_bytes({"truncated": data[:len(data) // 2], "garbage": GARBAGE, "empty": b""}[how])


@pytest.mark.parametrize("kind", ["index", "data"])
@pytest.mark.parametrize("how", fast_only(["truncated", "garbage", "empty"], {"truncated"}))
def test_a_damaged_cache_file_is_compiled_again_and_then_read(tmp_path, how, kind):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    assert _run(env)[0] == [3.0, 0]                      # compiled, written
    assert _run(env)[0] == [3.0, 1]                      # read
    suffix = ".nbi" if kind == "index" else ".nbc"
    files = [f for f in tmp_path.rglob(f"*round_half_away*{suffix}")]
    assert files, list(tmp_path.rglob("*"))
    for f in files:
        _damage(f, how)
    result, err = _run(env)
    assert result == [3.0, 0] and "damaged compile cache" in err, err
    assert _run(env)[0] == [3.0, 1]                      # written anew, read again


#: warm a configuration's step into the cache, damage every index file, then start as the node does
START = ("import json, sys\nfrom pixelsand_ros.simulation import SimConfig, Simulation\n"
         "from pixelsand_ros.backends.cpu.warm import ready, warm\n"
         "cfg = SimConfig(width=32, height=24, backend='cpu')\n"
         "if sys.argv[1] == 'warm':\n    warm(cfg)\n"
         "else:\n"
         "    sim = Simulation(SimConfig(width=32, height=24, backend='auto'), background_compile=True)\n"
         "    print(json.dumps([sim.backend_name, sim.compiling]))\n    sim.close()\n")


@pytest.mark.slow
def test_a_start_on_a_damaged_cache_compiles_in_the_background_as_a_cold_one(tmp_path):
    """A ready mark over damaged index files used to send the start onto the CPU backend, whose
    first step then compiled everything again before the first frame (30 s and more); the start
    finds the damage first and compiles in the background, running on a ready backend meanwhile."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    run = [sys.executable, "-c", START]
    subprocess.run(run + ["warm"], env=env, check=True, capture_output=True, timeout=600)
    for index in tmp_path.rglob("*.nbi"):
        _damage(index, "garbage")
    done = subprocess.run(run + ["start"], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    backend, compiling = json.loads(done.stdout)
    assert compiling and backend != "cpu", done.stdout
    assert "damaged compile cache file" in done.stderr
    # every damaged index removed (the background compile may have written some anew before the close ended it)
    assert not [f for f in tmp_path.rglob("*.nbi") if f.read_bytes() == GARBAGE]
    assert not list(tmp_path.rglob("ready-*"))


#: holds the cache's saving lock while a thread compiles a new signature of a cached function, then
#: lets it go: the thread must wait to write (and then write) its entry
LOCKED = ("import fcntl, json, threading, time\nimport numpy as np\n"
          "from pixelsand_ros.compile_cache import CACHE\nfrom pixelsand_ros.compiled import round_half_away\n"
          "lock = open(CACHE.path / 'saving.lock', 'a')\nfcntl.flock(lock, fcntl.LOCK_EX)\n"
          "compiling = threading.Thread(target=round_half_away, args=(np.float64(2.5),))\ncompiling.start()\n"
          "time.sleep(3.0)\nwaited = compiling.is_alive()\nfcntl.flock(lock, fcntl.LOCK_UN)\ncompiling.join()\n"
          "print(json.dumps([waited, len(round_half_away.signatures)]))\n")


def test_two_processes_writing_the_cache_take_turns(tmp_path):
    """numba writes a function's index by reading it, adding the new signature and writing it back:
    two processes at once (``pixelsand warm``'s children, two nodes starting cold) lost each other's
    entries. A save waits for the cache's lock (and, where the compile ends first, does not write
    meanwhile: on a busy machine the compile itself may still be running, which also passes)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", LOCKED], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [True, 1]
    assert any(tmp_path.rglob("*round_half_away*.nbc"))      # written once the lock was let go


def _warm_cli(env: dict, scenes: str) -> dict:
    done = subprocess.run([sys.executable, "-m", "pixelsand_ros.cli", "warm", "--scenes", scenes, "--json"],
                          env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


#: starts both configurations on the CPU backend and counts what was compiled rather than loaded
LOADED = ("import json\nfrom pixelsand_ros.scenes import load_scene\nfrom pixelsand_ros.simulation import Simulation\n"
          "from pixelsand_ros.backends.cpu import batch, sweep\nfor name in ('default', 'original'):\n"
          "    with Simulation(load_scene(name).with_config(backend='cpu', width=32, height=24).config) as sim:\n"
          "        sim.step(1)\n"
          "stats = [f.stats for f in (batch.run_batch, batch.sweep_bands, sweep.sweep_band)]\n"
          "print(json.dumps([sum(sum(s.cache_hits.values()) for s in stats), "
          "sum(sum(s.cache_misses.values()) for s in stats)]))\n")


@pytest.mark.slow
def test_warming_in_child_processes_at_once_leaves_every_part_for_the_next_start(tmp_path):
    """``pixelsand warm`` compiles the sweep of each precision, the parallel loop, and the batch of
    each set of forces in child processes at once; what they leave in the cache is all a start needs: the two
    configurations (float and rgba8) load their sweep and batch each and the one parallel loop they share,
    compiling nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    first = _warm_cli(env, "default,original")
    assert first["compiled"] == 2 and not any(c["was_cached"] for c in first["configurations"].values())
    assert _warm_cli(env, "default,original")["compiled"] == 0
    done = subprocess.run([sys.executable, "-c", LOADED], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [5, 0]


def test_warm_all_hands_the_parts_out_longest_first(monkeypatch, tmp_path):
    """The workers take the parts in turn, so they end about together when the longest go first:
    every sweep, then every batch, then the parallel loop (warm.LONGEST_FIRST), each part that
    configurations share once, the loop once for all (kernels.Packed: float, rgba8 and an angle of repose
    here), a pool that runs nothing records what it is handed."""
    from concurrent.futures import Future

    from pixelsand_ros.backends.cpu import warm
    from pixelsand_ros.compile_cache import CacheLocation
    from pixelsand_ros.scenes import load_scene
    handed = []

    class Pool:
        def __init__(self, *args, **kwargs):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def submit(self, function, cfg, part):
            handed.append((part, warm.part_keys(cfg)[part]))
            done = Future()
            done.set_result(0.0)
            return done
    monkeypatch.setattr(warm, "ProcessPoolExecutor", Pool)
    monkeypatch.setattr(warm, "CACHE", CacheLocation(tmp_path, "a cache of this test's"))    # (nothing there is ready)
    warm.warm_all([load_scene(name).config for name in ("default", "original", "fountain", "dune", "hourglass")])
    parts = [part for part, _ in handed]
    assert parts == sorted(parts, key=warm.LONGEST_FIRST.index) and set(parts) == set(warm.PARTS)
    assert len(set(handed)) == len(handed) and parts.count("bands") == 1 < parts.count("sweep") == 3


UNCACHEABLE = ("import sys\nimport numpy as np\nfrom pixelsand_ros.compiled import jit\n"
               "BIG = np.arange(300_000, dtype=np.float64)   # (over numba's 1 MB: read through its address)\n"
               "@jit\ndef at(i):\n    return BIG[i]\n"
               "print(at(7))\n")


def test_a_function_numba_cannot_cache_warns_and_runs(tmp_path):
    """numba's own warning names the source file (through the cache's locator): it runs, compiled,
    and nothing reads as a damaged cache."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", UNCACHEABLE], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "7.0"
    assert "Cannot cache compiled function" in done.stderr and "damaged" not in done.stderr
