"""No favoured direction: mirrored conditions give mirrored outcomes in
distribution, within what chance allows for the sample size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pixelsand_ros.forces import NoiseWind
from pixelsand_ros.tools.isotropy import (TURN_BLOCK, contested_win_share, heap_offsets, lattice_closeness,
                                          turned_heap, turned_heaps)
from pixelsand_ros.model import scan_ring

#: two-sided bound in standard errors (p ≈ 0.0005 for a fair result to fail)
Z = 3.5


@pytest.mark.parametrize("backend,seeds", [("gl", 400), ("numpy", 100)])
def test_a_contested_pixel_goes_to_either_side_half_the_time(backend, seeds):
    share = contested_win_share(seeds, backend)
    assert abs(share.mean - 0.5) <= Z * share.stderr, share


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize("quarter_turns", [1, 2, 3])
def test_a_heap_under_turned_gravity_is_the_turned_heap(quarter_turns):
    """Over 8 seeds the heap poured sideways (turned back) differs from the heap poured down by
    what two seeds poured down differ by, within chance; the slopes agree within 2°. (Sliding
    only for vertical moves left a sideways block standing: 17 px against 0.5 px, slope 90°.)"""
    t, = turned_heaps(8, (quarter_turns,))
    chance = Z * math.hypot(t.height_diff.stderr, t.seed_diff.stderr)
    assert t.height_diff.mean <= t.seed_diff.mean + chance, t.row()
    assert abs(t.slope_turned - t.slope_down) <= 2.0, t.row()


def test_sand_under_diagonal_gravity_still_piles():
    """Gravity at 45° (up and right): the block slides into the top-right corner and rests there
    as a pile with nothing hanging: every grain has a grain or a wall to its right and above it."""
    for seed in range(2):
        heap = turned_heap(seed, 1, diagonal=True)
        x0, x1, y0, y1 = TURN_BLOCK
        assert heap.sum() == (x1 - x0) * (y1 - y0)
        right = np.pad(heap, ((0, 0), (0, 1)), constant_values=True)[:, 1:]
        above = np.pad(heap, ((1, 0), (0, 0)), constant_values=True)[:-1]
        assert (right | ~heap).all() and (above | ~heap).all()
        ys, xs = np.nonzero(heap)
        assert xs.min() > heap.shape[1] // 4 and ys.max() < heap.shape[0] * 3 // 4    # in the corner
        assert heap[0, -1] and heap[: heap.shape[0] // 4, -heap.shape[1] // 4:].all()  # packed into it


def test_turned_heaps_agree_across_backends():
    np.testing.assert_array_equal(turned_heap(3, 1, "cpu"), turned_heap(3, 1, "gl"))
    np.testing.assert_array_equal(turned_heap(3, 1, "cpu", diagonal=True), turned_heap(3, 1, "gl", diagonal=True))
