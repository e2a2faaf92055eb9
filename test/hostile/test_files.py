"""Hostile and careless scene files, numbers and arguments (issue #22): each is refused with one
line that names the file and says what is accepted, never a traceback, a hang or a memory
blow-up; the library raises ValueError for any bad argument. ``hostile_inputs.CASES`` are the
files; ``benchmarks/hostile_inputs.py`` times them."""

from __future__ import annotations

import json
import subprocess
import sys
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ..hostile_inputs import BY_NAME, CASES, alias_bomb, named_file, sampled
from pixelsand_ros import forces, images
from pixelsand_ros.display import SpeedLines
from pixelsand_ros.forces import Region
from pixelsand_ros.images import codec
from pixelsand_ros.scenes import SceneError, SceneRunner, default_scene, load_scene, parse_scene
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.yaml12 import MAX_DEPTH, MAX_VALUES, YamlError, read_yaml

def _build(path: Path) -> None:
    """What a user's run does with a scene: load it, make its simulation, load its image."""
    scene = load_scene(str(path)).with_config(backend="numpy")
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())


@pytest.mark.parametrize("name", [c.name for c in CASES])
def test_the_library_refuses_each_with_a_value_error_naming_the_file(hostile_files, name):
    case, path = BY_NAME[name], hostile_files[name]
    with pytest.raises(ValueError) as err:
        _build(path)
    message = str(err.value)
    assert "\n" not in message and len(message) < 600, message
    assert named_file(case, path) in message and case.words.lower() in message.lower(), message


