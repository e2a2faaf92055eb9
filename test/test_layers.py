"""The package's structure holds: imports point down the layers README.md
names, rclpy stays in the ROS layer, and every backend implements the Backend
protocol, structurally, with its signatures."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Generic, Protocol

import pytest

from pixelsand_ros.backends import Backend, StepBatch

PACKAGE = Path(__file__).resolve().parents[1] / "pixelsand_ros"
#: top to bottom; a module may import from its own layer and the ones below it
LAYERS = [
    ("ros", "cli", "tools", "show"),
    ("simulation", "arguments", "handover", "timeline", "world", "bodies", "walls", "scenes", "scene_elements",
     "display"),
    ("backends",),
    ("config",),
    ("forces",),
    ("compiled", "link_only", "compile_cache", "images", "materials", "model", "validate", "resources", "user_files", "yaml12"),
]


def _layer(module: str) -> int:
    top = module.split(".")[0]
    return next(i for i, names in enumerate(LAYERS) if top in names)


def _imports(path: Path) -> list[tuple[str, int]]:
    """The package modules a file imports (module path relative to the package), with line numbers."""
    here = path.relative_to(PACKAGE).with_suffix("").parts
    package = here[:-1] if here[-1] != "__init__" else here[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[:len(package) - node.level + 1] if node.level > 1 else package
            target = list(base) + (node.module.split(".") if node.module else [])
            names = [target + [alias.name] for alias in node.names] if not node.module else [target]
            found += [(".".join(name), node.lineno) for name in names if name]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pixelsand_ros."):
            found.append((node.module[len("pixelsand_ros."):], node.lineno))
    return found


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts and p.name != "__init__.py"
                  or p.parent != PACKAGE and p.name == "__init__.py")


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down_the_layers(path):
    own = _layer(".".join(path.relative_to(PACKAGE).with_suffix("").parts))
    upward = [f"line {line}: {module}" for module, line in _imports(path) if _layer(module) < own]
    assert not upward, f"{path.name} imports from a layer above its own: {upward}"


def test_rclpy_is_imported_in_the_ros_layer_only_and_not_by_its_parameter_table():
    importers = []
    for path in _modules():
        tree = ast.parse(path.read_text())
        names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module] + [
            a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        if any(name.split(".")[0] in ("rclpy", "rcl_interfaces", "sensor_msgs", "geometry_msgs", "std_srvs",
                                      "diagnostic_msgs") for name in names):
            importers.append(str(path.relative_to(PACKAGE)))
    assert importers and all(p.startswith("ros/") for p in importers), importers
    assert "ros/parameters.py" not in importers and "ros/frames.py" not in importers


def _backend_classes():
    from pixelsand_ros.backends.reference import NumpyBackend
    classes = [pytest.param(NumpyBackend, id="numpy")]
    try:
        from pixelsand_ros.backends.cpu import CompiledBackend
        classes.append(pytest.param(CompiledBackend, id="cpu"))
    except ImportError:
        pass
    from pixelsand_ros.backends.gl import GLBackend
    return classes + [pytest.param(GLBackend, id="gl")]


def _protocol_members(protocol) -> tuple[set[str], dict[str, inspect.Signature]]:
    """A protocol's data members and its methods' signatures (its own and those it extends)."""
    data, methods = set(), {}
    for k in reversed(protocol.__mro__):
        if k in (object, Protocol, Generic) or not getattr(k, "_is_protocol", False):
            continue
        data |= set(k.__dict__.get("__annotations__", {}))
        methods.update({name: inspect.signature(v) for name, v in k.__dict__.items()
                        if callable(v) and not name.startswith("_")})
    return data, methods


def _parameters(signature: inspect.Signature) -> list[str]:
    return [p.name for p in signature.parameters.values()]


@pytest.mark.parametrize("cls", _backend_classes())
def test_every_backend_implements_the_protocol_with_its_signatures(cls):
    """Structurally: no backend inherits the protocol (whose empty bodies would stand in for a
    missing method), and each defines every method with the protocol's parameters."""
    assert Backend not in cls.__mro__
    _, methods = _protocol_members(Backend)
    assert {"load", "run", "read_color", "stamp", "close", "export_state", "import_state", "set_walls"} <= set(methods)
    for name, want in methods.items():
        got = getattr(cls, name, None)
        assert callable(got), f"{cls.__name__} lacks Backend.{name}"
        assert _parameters(inspect.signature(got)) == _parameters(want), \
            f"{cls.__name__}.{name}{inspect.signature(got)} is not Backend.{name}{want}"
    run = inspect.signature(cls.run).parameters["steps"].annotation
    assert run in ("StepBatch", StepBatch), f"{cls.__name__}.run takes {run}, not a StepBatch"


@pytest.mark.parametrize("backend", ["gl", "cpu", "numpy"])
def test_a_running_backend_has_every_data_member(backend, closing):
    from pixelsand_ros.simulation import SimConfig, Simulation
    sim = closing(Simulation(SimConfig(width=8, height=6, backend=backend)))
    sim.step(1)
    assert isinstance(sim._backend, Backend)     # (runtime_checkable: the members are there)
    data, _ = _protocol_members(Backend)
    assert {"name", "threads", "idle", "gone"} <= data
    for name in data:
        assert hasattr(sim._backend, name), name
