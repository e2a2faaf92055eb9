"""Which pixels a step of the compiled CPU backend runs, copies or leaves out.

The canvas is cut into cells of one row by :data:`CHUNK` pixels. A cell can change only near a
particle that is not resting (settling.py has the rule: :func:`~..settling.reach` pixels and
rows around one, or any forces a settled region depends on changing). Each row keeps its cells
as a bitset (``uint64`` words, bit c of word i: cell 64·i + c), so that the masks of a whole
canvas are a few words a row and a step's masks cost next to nothing to make:

run
    cells near an unsettled particle now or in either of the last two steps (the occupancy
    sliding reads is a step old), and, after a step whose uniform force was zero, every cell
    that ran since (whether what rests there is held is known only under a uniform force);
copy
    cells that ran last step and do not now: copied to the other buffer once, so that both
    buffers of the ping-pong pair hold the same settled content;
the rest
    left alone: both buffers already hold it.

A step runs its cells as spans of pixels (:func:`row_spans`), so its cost follows the pixels
near moving sand, not the rows that hold some.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from ...compiled import jit
from ..settling import REACH

#: pixels across a cell; at least the usual reach, so that one cell either side covers it
CHUNK = 4
assert CHUNK >= REACH
ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
#: the most cells either side a busy cell's reasons may cover (a shift within a word and its neighbours)
MAX_ACROSS = 63


class Cells(NamedTuple):
    """The cell masks, each HxN ``uint64`` (N words a row), and what they are made from."""

    run: np.ndarray           # this step runs these cells
    copy: np.ndarray          # this step copies these cells to the other buffer
    busy: np.ndarray          # 2 x HxN: cells with a particle that is not resting, after the step (two
    #                           sides, as the state: the sweep writes the side it steps into)
    reasons: np.ndarray       # 2 x HxN: cells near an unsettled particle one and two steps ago
    ran: np.ndarray           # cells the last step ran
    held_still: np.ndarray    # cells run since the last step with a nonzero uniform force
    valid: np.ndarray         # N: the bits of a row's words that are cells of the canvas
    spread: np.ndarray        # scratch, 3 x 3H x N: the busy cells spread across (rows H on), and the running ORs
    #                           over it of _spread_over_rows (next_masks)
    rows: int                 # the reach (settling.reach): rows up and down a busy cell's reasons cover
    across: int               # and cells either side (at most MAX_ACROSS); a step may reach farther (next_masks)


def words_per_row(width: int) -> int:
    """Words of a row's bitset: one bit a cell."""
    return -(-cells_per_row(width) // 64)


def cells_per_row(width: int) -> int:
    return -(-width // CHUNK)


def make_cells(width: int, height: int, reach: int = REACH) -> Cells:
    """The masks of a width x height canvas for a step whose reach (settling.reach) is ``reach`` px."""
    n = words_per_row(width)
    valid = np.zeros(n, np.uint64)
    for c in range(cells_per_row(width)):
        valid[c // 64] |= np.uint64(1) << np.uint64(c % 64)
    full = np.broadcast_to(valid, (height, n)).copy()
    return Cells(full.copy(), np.zeros_like(full), np.stack([full.copy(), np.zeros_like(full)]),
                 np.stack([full.copy(), full.copy()]), full.copy(), np.zeros_like(full), valid,
                 np.zeros((3, 3 * height, n), np.uint64), reach, -(-reach // CHUNK))


def touch_all(cells: Cells) -> None:
    """After a load, a shift or an import: every cell runs for the next two steps."""
    cells.busy[:] = cells.valid
    cells.reasons[:] = cells.valid


@jit
def mark(busy, x0, y0, x1, y1):
    """Cells holding pixels [x0, x1) × [y0, y1) (clipped to the canvas) become busy (from Python
    too: a stamp)."""
    h, n = busy.shape
    c0, c1 = max(x0, 0) // CHUNK, (x1 - 1) // CHUNK
    for y in range(max(y0, 0), min(y1, h)):
        for c in range(c0, min(c1 + 1, n * 64)):
            busy[y, c >> 6] |= np.uint64(1) << np.uint64(c & 63)


def mark_pixels(busy: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> None:
    """The cells holding pixels (xs, ys) become busy (from Python: scattered pixels an edit changed)."""
    cells = np.asarray(xs, np.int64) // CHUNK
    np.bitwise_or.at(busy, (np.asarray(ys, np.int64), cells >> 6), np.left_shift(np.uint64(1), (cells & 63).astype(np.uint64)))


@jit(inner=True, counted=False)
def _spread_across(busy, spread, offset, across):
    """Each row's busy cells and ``across`` cells either side of them, into ``spread`` from its row ``offset``
    on (the rows before and after stay empty): the dilation's first half (its second, up and down, is
    :func:`_spread_over_rows`; apart, the two cost a few operations a word instead of a few for every
    row of the reach)."""
    h, n = busy.shape
    for y in range(h):
        for i in range(n):
            m = busy[y, i]
            before = busy[y, i - 1] if i > 0 else np.uint64(0)
            after = busy[y, i + 1] if i + 1 < n else np.uint64(0)
            out = m
            for c in range(1, across + 1):
                s, back = np.uint64(c), np.uint64(64 - c)
                out |= (m << s) | (before >> back) | (m >> s) | (after << back)
            spread[y + offset, i] = out


@jit(inner=True, counted=False)
def _spread_over_rows(spread, up, down, first, end, rows):
    """The OR of every window of 2·rows + 1 rows of ``spread``'s rows [first, end) at a few operations a
    word whatever its length (van Herk and Gil-Werman's running maximum): cut into blocks of that many
    rows from ``first``, ``up`` holds each row's OR from its block's first row to it, ``down`` from it to
    its block's last; a window from row a is then down[a] | up[a + 2·rows] (within one block, or across
    two that meet inside it). (The whole planes and where to start, not views of them: a view numba cannot
    tell is contiguous is read through its strides, slower.)"""
    n = spread.shape[1]
    length = 2 * rows + 1
    for p in range(first, end):
        for i in range(n):
            up[p, i] = spread[p, i] | (up[p - 1, i] if (p - first) % length else np.uint64(0))
    for p in range(end - 1, first - 1, -1):
        for i in range(n):
            down[p, i] = spread[p, i] | (down[p + 1, i] if (p + 1 - first) % length and p + 1 < end else np.uint64(0))


@jit(inner=True, counted=False)
def next_masks(cells, side, steady, uniform, skipping, rows, across):
    """The run and copy masks of the next step (see the module's docstring), from the busy cells the
    last step left in ``cells.busy[side]``. ``steady``: the step's forces leave a settled region as
    it is (settling.leaves_settled); ``uniform``: its uniform force is nonzero; ``rows`` and ``across``
    (cells, at most MAX_ACROSS): the step's reach (``cells.rows``,
    ``cells.across``, or farther: settling.reach_along). Returns whether the step runs or copies
    anything at all."""
    run, copy, busy, ran, held, valid = cells.run, cells.copy, cells.busy[side], cells.ran, cells.held_still, \
        cells.valid
    now, before = cells.reasons[0], cells.reasons[1]
    h, n = run.shape
    # the spread rows from row h of the scratch on, the running ORs over the rows a window reaches (one of
    # more than h rows covers them all, as one of h does): canvas row y's window starts at its row h - rows + y
    rows = min(rows, h)
    first = h - rows
    spread, up, down = cells.spread[0], cells.spread[1], cells.spread[2]
    if skipping and steady:
        _spread_across(busy, spread, h, across)
        _spread_over_rows(spread, up, down, first, 2 * h + rows, rows)
    anything = False
    for y in range(h):
        for i in range(n):
            if not skipping:
                run[y, i], copy[y, i] = valid[i], np.uint64(0)
                anything = True
                continue
            reason = valid[i]
            if steady:    # the busy cells spread across, then ``rows`` rows up and down
                reason = (down[first + y, i] | up[first + y + 2 * rows, i]) & valid[i]
            r = reason | now[y, i] | before[y, i] | (held[y, i] if uniform else np.uint64(0))
            held[y, i] = held[y, i] & ~r if uniform else held[y, i] | r
            copy[y, i] = ran[y, i] & ~r
            run[y, i] = r
            ran[y, i] = r
            before[y, i] = now[y, i]
            now[y, i] = reason
            anything = anything or r != 0 or copy[y, i] != 0
    return anything


@jit(inner=True)
def row_spans(mask, width, out):
    """The runs of set cells of one row's ``mask`` as pixel spans [x0, x1) (clipped to the row),
    adjacent cells merged, into ``out`` (K x 2); returns how many."""
    n = 0
    for i in range(mask.shape[0]):
        t = mask[i]
        while t != 0:
            s = trailing_zeros(t)
            rest = ~t & (ALL << np.uint64(s))
            e = 64 if rest == 0 else trailing_zeros(rest)
            x0, x1 = (i * 64 + s) * CHUNK, min((i * 64 + e) * CHUNK, width)
            if n > 0 and out[n - 1, 1] == x0:
                out[n - 1, 1] = x1
            else:
                out[n, 0], out[n, 1] = x0, x1
                n += 1
            t = np.uint64(0) if e == 64 else t & (ALL << np.uint64(e))
    return n


def max_spans(width: int) -> int:
    """The most spans a row can have (every other cell set)."""
    return cells_per_row(width) // 2 + 1
