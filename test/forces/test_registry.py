"""The force registry (forces/__init__.py): a scene file or a configuration with a bad force or
too many of a kind is refused, saying what is accepted."""

import pytest

from pixelsand_ros.forces import Accelerate, ColorSort
from pixelsand_ros.scenes import SceneError, load_scene_file
from pixelsand_ros.simulation import SimConfig


@pytest.mark.parametrize("text,word", [
    ("forces: [{kind: gust, strength: 1}]\n", "must be one of color_sort"),
    ("forces: [{kind: color_sort}]\n", "needs strength"),
    ("forces: [{kind: color_sort, strength: 10, region: {rect: [0.5, 0, 0.2, 1]}}]\n", "x0 < x1"),
    ("forces: [{kind: color_sort, strength: 10, region: {size: 3}}]\n", "unknown key 'size'"),
    ("forces: [{kind: color_sort, strength: -5}]\n", "strength"),
    ("forces: [{kind: color_sort, strength: 5, jitter: 20.0}]\n", "jitter"),
    ("forces: [{kind: noise_wind, strength: 5, jitter: 0.5}]\n", "jitter does not apply to noise_wind"),
    ("forces: [{kind: accelerate}]\n", "either vector"),
    ("forces: [{kind: accelerate, vector: [0, 1], angle: 1.0, magnitude: 3}]\n", "either vector"),
    ("forces: [{kind: accelerate, angle: 1.0}]\n", "either vector"),
    ("forces: [{kind: accelerate, strength: 3, vector: [0, 1]}]\n", "strength does not apply to accelerate"),
    ("forces: [{kind: pin, color: [1, 2]}]\n", "three integers"),
    ("forces: [{kind: pin, color: [0, 0, 300]}]\n", "three integers"),
    ("forces: [{kind: pin, cell: 4}]\n", "cell does not apply to pin"),
])
def test_bad_force_in_scene_file(tmp_path, text, word):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=word) as err:
        load_scene_file(path)
    assert "forces[0]" in str(err.value)


def test_bad_force_in_config():
    with pytest.raises(ValueError, match="forces"):
        SimConfig(forces=("wind",))
    with pytest.raises(ValueError, match="color_sort up to 1"):
        SimConfig(forces=(ColorSort(1.0), ColorSort(2.0)))
    with pytest.raises(ValueError, match="accelerate up to 4"):
        SimConfig(forces=tuple(Accelerate(vector=(0.0, 1.0)) for _ in range(5)))
