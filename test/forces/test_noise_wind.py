"""The noise wind (forces/noise_wind.py): sand gathers in its tracks and blows along, or outward
from a point; scene files take it; the backends agree."""

import numpy as np
import pytest

from pixelsand_ros.config import PRECISIONS
from pixelsand_ros.forces import Region
from pixelsand_ros.scenes import SceneError, load_scene_file
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import unique_colours
from .common import agree_with_invariants


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_noise_wind_backends_agree_and_invariants_hold(precision, closing):
    from pixelsand_ros.forces import NoiseWind
    mask = np.random.default_rng(6).random((48, 64)) < 0.3
    agree_with_invariants(closing, mask, precision, (0.0, 60.0),
                           NoiseWind(200.0, cell=12, angle=0.3,
                                     region=Region((0.0, 0.2, 1.0, 1.0), (0.0, -0.05, 0.0, 0.0))))


def test_noise_wind_gathers_sand_in_its_tracks_and_blows_along():
    from pixelsand_ros.forces import NoiseWind
    w, h = 128, 96
    wind = NoiseWind(300.0, cell=32, angle=0.0)
    tracks = wind.noise(w, h) == 0
    rng = np.random.default_rng(1)
    mask = rng.random((h, w)) < 0.05
    with Simulation(SimConfig(width=w, height=h, gravity=(0.0, 0.0), forces=(wind,))) as sim:
        sim.load_image(unique_colours(mask))
        before = tracks[mask].mean()
        sim.step(200)
        filled = sim.read_image()[..., 3] > 0
        speed = sim.read_speed()[filled]
    assert tracks[filled].mean() > 1.4 * before          # sand collects in the carved tracks (0.25 -> 0.41)
    assert speed[:, 0].mean() > 20                        # and the wind (angle 0: +x) blows it along


def test_noise_wind_from_a_point_blows_outward():
    """In the tracks (n = 0) the field is the wind alone: strength away from the point."""
    from pixelsand_ros.forces import NoiseWind
    wind = NoiseWind(100.0, cell=8, point=(0.5, 0.5))
    field, tracks = wind.field(64, 64), wind.noise(64, 64) == 0
    ys, xs = np.nonzero(tracks)
    away = np.stack([xs + 0.5 - 32.0, ys + 0.5 - 32.0], -1)
    away /= np.linalg.norm(away, axis=-1, keepdims=True)
    np.testing.assert_allclose(field[ys, xs], 100.0 * away, atol=1e-3)
    assert len(xs) > 100


def test_noise_wind_in_a_scene_file(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("forces: [{kind: noise_wind, strength: 100, cell: 8, point: [0.5, 0.5]}]\n")
    wind = load_scene_file(path).config.forces[0]
    assert wind.kind == "noise_wind" and wind.point == (0.5, 0.5) and wind.cell == 8
    path.write_text("forces: [{kind: color_sort, strength: 100, cell: 8}]\n")
    with pytest.raises(SceneError, match="cell does not apply to color_sort"):
        load_scene_file(path)
