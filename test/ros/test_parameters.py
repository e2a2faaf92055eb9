"""The parameter table is the one source: the shipped params file, the table
in docs/ROS.md and the node's descriptors are made from it and agree with it."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from pixelsand_ros.ros.parameters import PARAMS, coerce, defaults, markdown_table, params_file_text, same_value
from pixelsand_ros.scenes import load_scene

ROOT = Path(__file__).resolve().parents[2]
README_BEGIN, README_END = "<!-- parameters: begin -->", "<!-- parameters: end -->"


def test_shipped_params_file_is_the_generated_one():
    shipped = (ROOT / "config" / "pixelsand.params.yaml").read_text()
    assert shipped == params_file_text(load_scene("default")), "run: pixelsand params > config/pixelsand.params.yaml"


def test_params_file_lists_every_parameter_at_its_default_for_any_node():
    listed = yaml.safe_load((ROOT / "config" / "pixelsand.params.yaml").read_text())
    assert list(listed) == ["/**"]                       # any name, any namespace
    values = listed["/**"]["ros__parameters"]
    assert set(values) == set(PARAMS)
    assert values == defaults(load_scene("default"))


def test_the_docs_table_is_the_generated_one():
    text = (ROOT / "docs" / "ROS.md").read_text()
    table = text[text.index(README_BEGIN) + len(README_BEGIN):text.index(README_END)].strip() + "\n"
    assert table == markdown_table(load_scene("default")), "run: pixelsand docs"


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_every_default_passes_its_own_check_and_every_row_says_what_it_accepts(name):
    param = PARAMS[name]
    param.validate(defaults(load_scene("default"))[name])
    assert param.constraints(), name
    assert param.live == ("read-only" not in param.constraints())


@pytest.mark.parametrize("name,value", [
    ("rate", 0.0), ("rate", math.nan), ("width", 0), ("width", True), ("precision", "half"),
    ("gravity", [0.0]), ("gravity", [0.0, 2e9]), ("borders", ["closed", "lava"]), ("borders", ["open"] * 3),
    ("encoding", "yuv422"), ("seed", -1), ("image", ""), ("explosion_strength", 1e10),
    ("frame_id", "sand\0box"), ("borders", ["closed", "op\0en"]), ("world_frame", "m\0ap"),
])
def test_bad_values_are_refused_with_what_is_accepted(name, value):
    with pytest.raises(ValueError) as err:
        PARAMS[name].validate(value)
    assert name.split("_")[0] in str(err.value)


def test_integers_for_doubles_are_taken_as_doubles():
    assert coerce("rate", 30) == 30.0 and isinstance(coerce("rate", 30), float)
    assert coerce("gravity", [0, 300]) == [0.0, 300.0]
    assert coerce("width", 64) == 64 and coerce("rate", True) is True and coerce("scene", 3) == 3


def test_same_value_compares_arrays_and_types():
    assert same_value([0.0, 300.0], (0.0, 300.0)) and same_value("a", "a")
    assert not same_value(1, 1.0) and not same_value(math.nan, math.nan) and not same_value([1.0], [1.0, 2.0])


def test_bounds_are_shown_exactly():
    from pixelsand_ros.validate import check_range
    with pytest.raises(ValueError) as err:
        check_range("gravity[0]", 1.0000000001e9, -1e9, 1e9)
    assert "[-1000000000, 1000000000], got 1000000000.1" in str(err.value)


def test_scene_keys_that_name_parameters_accept_the_same_values():
    """The scene schema and the node's table agree: same type, and each bound
    holds in a scene file as it does for the parameter."""
    from pixelsand_ros.scenes import SceneError, parse_scene, schema as scene_schema
    types = {"number": "double", "int": "int", "bool": "bool", "string": "string", "pair": "double[]",
             "borders": "string[]"}
    top = scene_schema()
    _CANVAS = top["canvas"]
    schema = {**{k: v for k, v in top.items() if k in PARAMS}, **_CANVAS}
    assert set(schema) >= {"max_speed", "precision", "gravity", "transfer_ratio", "borders", "bounce", "sliding",
                           "resting", "seed", "image", "width", "height"}
    for key, kind in schema.items():
        assert types[kind] == PARAMS[key].type, key

    def scene(key, value):
        data = {"canvas": {key: value}} if key in _CANVAS else {key: value}
        if key == "repose_angle":    # (it needs sliding and the rest rule)
            data.update(sliding=True, resting=True)
        return parse_scene(data, "s.yaml")
    for key in schema:
        bounds = PARAMS[key].bounds
        if bounds is None:
            continue
        for edge in bounds:
            scene(key, type(edge)(edge) if key in _CANVAS or key == "seed" else float(edge))
            PARAMS[key].validate(edge)
        beyond = bounds[1] + 1 if isinstance(bounds[1], int) else bounds[1] * 1.5 + 1
        with pytest.raises(SceneError):
            scene(key, beyond)
        with pytest.raises(ValueError):
            PARAMS[key].validate(beyond)
    for key in ("precision", "borders"):
        for choice in PARAMS[key].choices:
            scene(key, choice)
        with pytest.raises(SceneError):
            scene(key, "lava")
