"""What every test module shares: simulations that are closed after the test
(:func:`closing`), and skips that say why where EGL, numba or rclpy is missing.

A test that needs one of them says so with a marker (``needs_gl``,
``needs_numba``, ``needs_ros``); a test parametrized over backends needs GL
for ``"gl"`` and numba for ``"cpu"`` without saying more.
"""

from __future__ import annotations

import functools
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from pixelsand_ros.config import BACKENDS
from pixelsand_ros.simulation import GLUnavailableError, Simulation


@functools.lru_cache(maxsize=None)
def missing(need: str) -> str | None:
    """Why ``need`` (gl, numba, ros) cannot be had here, or None."""
    if need == "gl":
        from pixelsand_ros.backends.gl import shared_context
        try:
            shared_context()
        except GLUnavailableError as exc:
            return f"no OpenGL 4.3 context: {exc}"
        return None
    module = {"numba": "numba", "ros": "rclpy"}[need]
    return None if importlib.util.find_spec(module) else f"{module} is not installed"


#: what a backend parameter needs
BACKEND_NEEDS = {"gl": "gl", "cpu": "numba"}


def pytest_configure(config) -> None:
    for need in ("gl", "numba", "ros"):
        config.addinivalue_line("markers", f"needs_{need}: skipped, saying why, where {need} is missing")


def pytest_collection_modifyitems(config, items) -> None:
    for item in items:
        needs = {mark.name[len("needs_"):] for mark in item.iter_markers() if mark.name.startswith("needs_")}
        callspec = getattr(item, "callspec", None)
        if callspec is not None:
            needs |= {BACKEND_NEEDS[v] for v in callspec.params.values() if isinstance(v, str) and v in BACKEND_NEEDS}
        reasons = [reason for need in sorted(needs) if (reason := missing(need))]
        if reasons:
            item.add_marker(pytest.mark.skip(reason="; ".join(reasons)))


def pytest_sessionfinish(session) -> None:
    """The shared-memory segments of the nodes the suite ended by SIGKILL (Fast DDS leaves them in
    /dev/shm, up to the node's 64 MB profile segment each) go, by Fast DDS's own tool, which takes only
    those whose process is gone; once, in the process that ran the session (not an xdist worker)."""
    tool = Path(sys.executable).with_name("fastdds")
    if hasattr(session.config, "workerinput") or not tool.is_file():
        return
    subprocess.run([str(tool), "shm", "clean"], capture_output=True, timeout=60, check=False)


@pytest.fixture
def closing():
    """``closing(sim)`` returns ``sim``, and closes it after the test whatever the test did."""
    opened: list[Simulation] = []

    def track(sim: Simulation) -> Simulation:
        opened.append(sim)
        return sim
    yield track
    for sim in opened:
        sim.close()


@pytest.fixture(scope="session")
def hostile_files(tmp_path_factory):
    """Every hostile scene file of :mod:`test.hostile_inputs`, made once: case name → path."""
    from .hostile_inputs import make_all
    return make_all(tmp_path_factory.mktemp("hostile"))


@pytest.fixture(params=BACKENDS)
def sim(request):
    """A small dense pile five steps in, on each backend (a module may define its own ``sim``)."""
    from .scenes_for_tests import dense_pile
    s = dense_pile(24, 20).build(request.param, "float")
    s.step(5)
    yield s
    s.close()
