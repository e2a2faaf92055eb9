"""The compiled CPU step, made before it is needed.

numba compiles a configuration's step the first time it runs: seconds, with
its compiler holding the GIL. :func:`warm` compiles it (or loads it from the
disk cache) without running a step, and leaves a mark beside the cache, so
that :func:`ready` can later tell without compiling; :func:`warm_all` warms
many, in child processes at once. :class:`Compilation`
does that in child processes while a simulation runs on another backend,
then builds the CPU backend on a thread of its own, so that the one taking
it over (``Simulation``) waits for nothing. A child is this process forked
where no other Python thread runs (it has imported numba and the package
already), else a new Python running :func:`main`, which reads a pickled
(SimConfig, part, niceness) from stdin.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Callable, NoReturn

from ...compile_cache import CACHE, discard_damaged
from ...config import SimConfig
from .backend import CompiledBackend

#: a canvas this size has the same compiled types as any other (what warming needs)
TINY = 8
#: how often (s) a thread holding the GIL hands it over while compiled code loads (Python's default: 0.005)
LOADING_SWITCH_INTERVAL_S = 0.0005
#: the child learns its parent's pid from this (to tell that the parent is gone before it starts)
PARENT_ENV = "PIXELSAND_COMPILE_PARENT"
log = logging.getLogger("pixelsand_ros")
#: how much lower a compiling child runs: below the node, but not so far that a busy machine starves it
#: (a cold compile takes ~20 s of CPU, and at nice 10 beside two CPU-bound processes it got ~5 % of a core)
CHILD_NICENESS = 5
#: the parts of a configuration's step that compile on their own (CompiledBackend.entry_points): the sweep
#: (shared by every configuration of a precision and of an angle of repose or none), the parallel loop over
#: bands (one for every configuration: kernels.Packed), and the batch of the configuration's forces
PARTS = ("sweep", "bands", "batch")
#: the order warm_all hands the parts out in, the longest first, so that the workers end about together
#: (cold, on these machines: a sweep 6-9 s, a batch 2.5-6.5 s by its forces, the parallel loop 0.5 s)
LONGEST_FIRST = ("sweep", "batch", "bands")
#: how much lower the other parts' children run than the sweep's: it takes longest, so the two cores
#: of these machines finish soonest with one core its own
BEHIND_THE_SWEEP = 5


def _tiny(cfg: SimConfig) -> SimConfig:
    return replace(cfg, width=TINY, height=TINY, threads=1, backend="cpu")


def _mark(key: str) -> Path | None:
    return None if CACHE.path is None else CACHE.path / f"ready-{key}"


def variant_key(cfg: SimConfig) -> str:
    """What compiled code a configuration needs, as a key (compiling nothing)."""
    backend = CompiledBackend(_tiny(cfg), 1)
    try:
        return backend.entry_key(backend.entry_points())
    finally:
        backend.close()


def warm(cfg: SimConfig, part: str | None = None) -> float:
    """Compile (or load from the disk cache) the CPU step for ``cfg``'s configuration and mark it
    ready (or only its ``part``, one of PARTS: CompiledBackend.entry_points, unmarked);
    returns the seconds it took."""
    start = time.perf_counter()
    backend = CompiledBackend(_tiny(cfg), 1)
    try:
        key = backend.prepare() if part is None else backend.prepare_part(part)
    finally:
        backend.close()
    if part is None:
        _touch_mark(key)
    return time.perf_counter() - start


def _touch_mark(key: str) -> None:
    mark = _mark(key)
    if mark is not None:
        mark.touch()


def part_keys(cfg: SimConfig) -> dict[str, str]:
    """The compiled code each part of ``cfg``'s step needs, as a key per part (compiling nothing):
    configurations of one precision, with an angle of repose or without, share their sweep, and every
    configuration the parallel loop over bands."""
    backend = CompiledBackend(_tiny(cfg), 1)
    try:
        return {part: backend.entry_key([entry]) for part, entry in backend.part_entry_points().items()}
    finally:
        backend.close()


def warm_all(configs: list[SimConfig], workers: int = 0,
             progress: Callable[[int, int], None] | None = None) -> list[bool]:
    """Compile (or load) the CPU step of each configuration, its parts in ``workers`` child processes
    (0: one a core) that take them in turn, each part that configurations share once; mark each
    ready. Returns, for each, whether it was ready already. ``progress(done, total)`` is called
    first and as parts finish. numba compiles on one thread, so on a cold cache this is up to
    ``workers`` times as fast as warming one after another (the parts do not link each other's
    code: kernels.py); a worker that takes several parts imports numba and the package once (forked
    workers were no faster: docs/PERFORMANCE.md)."""
    was_ready = [ready(cfg) for cfg in configs]
    if CACHE.path is None:    # nothing a child compiles would reach this process
        for cfg in configs:
            warm(cfg)
        return was_ready
    jobs: dict[tuple[str, str], tuple[SimConfig, str]] = {}
    for cfg in (cfg for cfg, done in zip(configs, was_ready) if not done):
        for part, key in part_keys(cfg).items():
            jobs.setdefault((part, key), (cfg, part))
    ordered = sorted(jobs.values(), key=lambda job: LONGEST_FIRST.index(job[1]))
    with ProcessPoolExecutor(max(1, workers or os.cpu_count() or 1), mp_context=get_context("spawn"),
                             initializer=os.nice, initargs=(CHILD_NICENESS,)) as pool:
        futures = [pool.submit(warm, *job) for job in ordered]
        if progress is not None and ordered:
            progress(0, len(ordered))
        for done, future in enumerate(as_completed(futures), 1):
            future.result()
            if progress is not None:
                progress(done, len(ordered))
    for cfg, done in zip(configs, was_ready):
        if not done:
            _touch_mark(variant_key(cfg))
    return was_ready


def compile_ahead(cfg: SimConfig) -> None:
    """Where the disk cache can keep compiled code and ``cfg``'s step is not there yet, compile it
    in child processes, its parts at once, and mark it ready: the caller then only loads it, in
    about the time of the sweep alone. Where a child fails (a package this Python's children
    cannot import, say), this returns and the caller compiles it itself."""
    if CACHE.path is None or ready(cfg):
        return
    try:
        _compile_parts(cfg, 0, [], sweep_first=True)    # (at the caller's priority: it waits for them)
    except (RuntimeError, OSError) as exc:
        log.info(f"pixelsand: {exc}; compiling in this process instead")
        return
    _touch_mark(variant_key(cfg))


def _compile_parts(cfg: SimConfig, niceness: int, children: list[_Child], sweep_first: bool = False) -> None:
    """Compile each part of ``cfg``'s step (PARTS) in a child process of its own, at once, ``niceness``
    below this one, and wait for them; ``children`` holds them meanwhile (for whoever may end them).
    ``sweep_first`` (where this process only waits): the other parts BEHIND_THE_SWEEP lower still
    (beside a simulation that runs meanwhile, that would starve them and delay the whole). Where one
    cannot start (OSError) or fails (RuntimeError, its error), the rest are ended, as of no use then,
    and the error raised."""
    try:
        for part in PARTS:
            behind = BEHIND_THE_SWEEP if sweep_first and part != PARTS[0] else 0
            children.append(_start_child(cfg, part, niceness + behind))
        for child in children:
            child.wait()
    except (RuntimeError, OSError):
        for child in children:
            child.kill()
        raise


def ready(cfg: SimConfig) -> bool:
    """Whether ``cfg``'s compiled step is in the disk cache (warmed here or by another process) and
    the cache is sound: a damaged index or a missing data file (compile_cache.discard_damaged)
    makes it not ready, so it is compiled again in the background."""
    mark = _mark(variant_key(cfg))
    if mark is None or not mark.exists():
        return False
    if discard_damaged():
        for other in mark.parent.glob("ready-*"):    # (which variants used what was removed is not known)
            other.unlink(missing_ok=True)
        return False
    return True


def _start_method() -> str:
    """How a child process starts: "fork" (this process forked) where no Python thread but this one
    runs (one could hold a lock the child needs: logging's, say), else "spawn" (a new Python). A forked
    child does not import numba and the package again (~1 s of CPU each). The native pools of numpy's
    BLAS fork safely, and the child runs none of numba's threads."""
    return "fork" if hasattr(os, "fork") and threading.active_count() == 1 else "spawn"


def _start_child(cfg: SimConfig, part: str | None, niceness: int) -> _Child:
    """A child process warming ``cfg``'s ``part``, ``niceness`` below this one: this process forked
    where it can be (:func:`_start_method`), else a new Python (:func:`main`)."""
    return (_Forked if _start_method() == "fork" else _Spawned)(cfg, part, niceness)


class _Child:
    """A child process warming a configuration's part, its errors kept in a temporary file (a pipe
    that nobody reads while it waits for another child could fill and stop it)."""

    def __init__(self) -> None:
        self._errors = tempfile.TemporaryFile()

    def wait(self) -> None:
        """Wait for it to end; RuntimeError with its last line of error where it failed."""
        try:
            if self._wait() != 0:
                self._errors.seek(0)
                lines = self._errors.read().decode(errors="replace").strip().splitlines()
                raise RuntimeError(f"compiling in a child process failed: {lines[-1] if lines else 'no message'}")
        finally:
            self._errors.close()

    def _wait(self) -> int:
        """Its exit status, once it has ended."""
        raise NotImplementedError

    def kill(self) -> None:
        """End it (and reap it: it is gone once this returns)."""
        raise NotImplementedError


class _Spawned(_Child):
    """A child that is a new Python running this module's :func:`main` with this process's module path
    (``python -m`` would put the working directory first, and a checkout there would be compiled instead
    of this package: its code would never reach this process)."""

    def __init__(self, cfg: SimConfig, part: str | None, niceness: int) -> None:
        super().__init__()
        start = f"import sys\nsys.path[:] = {sys.path!r}\nfrom {__name__} import main\nsys.exit(main())"
        self.process = subprocess.Popen([sys.executable, "-c", start], stdin=subprocess.PIPE,
                                        stdout=subprocess.DEVNULL, stderr=self._errors,
                                        env={**os.environ, PARENT_ENV: str(os.getpid())})
        try:
            self.process.stdin.write(pickle.dumps((cfg, part, niceness)))
            self.process.stdin.close()
        except BrokenPipeError:     # it ended at once: wait says how
            pass

    def _wait(self) -> int:
        return self.process.wait()

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


class _Forked(_Child):
    """A child that is this process forked: it has imported what warming needs already."""

    def __init__(self, cfg: SimConfig, part: str | None, niceness: int) -> None:
        super().__init__()
        self._status: int | None = None
        parent = os.getpid()
        sys.stdout.flush()    # (what is buffered would be written twice)
        sys.stderr.flush()
        with warnings.catch_warnings():    # (Python 3.12 warns of numpy's BLAS pools, which fork safely)
            warnings.filterwarnings("ignore", message=r"This process .* is multi-threaded",
                                    category=DeprecationWarning)
            self.pid = os.fork()
        if self.pid == 0:
            _forked_main(cfg, part, niceness, parent, self._errors.fileno())

    def _wait(self) -> int:
        if self._status is None:
            self._status = os.waitstatus_to_exitcode(os.waitpid(self.pid, 0)[1])
        return self._status

    def kill(self) -> None:
        if self._status is None:
            os.kill(self.pid, signal.SIGKILL)
            self._wait()


def _forked_main(cfg: SimConfig, part: str | None, niceness: int, parent: int, errors: int) -> NoReturn:
    """The forked child: warm ``cfg``'s ``part`` with its output where a spawned child's goes (standard
    error into ``errors``), and exit without this process's exit handlers (they are the parent's)."""
    status = 1
    try:
        os.dup2(errors, 2)
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        _warm_as_child(cfg, part, niceness, parent)
        status = 0
    except BaseException:  # noqa: BLE001 - the child's error, for the parent to report
        traceback.print_exc()
    finally:
        sys.stderr.flush()
        os._exit(status)


class Compilation:
    """A configuration's CPU backend, made while something else runs: the step's parts compiled in
    child processes at once (at a lower priority) into the disk cache, then the backend built and its
    compiled code loaded on a thread of this process. Where nothing can be cached, the thread
    compiles it here instead (numba's compiler then shares the GIL with the caller). With
    ``in_child`` False (the step is cached already) no child is started: the thread loads it.

    :attr:`backend` is the CPU backend once :meth:`done`, or None, with :attr:`error` saying why.
    """

    def __init__(self, cfg: SimConfig, in_child: bool = True) -> None:
        self.cfg = cfg
        self._in_child = in_child    # False: the step is cached already, only loaded here
        self.backend: CompiledBackend | None = None
        self.error = ""
        self.seconds = 0.0
        self._children: list[_Child] = []
        self._cancelled = False
        self._started = time.perf_counter()
        self._thread = threading.Thread(target=self._run, name="pixelsand-compile", daemon=True)
        self._thread.start()

    def done(self) -> bool:
        return not self._thread.is_alive()

    def wait(self) -> None:
        self._thread.join()

    def _run(self) -> None:
        try:
            if CACHE.path is not None and self._in_child:
                self._compile_in_children()
                if not self._cancelled:
                    _touch_mark(variant_key(self.cfg))    # (the parts are all there: ready to load)
            if not self._cancelled:
                self.backend = self._load()
        except Exception as exc:  # noqa: BLE001 - reported to the simulation, which goes on without it
            self.error = f"{type(exc).__name__}: {exc}"
        self.seconds = time.perf_counter() - self._started

    def _load(self) -> CompiledBackend:
        """The backend, its compiled code loaded: some 0.2 s, mostly Python holding the GIL, so
        this thread hands the GIL over more often meanwhile (sys.setswitchinterval) and the
        caller's frames are not held up."""
        interval = sys.getswitchinterval()
        sys.setswitchinterval(LOADING_SWITCH_INTERVAL_S)
        try:
            backend = CompiledBackend(self.cfg, self.cfg.threads)
            backend.prepare()
            return backend
        finally:
            sys.setswitchinterval(interval)

    def _compile_in_children(self) -> None:
        """Each part of the step (PARTS) in a child process of its own, at once (a cold start hands
        over in about the time of the sweep alone)."""
        try:
            _compile_parts(self.cfg, CHILD_NICENESS, self._children)
        except RuntimeError:
            if not self._cancelled:    # (cancelling ends them: that is no failure)
                raise

    def cancel(self) -> None:
        """Stop (a child process still compiling is ended), and give back a backend already made."""
        self._cancelled = True
        for child in self._children:
            child.kill()
        self._thread.join(timeout=5.0)
        if self.backend is not None:
            self.backend.close()
            self.backend = None


def _end_with_parent(parent: int) -> None:
    """Be ended when the parent is (a node that exits at once on SIGINT, before its compile is
    cancelled, leaves no compiler behind): Linux's parent-death signal."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)    # PR_SET_PDEATHSIG
    except (OSError, AttributeError):     # not Linux: the compile ends by itself a few seconds later
        return
    if os.getppid() != parent:    # it died before the signal was set
        os._exit(0)


def main() -> int:
    """The child: warm the configuration (or its part) pickled on stdin, at the niceness given."""
    parent = int(os.environ.get(PARENT_ENV, os.getppid()))
    cfg, part, niceness = pickle.loads(sys.stdin.buffer.read())
    _warm_as_child(cfg, part, niceness, parent)
    return 0


def _warm_as_child(cfg: SimConfig, part: str | None, niceness: int, parent: int) -> None:
    """What a child of either kind does: end with ``parent``, run ``niceness`` lower, warm ``cfg``'s ``part``."""
    _end_with_parent(parent)
    os.nice(niceness)
    warm(cfg, part)
