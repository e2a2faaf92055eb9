"""No favoured direction: mirrored conditions give mirrored outcomes in
distribution, within what chance allows for the sample size."""

from __future__ import annotations

import numpy as np
import pytest

from pixelsand_ros.forces import NoiseWind
from pixelsand_ros.tools.isotropy import contested_win_share, heap_offsets, lattice_closeness
from pixelsand_ros.model import scan_ring

#: two-sided bound in standard errors (p ≈ 0.0005 for a fair result to fail)
Z = 3.5


@pytest.mark.parametrize("backend,seeds", [("gl", 400), ("numpy", 100)])
def test_a_contested_pixel_goes_to_either_side_half_the_time(backend, seeds):
    share = contested_win_share(seeds, backend)
    assert abs(share.mean - 0.5) <= Z * share.stderr, share


def test_a_poured_heap_is_centred_on_its_column():
    offsets = heap_offsets(8)
    mean, sd = float(np.mean(offsets)), float(np.std(offsets, ddof=1))
    assert abs(mean) <= Z * sd / np.sqrt(len(offsets)), offsets
    assert abs(mean) < 0.5, offsets     # the clockwise-only scan sat 0.9 px right (sd 0.2)


def test_every_scan_order_visits_every_neighbour_once_and_mirrors_another():
    mirror = [(4 - k) % 8 for k in range(8)]      # (dx, dy) -> (-dx, dy) as ring indices
    for order in range(16):
        seen = [scan_ring(j, order) for j in range(8)]
        assert sorted(seen) == list(range(8))
        mirrored = [mirror[k] for k in seen]
        assert any(mirrored == [scan_ring(j, o) for j in range(8)] for o in range(16))


def test_noise_wind_valleys_ignore_the_lattice():
    values = [lattice_closeness(NoiseWind(260.0, cell=40, seed=s).noise(320, 240), 40) for s in range(6)]
    assert 0.6 < np.mean(values) < 1.3, values       # value noise gave 2.3-2.7


def test_tiled_noise_wraps_around_the_canvas():
    n = NoiseWind(100.0, cell=16, seed=3, tile=True).noise(96, 64)
    again = NoiseWind(100.0, cell=16, seed=3, tile=True).noise(96, 64)
    np.testing.assert_array_equal(n, again)
    from pixelsand_ros.forces import gradient_noise
    raw = gradient_noise(96, 64, 16, 3, tile=True)
    # across the seam the noise is as smooth as anywhere: no jump larger than inside the canvas
    inside = np.abs(np.diff(raw, axis=1)).max()
    assert np.abs(raw[:, 0] - raw[:, -1]).max() <= inside * 1.01
    assert np.abs(raw[0] - raw[-1]).max() <= np.abs(np.diff(raw, axis=0)).max() * 1.01