def test_a_refused_bomb_stays_within_100_mb_of_a_normal_start(hostile_files):
    """In one process: the peak after refusing every case, against the peak after a normal
    load and run of a scene."""
    probe = ("import json, resource, sys\n"
             "from pixelsand_ros.scenes import load_scene\n"
             "from pixelsand_ros.simulation import Simulation\n"
             "def peak(): return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
             "s = load_scene('default').with_config(width=64, height=48, backend='numpy')\n"
             "sim = Simulation(s.config); sim.load_image(s.initial_image()); sim.step(2); sim.close()\n"
             "normal = peak()\n"
             "for path in json.loads(sys.argv[1]):\n"
             "    try:\n"
             "        sc = load_scene(path).with_config(backend='numpy')\n"
             "        with Simulation(sc.config) as sim: sim.load_image(sc.initial_image())\n"
             "    except ValueError:\n"
             "        pass\n"
             "print(json.dumps([normal, peak()]))")
    out = subprocess.run([sys.executable, "-c", probe, json.dumps([str(p) for p in hostile_files.values()])],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    normal, after = json.loads(out.stdout)
    assert after - normal <= 100, (normal, after)


@pytest.mark.parametrize("name", sampled([c.name for c in CASES]))
def test_the_cli_refuses_each_with_one_line(hostile_files, name, tmp_path):
    case, path = BY_NAME[name], hostile_files[name]
    pixelsand = Path(sys.executable).with_name("pixelsand")
    out = subprocess.run([str(pixelsand), "render", "--scene", str(path), "--frames", "1",
                          "--out", str(tmp_path / "x.png")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pixelsand: error: ") and "Traceback" not in out.stderr, lines
    assert named_file(case, path) in lines[0], lines


# -- YAML structure: whatever the text, a value or a YamlError -----------------------------------
def test_aliases_within_the_bounds_are_read():
    assert read_yaml("c: &c [1, 2, 3]\nd: [*c, *c]\n") == {"c": [1, 2, 3], "d": [[1, 2, 3], [1, 2, 3]]}
    assert read_yaml("m: &m {a: 1}\nn: {<<: *m, b: 2}\n")["n"] == {"a": 1, "b": 2}


def test_the_bounds_are_where_they_say():
    deep = "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)
    assert read_yaml(f"a: {deep}")["a"] is not None                      # the top mapping is a level too
    with pytest.raises(YamlError, match="nested more than"):
        read_yaml(f"a: [{deep}]")
    items = ", ".join(["1"] * (MAX_VALUES - 3))
    assert len(read_yaml(f"a: [{items}]")["a"]) == MAX_VALUES - 3     # the mapping, its key, the list
    with pytest.raises(YamlError, match="values"):
        read_yaml(f"a: [{items}, 1]")
    with pytest.raises(YamlError, match=r"line 1: a\[4\]\[1\]"):       # where, as a key path
        read_yaml(f"a: {alias_bomb()}")


yaml_atoms = st.sampled_from(["1", "-0.0", "1e400", "9" * 450, "x", "'q'", "~", "true", "*a", "&a 1", "&a [1]",
                              "!!binary aGk=", "!foo 1", "<<: *a", "? k", ":", "- ", "{", "}", "[", "]", ",",
                              "\n", "\n  ", "#", "---", "...", "\t", "\\u0000", "\x00", "%YAML 1.1\n"])


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(st.lists(yaml_atoms, max_size=40).map(" ".join))
def test_any_text_is_a_value_or_a_yaml_error(text):
    try:
        read_yaml(text)
    except YamlError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=80, deadline=None, derandomize=True, database=None)
@given(st.integers(1, 10), st.integers(1, 12), st.booleans())
def test_nested_aliases_are_read_or_refused_by_their_expanded_size(levels, width, mappings):
    """Aliases count as what they stand for: read exactly while the expanded document holds at
    most MAX_VALUES values, refused past it."""
    items, size = ["&a0 1"], [1]
    for i in range(1, levels):
        if mappings:
            items.append(f"&a{i} {{" + ", ".join(f"k{j}: *a{i - 1}" for j in range(width)) + "}")
            size.append(1 + width * (1 + size[-1]))
        else:
            items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
            size.append(1 + width * size[-1])
    expanded = 3 + sum(size)      # the top mapping, its key, the list, and what the list holds
    if expanded <= MAX_VALUES:
        assert len(read_yaml("a: [" + ", ".join(items) + "]")["a"]) == levels
    else:
        with pytest.raises(YamlError, match="values"):
            read_yaml("a: [" + ", ".join(items) + "]")


# -- numbers at and past every representable edge ---------------------------------------------------
EDGES = [10**400, -10**400, 2**63, -2**63 - 1, 2**1024, Fraction(10**400), Fraction(1, 3), Decimal("1e400"),
         Decimal("nan"), Decimal("1e-400"), 1.7976931348623157e308, -1.7976931348623157e308, 5e-324, -0.0,
         float("inf"), float("nan"), np.float32(3.4e38), np.float64("inf"), np.int64(2**62), True, None, "1",
         b"1", [1], 1 + 1j]
NUMBER_FIELDS = ["width", "height", "max_speed", "transfer_ratio", "seed", "bounce", "threads"]


@pytest.mark.parametrize("field", NUMBER_FIELDS)
@pytest.mark.parametrize("value", EDGES, ids=repr)
def test_config_numbers_at_the_edges_are_taken_or_refused_with_a_value_error(field, value):
    try:
        SimConfig(**{field: value})
    except ValueError as exc:
        assert field in str(exc) and len(str(exc)) < 300


@pytest.mark.parametrize("value", EDGES, ids=repr)
def test_vectors_and_calls_at_the_edges_are_taken_or_refused_with_a_value_error(value):
    with Simulation(SimConfig(width=8, height=6, backend="numpy")) as sim:
        for call in (lambda: SimConfig(gravity=(0.0, value)), lambda: sim.set_gravity((value, 0.0)),
                     lambda: sim.explode(value, 1.0, 10.0, 2.0), lambda: sim.explode(1.0, 1.0, value, 2.0),
                     lambda: sim.advance(value), lambda: sim.advance(0.01, value), lambda: sim.step(value),
                     lambda: sim.shift(value, 0), lambda: sim.set_bounce(value), lambda: sim.set_transfer_ratio(value),
                     lambda: sim.stamp(np.zeros((2, 2, 4), np.uint8), 0, 0, (value, 0.0))):
            try:
                call()
            except ValueError:
                pass


SCENE_NUMBERS = {
    "max_speed": lambda v: {"max_speed": v}, "gravity": lambda v: {"gravity": [0, v]},
    "explosion at": lambda v: {"explosions": [{"at": v, "x": 0.5, "y": 0.5, "strength": 1, "radius": 0.1}]},
    "explosion radius": lambda v: {"explosions": [{"at": 0, "x": 0.5, "y": 0.5, "strength": 1, "radius": v}]},
    "explosion every": lambda v: {"explosions": [{"at": 0, "x": 0.5, "y": 0.5, "strength": 1, "radius": 0.1,
                                                  "every": v}]},
    "emitter rate": lambda v: {"emitters": [{"rect": [0, 0, 0.5, 0.5], "rate": v}]},
    "emitter rect": lambda v: {"emitters": [{"rect": [0, 0, v, 0.5], "rate": 1}]},
    "emitter stop": lambda v: {"emitters": [{"rect": [0, 0, 0.5, 0.5], "rate": 1, "stop": v}]},
    "force start": lambda v: {"forces": [{"kind": "accelerate", "vector": [1, 0], "start": v}]},
    "force duration": lambda v: {"forces": [{"kind": "accelerate", "vector": [1, 0], "duration": v}]},
    "force angle": lambda v: {"forces": [{"kind": "accelerate", "angle": v, "magnitude": 1}]},
    "region rate": lambda v: {"forces": [{"kind": "pin", "region": {"rect": [0, 0, 1, 1], "rate": [v, 0, 0, 0]}}]},
    "noise cell": lambda v: {"forces": [{"kind": "noise_wind", "strength": 1, "cell": v}]},
    "noise point": lambda v: {"forces": [{"kind": "noise_wind", "strength": 1, "point": [v, 0]}]},
    "noise seed": lambda v: {"forces": [{"kind": "noise_wind", "strength": 1, "seed": v}]},
    "sort strength": lambda v: {"forces": [{"kind": "color_sort", "strength": v}]},
    "collect brake": lambda v: {"forces": [{"kind": "collect", "target": "builtin:logo", "strength": 1,
                                            "brake": v}]},
    "pin color": lambda v: {"forces": [{"kind": "pin", "color": [v, 0, 0]}]},
}


@pytest.mark.parametrize("key", sorted(SCENE_NUMBERS))
@pytest.mark.parametrize("value", [10**400, -10**400, 2**64, 1e308, float("nan"), float("inf"), -0.0, 5e-324],
                         ids=repr)
def test_scene_numbers_at_the_edges_are_taken_or_refused_naming_the_file(key, value):
    try:
        parse_scene({"canvas": {"width": 16, "height": 12}, **SCENE_NUMBERS[key](value)}, "edge.yaml")
    except SceneError as exc:
        assert str(exc).startswith("edge.yaml: ") and len(str(exc)) < 400, exc


# -- any bad argument to a public function: a ValueError ------------------------------------------
BAD_ARGUMENTS = [None, 10**400, -1, 2**40, "x", [1], float("nan"), Fraction(10**400), b"\0", {}, "a\0b",
                 np.zeros((2, 2)), object()]
RGBA = np.zeros((4, 4, 4), np.uint8)
PUBLIC_CALLS = {
    "builtin w": lambda v, s, r: images.builtin("heap", v, 8),
    "builtin name": lambda v, s, r: images.builtin(v, 8, 8),
    "builtin seed": lambda v, s, r: images.builtin("heap", 8, 8, v),
    "fit_to_canvas w": lambda v, s, r: images.fit_to_canvas(RGBA, v, 4),
    "fit_to_canvas image": lambda v, s, r: images.fit_to_canvas(v, 4, 4),
    "read_png": lambda v, s, r: images.read_png(v), "image_file_size": lambda v, s, r: images.image_file_size(v),
    "write_png image": lambda v, s, r: images.write_png("unused.png", v),
    "on_background": lambda v, s, r: images.on_background(v),
    "resolve_image": lambda v, s, r: images.resolve_image(v, 8, 8),
    "resolve_image w": lambda v, s, r: images.resolve_image("builtin:heap", v, 8),
    "SpeedLines": lambda v, s, r: SpeedLines(v), "SpeedLines.apply": lambda v, s, r: SpeedLines(0.5).apply(v),
    "load_scene": lambda v, s, r: load_scene(v), "parse_scene": lambda v, s, r: parse_scene(v, "x.yaml"),
    "read_yaml": lambda v, s, r: read_yaml(v), "Simulation": lambda v, s, r: Simulation(v),
    "Region": lambda v, s, r: Region(v), "Region rate": lambda v, s, r: Region((0, 0, 1, 1), v),
    "ColorSort": lambda v, s, r: forces.ColorSort(v),
    "ColorSort jitter": lambda v, s, r: forces.ColorSort(1.0, jitter=v),
    "NoiseWind": lambda v, s, r: forces.NoiseWind(v),
    "NoiseWind cell": lambda v, s, r: forces.NoiseWind(1.0, cell=v),
    "NoiseWind seed": lambda v, s, r: forces.NoiseWind(1.0, seed=v),
    "NoiseWind point": lambda v, s, r: forces.NoiseWind(1.0, point=v),
    "NoiseWind window": lambda v, s, r: forces.NoiseWind(1.0, window=v),
    "Collect": lambda v, s, r: forces.Collect(v, 1.0),
    "Collect brake": lambda v, s, r: forces.Collect("builtin:logo", 1.0, v),
    "Accelerate": lambda v, s, r: forces.Accelerate(vector=v),
    "Accelerate angle": lambda v, s, r: forces.Accelerate(angle=v, magnitude=1.0),
    "Pin": lambda v, s, r: forces.Pin(color=v), "Pin region": lambda v, s, r: forces.Pin(region=v),
    "SimConfig forces": lambda v, s, r: SimConfig(forces=v), "SimConfig gravity": lambda v, s, r: SimConfig(gravity=v),
    "SimConfig borders": lambda v, s, r: SimConfig(borders=v),
    "SimConfig precision": lambda v, s, r: SimConfig(precision=v),
    "encode_frame": lambda v, s, r: codec.encode_frame(RGBA, v),
    "encode_frame image": lambda v, s, r: codec.encode_frame(v, "rgba8"),
    "encode_into encoding": lambda v, s, r: codec.encode_into(RGBA, v, bytearray(64)),
    "encode_into buffer": lambda v, s, r: codec.encode_into(RGBA, "rgba8", v),
    "decode_image encoding": lambda v, s, r: codec.decode_image(v, 2, 2, 8, bytes(16), 100, (4, 4)),
    "decode_image width": lambda v, s, r: codec.decode_image("rgba8", v, 2, 8, bytes(16), 100, (4, 4)),
    "decode_image data": lambda v, s, r: codec.decode_image("rgba8", 2, 2, 8, v, 100, (4, 4)),
    "decode_image fit": lambda v, s, r: codec.decode_image("rgba8", 2, 2, 8, bytes(16), 100, v),
    "load_image": lambda v, s, r: s.load_image(v),
    "load_image speed": lambda v, s, r: s.load_image(np.zeros((8, 8, 4), np.uint8), v),
    "stamp": lambda v, s, r: s.stamp(v), "stamp x": lambda v, s, r: s.stamp(RGBA, v, 0),
    "stamp speed": lambda v, s, r: s.stamp(RGBA, 0, 0, v),
    "read_into": lambda v, s, r: s.read_into("image", v),
    "read_into what": lambda v, s, r: s.read_into(v, bytearray(10)),
    "configure": lambda v, s, r: s.configure(borders=v),
    "explode radius": lambda v, s, r: s.explode(1, 1, 1, v), "advance cap": lambda v, s, r: s.advance(0.1, 1.0, v),
    "advance deadline": lambda v, s, r: s.advance(0.1, 1.0, None, v),
    "advance before_steps": lambda v, s, r: s.advance(0.01, 1.0, None, None, v),
    "shift": lambda v, s, r: s.shift(v, 0), "SceneRunner.advance": lambda v, s, r: r.advance(v),
    "SceneRunner.advance time_scale": lambda v, s, r: r.advance(0.01, v),
    "SceneRunner": lambda v, s, r: SceneRunner(v, s),
}


@pytest.mark.parametrize("call", sorted(PUBLIC_CALLS))
def test_any_bad_argument_to_a_public_function_is_a_value_error(call, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with Simulation(SimConfig(width=8, height=8, backend="numpy")) as sim:
        runner = SceneRunner(default_scene().with_config(width=8, height=8, backend="numpy"), sim)
        for value in BAD_ARGUMENTS:
            try:
                PUBLIC_CALLS[call](value, sim, runner)
            except ValueError:
                pass
