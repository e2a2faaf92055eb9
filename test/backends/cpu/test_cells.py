"""What the CPU step leaves out (backends/cpu/cells.py): the cells of a settled pile, woken by a
blast; a falling column runs the cells near it, not its rows."""

import numpy as np
import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

from pixelsand_ros.backends.cpu.cells import CHUNK  # noqa: E402
from pixelsand_ros.config import SimConfig  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402
from ...scenes_for_tests import dense_pile  # noqa: E402


def test_rows_of_a_settled_pile_are_left_out_and_woken_by_a_blast():
    case = dense_pile(96, 64)
    with case.build("cpu", "float", sliding=True, resting=True) as sim:
        for _ in range(40):
            sim.step(60)
            if sim.idle:
                break
        assert sim.idle and sim.active_fraction() == 0.0
        settled = sim.read_image()
        sim.explode(48.0, 60.0, 400.0, 6.0)
        sim.step(1)
        assert not sim.idle and 0.0 < sim.active_fraction() < 0.5
        assert np.array_equal(sim.read_image()[:40], settled[:40])    # far from the blast: untouched


def test_a_falling_column_runs_the_cells_near_it_not_its_rows():
    """Skipping is finer than rows: a column 5 % of the width falling through most rows onto a
    settled floor runs about the pixels within reach of unsettled sand (and a cell either side),
    not the rows it crosses, and leaves the floor far from it alone."""
    from pixelsand_ros.tools.bench import falling_stream, unsettled_share
    w, h = 320, 160
    with Simulation(SimConfig(width=w, height=h, backend="cpu", seed=1, sliding=True, resting=True)) as sim:
        sim.load_image(falling_stream(w, h, share=0.05, ground=0.2))
        sim.step(int(h * 0.2) + 40)      # the floor settles a row a step
        floor_far = sim.read_image()[-20:, :80].copy()
        for _ in range(10):
            sim.step(4)
            rows = sim._backend.cells.run.any(axis=1).mean()
            assert rows > 0.6                                                  # it crosses most rows ...
            assert sim.active_fraction() <= 1.5 * unsettled_share(sim) + 2 * CHUNK / w    # ... runs its pixels
        assert np.array_equal(sim.read_image()[-20:, :80], floor_far)


def _cell_bits(words: np.ndarray, cells: int) -> np.ndarray:
    """HxN uint64 bitsets as HxC bool (bit c of word i: cell 64·i + c)."""
    return np.unpackbits(words.view(np.uint8), axis=1, bitorder="little")[:, :cells].astype(bool)


@pytest.mark.parametrize("repose_angle, turned", [(0.0, 0.0), (30.0, 0.0), (40.0, 30.0), (40.0, 60.0)])
def test_a_step_runs_the_cells_within_reach_of_the_busy_ones(repose_angle, turned):
    """The masks' dilation (cells.next_masks): the cells a step is run for are its busy cells spread
    ``across`` cells either side and ``rows`` rows up and down (2 rows; 18 with an angle of repose),
    the edges clipped, as scipy's binary dilation spreads them; under gravity turned off the grid's axes so
    far that the rule reads deeper (40° + 30°: 45 px, settling.reach_along), that far along gravity's major
    axis (rows turned 30° from down, cells across turned 60°), and no farther."""
    import math
    from scipy import ndimage
    from pixelsand_ros.backends.cpu.cells import cells_per_row
    from pixelsand_ros.backends.settling import reach_along
    from pixelsand_ros.tools.bench import falling_stream
    w, h = 200, 96
    tilt = math.radians(turned)
    cfg = SimConfig(width=w, height=h, backend="cpu", seed=1, sliding=True, resting=True, repose_angle=repose_angle,
                    gravity=(-300 * math.sin(tilt), 300 * math.cos(tilt)))
    with Simulation(cfg) as sim:
        sim.load_image(falling_stream(w, h, share=0.05, ground=0.3))
        sim.step(int(h * 0.3) + 60)
        cells = sim._backend.cells
        rows, across = cells.rows, cells.across
        if turned:
            along = reach_along(repose_angle, min(turned, 90 - turned))
            rows, across = (along, across) if turned < 45 else (rows, -(-along // CHUNK))
            assert along > cells.rows
        n = cells_per_row(w)
        for _ in range(3):
            busy = _cell_bits(cells.busy[0], n)
            sim.step(1)
            expected = ndimage.binary_dilation(busy, structure=np.ones((2 * rows + 1, 2 * across + 1), bool))
            assert busy.any() and np.array_equal(_cell_bits(cells.reasons[0], n), expected)
            assert not expected.all()    # (what the step leaves out is left out)
