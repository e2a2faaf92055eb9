"""A batch of steps in one compiled call: what makes a step's fixed cost small.

For each step of the batch :func:`run_batch` applies its explosions, makes the cell masks
(cells.py), runs the force phase (forcing.py) and then the sweep (sweep.py) of every band of
rows on numba's threads (:func:`sweep_bands`: the end of a parallel loop is the barrier between
the phases; a canvas of one band is swept in the calling thread), and balances the bands for the
next step. A call unpacks its records once, so the hand-off to compiled code, which costs as much
as a small canvas's step, is paid once a batch; and the threads are handed work once a phase, a
few microseconds. (numba's parallel loops take no tuple, not even one made by swapping two
records: the loop over steps is a plain function, and each parallel phase one of its own.)
The batch calls the parallel sweep, and that the sweep, through their addresses (kernels.py): the sweep
is compiled once for a precision (and for the rules with an angle of repose, sweep.ReposingRules, if a
configuration has one), the parallel loop, which gets the sweep's arguments packed, once for all, and
the batch of each set of forces without their code.

The state is a ping-pong pair (``buffers``): a step reads ``buffers[side]`` and writes the
other; a step that can change nothing (every cell settled, in both buffers) is left out and
does not turn the pair over. The call returns the side the state ends on.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from ...compiled import jit
from .cells import mark, next_masks
from .forcing import force_phase
from .kernels import Packed, call_at, call_packed, pack
from .sweep import Blasts, explode

#: the rows of run_batch's kernels
BANDS, SWEEP = 0, 1


class Batch(NamedTuple):
    """What a batch's steps take besides their inputs (sweep.Steps) and forces."""

    explosions: Blasts        # before the step each names
    steady: np.ndarray        # N bool: the step's forces leave a settled region as it is (settling.py)
    uniform: np.ndarray       # N bool: the step's uniform force is nonzero
    reach: np.ndarray         # Nx2 int64: the rows and cells across busy cells' reasons cover (cells.next_masks)
    skipping: bool            # leave out what cannot change (SimConfig.skip_idle)


@jit(inner=True)
def balance(band_rows, cost):
    """Band edges for the next step, so that each band has about the same work (``cost`` a row,
    and a little for every row)."""
    bands, h = band_rows.shape[0] - 1, cost.shape[0]
    if bands == 1:
        return
    total = np.float64(0)
    for y in range(h):
        total += cost[y] + 1
    done, b = np.float64(0), 1
    for y in range(h):
        done += cost[y] + 1
        while b < bands and done >= total * b / bands:
            band_rows[b] = min(max(y + 1, b), h - (bands - b))
            b += 1


@jit(addressed=True, parallel=True)
def sweep_bands(sweep, band_rows, k, packed):
    """Step k's sweep (``sweep``: sweep.sweep_band's entry, kernels.py) of every band on numba's
    threads (of one band in this thread: a small canvas's step costs a fifth less without the
    hand-off), with its arguments ``packed`` (kernels.pack); the particles that left. Compiled once
    for every configuration: it only hands the arguments on."""
    address, key = packed
    if band_rows.shape[0] == 2:
        return call_packed(sweep, band_rows[0], band_rows[1], np.int64(0), k, address, key)
    gone = 0
    for b in prange(band_rows.shape[0] - 1):
        # (b is int64 where numba types this loop but uint64 in the parallel loop made of it)
        gone += call_packed(sweep, band_rows[b], band_rows[b + 1], np.int64(b), k, address, key)
    return gone


def kernel_types(sweep, src, dst, forced, held, maps, rings, band_rows, steps, prec, rules, cells) -> tuple:
    """The numba types run_batch calls sweep_bands with, and those sweep_bands calls the sweep with,
    for these arguments of theirs."""
    row, index = numba.typeof(band_rows[0]), numba.types.int64
    packed = numba.types.Tuple(tuple(numba.typeof(a) for a in (src, dst, forced, held, maps, rings, steps, prec,
                                                                rules, cells, cells.busy[0])))
    return (numba.typeof(sweep), numba.typeof(band_rows), index, numba.types.UniTuple(index, 2)), \
        (row, row, index, index, Packed(packed))


@jit
def run_batch(kernels, src, dst, forced, held, columns, counts, maps, rings, band_rows, steps, prec, rules, forces,
              cells, batch):
    """Run the batch's steps from ``src`` (the other buffer of the pair: ``dst``); returns (the side
    it ends on: 1 if on ``dst``, the steps that ran, the particles that left through open sides).
    ``kernels``: the entries (kernels.py) of sweep_bands and the sweep, rows BANDS and SWEEP, so that
    the batch of each set of forces is compiled without them."""
    ran, gone = 0, 0
    e, side = np.int64(0), np.int64(0)    # (not literal 0s: what they are passed to is compiled once)
    for k in range(steps.scan.shape[0]):
        blasts = batch.explosions
        while e < blasts.step.shape[0] and blasts.step[e] == k:
            explode(src.color, src.speed, src.rest, blasts, e, prec)
            box = blasts.box[e]
            mark(cells.busy[side], box[0], box[1], box[2], box[3])    # it wakes what it pushes
            e += 1
        if not next_masks(cells, side, batch.steady[k], batch.uniform[k], batch.skipping, batch.reach[k, 0],
                          batch.reach[k, 1]):
            continue
        # every band's forces before any band's sweep reads them (no force families: nothing, the sweep adds gravity)
        force_phase(band_rows, k, src, forced, held, columns, counts, steps, prec, forces, cells.run, rings.spans)
        gone += call_at(kernels[BANDS], kernels[SWEEP], band_rows, k,
                        pack(src, dst, forced, held, maps, rings, steps, prec, rules, cells, cells.busy[1 - side]))
        ran += 1
        side = 1 - side
        src, dst = dst, src
        balance(band_rows, maps.cost)
    return side, ran, gone
