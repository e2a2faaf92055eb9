"""The compiled CPU backend (backends/cpu/backend.py) beyond agreeing with the reference: its
threads, its compiled variants and their disk cache, batches of steps."""

from dataclasses import replace
import inspect
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

import pixelsand_ros  # noqa: E402
from pixelsand_ros.backends.cpu import batch, forcing  # noqa: E402
from pixelsand_ros.config import PRECISIONS, SimConfig  # noqa: E402
from pixelsand_ros.forces import Accelerate, Pin, Region  # noqa: E402
from pixelsand_ros.forces.pin import PinPack  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402
from ...scenes_for_tests import INVARIANT_CASES, dense_pile, run_case  # noqa: E402


def _state(sim: Simulation) -> tuple:
    return (sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes(),
            sim.read_intent().tobytes(), sim.read_delete().tobytes(), sim.particles_gone())


def test_threads_are_the_cores_it_may_use_unless_given():
    with Simulation(SimConfig(width=256, height=128, backend="cpu")) as sim:
        assert sim.threads == len(os.sched_getaffinity(0))
    with Simulation(SimConfig(width=256, height=128, backend="cpu", threads=1)) as sim:
        assert sim.threads == 1
    with pytest.raises(ValueError, match="threads must be in \\[0, 256\\]"):
        SimConfig(threads=-1)


#: starts numba's threads the way a step does (a parallel loop), and says which layer runs them
START_THREADS = """
import pixelsand_ros.backends.cpu
import numba
@numba.njit(parallel=True)
def total(n):
    s = 0
    for i in numba.prange(n):
        s += i
    return s
total(1000)
print(numba.threading_layer())
"""


@pytest.mark.parametrize("given", [None, "ACTIVE"])
def test_the_worker_threads_sleep_between_parallel_loops_unless_the_user_says(given):
    """libgomp's workers spin after each loop by default, taking a core from the processes beside
    the node (docs/PERFORMANCE.md): the backend asks them to sleep, and a policy the user set stands.
    OMP_DISPLAY_ENV makes libgomp print what it took (left unset, it also says PASSIVE, but spins
    300000 times first: its spin count is the test)."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env.update(OMP_DISPLAY_ENV="verbose", **({"OMP_WAIT_POLICY": given} if given else {}))
    run = subprocess.run([sys.executable, "-c", START_THREADS], env=env, capture_output=True, text=True,
                         timeout=300, check=True)
    layer = run.stdout.split()[-1]
    # (only OpenMP has the policy; numba takes TBB first where it is installed, which has none)
    took = "OMP_WAIT_POLICY = 'ACTIVE'" if given else "GOMP_SPINCOUNT = '0'"
    assert layer != "omp" or took in run.stderr, run.stderr


#: where the forces are among run_batch's arguments
FORCES_ARGUMENT = list(inspect.signature(batch.run_batch.py_func).parameters).index("forces")


def test_a_configuration_compiles_its_forces_only_and_shares_the_sweep(closing):
    """The batch is compiled for the forces a configuration has (none without force families; with
    them the uniform acceleration's pack and one per family it uses, nothing else); nothing else in its
    arguments depends on the forces, so the sweep it calls is the same for configurations of one
    precision (and of an angle of repose or none)."""
    plain = closing(Simulation(SimConfig(width=32, height=24, backend="cpu")))
    pinned = closing(Simulation(SimConfig(width=32, height=24, backend="cpu", sliding=True, resting=True,
                                  forces=(Pin(region=Region((0.0, 0.5, 1.0, 1.0))),))))
    signatures = []
    for sim in (plain, pinned):
        sim.step(2)
        (signature,) = [sig for _, sig in sim._backend.entry_points() if sig in batch.run_batch.overloads]
        signatures.append(signature)
    assert plain._backend.pack_types == []    # (no force phase: the sweep adds gravity)
    assert pinned._backend.pack_types == [forcing.Uniform, PinPack]
    forces = FORCES_ARGUMENT
    assert "PinPack" in str(signatures[1][forces]) and "AccelPack" not in str(signatures[1][forces])
    assert signatures[0][:forces] + signatures[0][forces + 1:] == signatures[1][:forces] + signatures[1][forces + 1:]


COMPILED_NAMES = ("import json, sys\nfrom numba.core import event\n"
                  "from pixelsand_ros.simulation import SimConfig\nfrom pixelsand_ros.forces import Pin, Region\n"
                  "from pixelsand_ros.backends.cpu.warm import warm\n"
                  "class Names(event.Listener):\n    names = []\n"
                  "    def on_start(self, e):\n        self.names.append(e.data['dispatcher'].py_func.__name__)\n"
                  "    def on_end(self, e):\n        pass\n"
                  "forces = (Pin(region=Region((0.0, 0.5, 1.0, 1.0))),) if sys.argv[1] == 'pinned' else ()\n"
                  "event.register('numba:compile', Names())\n"
                  "warm(SimConfig(width=24, height=16, backend='cpu', forces=forces), 'batch')\n"
                  "print(json.dumps(Names.names))\n")


@pytest.mark.slow
def test_without_force_families_no_force_phase_is_compiled(tmp_path):
    """Gravity alone is the sweep's (no force families): the batch compiles no parallel force loop
    (numba's parallel-loop lowering, about a third of the batch's compile); a family compiles one."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    names = {config: json.loads(subprocess.run([sys.executable, "-c", COMPILED_NAMES, config], env=env,
                                               capture_output=True, text=True, check=True).stdout)
             for config in ("plain", "pinned")}
    assert "run_batch" in names["plain"] and "bands" not in names["plain"]
    assert "bands" in names["pinned"] and "pinned" in names["pinned"]


REPOSE_RULES = ("_slides_off_reposing", "_shed_reposing", "_landing_reposing",
                "_material_reposing", "turns", "sheds_in")
COMPILED_SWEEP = COMPILED_NAMES.replace(
    "forces = (Pin(region=Region((0.0, 0.5, 1.0, 1.0))),) if sys.argv[1] == 'pinned' else ()\n", "").replace(
    "backend='cpu', forces=forces), 'batch')", "backend='cpu', sliding=True, resting=True, "
    "repose_angle=float(sys.argv[1])), 'sweep')")


@pytest.mark.slow
def test_without_an_angle_of_repose_the_sweep_compiles_none_of_its_rule(tmp_path):
    """The sweep of a configuration without an angle of repose types and compiles none of that rule's
    functions (about a fifth of its compile); with one it compiles each."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    names = {angle: set(json.loads(subprocess.run([sys.executable, "-c", COMPILED_SWEEP, angle], env=env,
                                                  capture_output=True, text=True, check=True).stdout))
             for angle in ("0", "30")}
    assert "sweep_band" in names["0"] and "sweep_band" in names["30"]
    assert names["0"].isdisjoint(REPOSE_RULES) and names["30"].issuperset(REPOSE_RULES)
    assert {"_slides_off_plain", "_material_plain"} <= names["0"]


@pytest.mark.slow
def test_the_step_compiles_each_function_once_and_a_second_start_loads_it(tmp_path):
    """A cold cache compiles the batch, and the sweep and its parallel loop that it calls through
    their addresses (kernels.py), once each, and every function they call for one signature (a
    literal or unsigned argument where another call passes int64 compiles a function again: the
    sweep's 10 s), without machine code of its own (link_only.py); a second start loads the three
    from disk. (Each part compiled in this process:
    the whole step, compiled on first use, compiles its parts in child processes.)"""
    code = ("import json\nfrom pixelsand_ros.simulation import Simulation, SimConfig\n"
            "from pixelsand_ros.forces import Accelerate\nfrom pixelsand_ros.backends.cpu.warm import PARTS, warm\n"
            "cfg = SimConfig(width=24, height=16, backend='cpu', seed=3, forces=(Accelerate(vector=(5.0, 0.0)),))\n"
            "for part in PARTS:\n    warm(cfg, part)\n"     # (in this process: the whole step compiles in children)
            "sim = Simulation(cfg)\nsim.step(2)\n"
            "from pixelsand_ros.backends.cpu import batch, cells, sweep\n"
            "stats = [f.stats for f in (batch.run_batch, batch.sweep_bands, sweep.sweep_band)]\n"
            "compiled = {f.__name__: len(f.signatures) for f in (sweep.sweep_band, batch.sweep_bands, "
            "cells.next_masks, sweep.explode, sweep.finish_row, sweep.gather_row, sweep.move_row)}\n"
            "linked = [fn.name for f in (batch.run_batch, batch.sweep_bands) for r in f.overloads.values() "
            "for fn in r.library.get_defined_functions() if '10sweep_bandB' in fn.name or 'finish_row' in fn.name]\n"
            "own = {f.__name__: [type(r.library).__name__ != 'LinkOnlyLibrary' "
            "for r in f.overloads.values()] for f in (sweep.sweep_band, batch.sweep_bands, sweep.finish_row, "
            "sweep.gather_row, cells.next_masks, batch.balance)}\n"
            "print(json.dumps([sum(sum(s.cache_hits.values()) for s in stats), "
            "sum(sum(s.cache_misses.values()) for s in stats), compiled, linked, own]))\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout) for _ in range(2)]
    assert runs[0][:2] == [0, 3]      # the batch and its two kernels compiled, and written to the cache
    assert runs[0][2] == dict.fromkeys(runs[0][2], 1)    # each of them once
    assert runs[0][3] == []           # the callers' code holds none of the sweep's
    # only what is called through its address has machine code of its own (link_only.py)
    assert runs[0][4] == {"sweep_band": [True], "sweep_bands": [True], "finish_row": [False], "gather_row": [False],
                          "next_masks": [False], "balance": [False]}
    assert runs[1][:2] == [3, 0]      # loaded


def test_the_sweeps_child_runs_ahead_of_the_other_parts(monkeypatch):
    """Where the caller only waits (a first step's compile), the parts' children start at once, the
    sweep's (the longest) at the caller's priority and the others lower, so that on two cores the
    sweep has one to itself; beside a running simulation (the node's), all alike."""
    from pixelsand_ros.backends.cpu import warm

    started = []

    class Child:
        def __init__(self, cfg, part, niceness):
            started.append((part, niceness))

        def wait(self):
            pass

    monkeypatch.setattr(warm, "_start_child", Child)
    cfg = SimConfig(width=8, height=8, backend="cpu")
    warm._compile_parts(cfg, 2, [], sweep_first=True)
    assert started == [("sweep", 2), ("bands", 2 + warm.BEHIND_THE_SWEEP), ("batch", 2 + warm.BEHIND_THE_SWEEP)]
    assert warm.BEHIND_THE_SWEEP > 0
    started.clear()
    warm._compile_parts(cfg, 5, [])
    assert started == [("sweep", 5), ("bands", 5), ("batch", 5)]


#: counts the new Pythons the process starts (a forked child is none)
COUNT_SPAWNED = ("import subprocess\nspawned = []\n_popen = subprocess.Popen\n"
                 "subprocess.Popen = lambda *a, **k: spawned.append(a) or _popen(*a, **k)\n")
#: a Python thread beside the main one: the children are then new Pythons, not forks (warm._start_method)
WITH_A_THREAD = "import threading\nthreading.Thread(target=threading.Event().wait, daemon=True).start()\n"
FIRST_USE = ("import json\nfrom pixelsand_ros.simulation import Simulation, SimConfig\n"
             "from pixelsand_ros.backends.cpu import batch, sweep\nfrom pixelsand_ros.backends.cpu.warm import ready\n"
             "cfg = SimConfig(width=24, height=16, backend='cpu', seed=3)\nsim = Simulation(cfg)\nsim.step(2)\n"
             "stats = [f.stats for f in (batch.run_batch, batch.sweep_bands, sweep.sweep_band)]\n"
             "print(json.dumps([sum(sum(s.cache_hits.values()) for s in stats), "
             "sum(sum(s.cache_misses.values()) for s in stats), ready(cfg), len(spawned)]))\n")


def _first_use(tmp_path, prefix: str) -> list:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", COUNT_SPAWNED + prefix + FIRST_USE], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("prefix, spawned", [("", 0), (WITH_A_THREAD, 3)], ids=["forked", "spawned"])
def test_a_first_step_on_a_cold_cache_compiles_in_children_and_loads_what_they_left(tmp_path, prefix, spawned):
    """The first step of a configuration that is not cached compiles its parts in child processes at
    once (warm.compile_ahead): this process compiles nothing, loads the three functions, and the
    configuration is marked ready for the next start. The children are this process forked; where
    another Python thread runs, new Pythons."""
    assert _first_use(tmp_path, prefix) == [3, 0, True, spawned]


#: children that fail: a forked one raises, a new Python cannot run
FAILING = {"forked": "from pixelsand_ros.backends.cpu import warm\nwarm.warm = lambda cfg, part: 1 / 0\n",
           "spawned": WITH_A_THREAD + "import sys\nsys.executable = '/bin/false'\n"}


@pytest.mark.slow
@pytest.mark.parametrize("kind", FAILING)
def test_where_the_children_cannot_compile_the_first_step_compiles_in_this_process(tmp_path, kind):
    """A child that fails leaves the compile to the process, as before: it compiles the three
    functions itself and runs."""
    assert _first_use(tmp_path, FAILING[kind])[:2] == [0, 3]       # compiled here, after two steps ran


#: each kind of child warming a part that does not exist, then one killed at once
CHILDREN = ("import json, os\nfrom pixelsand_ros.backends.cpu import warm\nfrom pixelsand_ros.config import SimConfig\n"
            "cfg = SimConfig(width=8, height=8, backend='cpu')\nerrors = []\n"
            "for kind in (warm._Forked, warm._Spawned):\n"
            "    try:\n        kind(cfg, 'no such part', 0).wait()\n"
            "    except RuntimeError as exc:\n        errors.append(str(exc))\n"
            "child = warm._Forked(cfg, 'sweep', 0)\nchild.kill()\n"
            "try:\n    os.waitpid(child.pid, os.WNOHANG)\n    reaped = False\n"
            "except ChildProcessError:\n    reaped = True\n"
            "print(json.dumps([warm._start_method(), errors, reaped]))\n")


def test_a_forked_child_reports_its_error_as_a_new_python_does(tmp_path):
    """A forked child's error reaches the parent as a spawned child's does (its last line), nothing it
    writes reaches the parent's output, and a killed one is gone (reaped). A process with no other
    Python thread forks."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", CHILDREN], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    method, errors, reaped = json.loads(done.stdout)    # (the whole output is this one line)
    assert method == "fork" and reaped
    assert errors == ["compiling in a child process failed: KeyError: 'no such part'"] * 2


def test_a_new_python_child_imports_this_package_not_one_in_the_working_directory(tmp_path):
    """A process started from a directory that holds another checkout (a user in their source tree, a
    benchmark comparing trees) compiles this package's code in its children: ``python -m`` would have
    imported that other checkout, whose compiled code never reaches this process."""
    decoy = tmp_path / "decoy" / "pixelsand_ros"
    decoy.mkdir(parents=True)
    (decoy / "__init__.py").write_text("raise ImportError('the checkout in the working directory')\n")
    script = tmp_path / "start.py"    # (a script's own folder, not the working directory, leads its path)
    package_root = Path(pixelsand_ros.__file__).resolve().parents[1]
    script.write_text(f"import sys\nsys.path.insert(0, {str(package_root)!r})\n" + CHILDREN)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, str(script)], cwd=decoy.parent, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)[1] == ["compiling in a child process failed: KeyError: 'no such part'"] * 2


def test_children_start_as_new_pythons_where_another_thread_runs():
    """A thread of the caller's could hold a lock a forked child needs: then children are new Pythons."""
    from pixelsand_ros.backends.cpu import warm

    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert warm._start_method() == "spawn"
    finally:
        stop.set()
        thread.join()


def _steps_in_batches(case, sim: Simulation, steps: int, rng: np.random.Generator) -> None:
    """run_case's steps and explosions, the steps between two explosions in batches of random sizes."""
    i = 0
    while i < steps:
        for e in case.explosions.get(i, []):
            sim.explode(*e)
        upto = min([steps] + [k for k in case.explosions if k > i])
        n = int(rng.integers(1, upto - i + 1))
        sim.step(n)
        i += n


#: forces whose records change within a batch: a moving region, a start and an end mid-batch
TIMED_FORCES = (Accelerate(vector=(180.0, -60.0), start=0.05, duration=0.15,
                           region=Region((0.0, 0.0, 0.4, 1.0), (0.9, 0.0, 0.0, 0.0))),
                Pin(region=Region((0.0, 0.7, 0.3, 1.0), (0.0, 0.0, 0.5, 0.0)), start=0.1))


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", INVARIANT_CASES + [replace(dense_pile(), name="timed forces",
                                                              config={"forces": TIMED_FORCES})], ids=lambda c: c.name)
def test_a_batch_of_steps_is_those_steps_one_by_one(case, precision, closing):
    """sim.step(n) runs n steps in one compiled call; the state is byte for byte that of n calls of
    one step (explosions, timed forces and regions that move within the batch, the rest rule)."""
    one, batched = (closing(case.build("cpu", precision, sliding=True, resting=True)) for _ in range(2))
    rng = np.random.default_rng(4)
    for chunk in range(3):
        run_case(case.shifted(chunk * 70), one, 70)
        _steps_in_batches(case.shifted(chunk * 70), batched, 70, rng)
        assert _state(one) == _state(batched)
        assert one.steps == batched.steps and one.idle == batched.idle
