"""The force phase of the compiled step, the one part that depends on which
forces a configuration has.

:func:`force_phase` lists each band's particles, row by row, and runs every
force on them (a band a thread): the set, multiply and add phases of each
force in turn (the original's order), then the hold phase, into the speed
after the forces (the sweep also reads the speed before them: the move's
integrator does). The forces come as a tuple of packs, the uniform
acceleration's (:class:`Uniform`, gravity) and one per force family in use
(each family's own ``Pack`` record, :meth:`~pixelsand_ros.forces.Family.pack`).
Which family's compiled rules run (``Family.compiled_rules``) is decided by
each pack's type when numba compiles, so this module names no family, and a
configuration with other forces compiles only this phase and the batch
around it (batch.py).

A rule runs over the whole band (:class:`Particles`) in one call: a call
that passes arrays counts their references, so a rule called per particle
would pay for that per particle.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
import numba
from numba import prange
from numba.extending import overload

from ... import link_only
from ...compiled import ALPHA_SHIFT, jit
from ...forces import FAMILIES, PHASES
from .cells import row_spans


class Particles(NamedTuple):
    """A band's particles as the force rules see them: rows y0 to y1, each row's particles at
    ``columns[y, :counts[y]]``, their colours, their speeds (which the rules change: the speed
    after the forces, the speed before them to start with), and whether a force holds each still
    (hold rules set ``held``)."""

    y0: int
    y1: int
    columns: np.ndarray    # HxW int32
    counts: np.ndarray     # H int64
    color: np.ndarray      # HxWx4 uint8
    speed: np.ndarray      # HxWx2 float32 px/s, or int32 speed codes
    held: np.ndarray       # HxW bool
    width: int
    height: int
    salt: int              # the step's salt (model.step_salt), for per-pixel coins
    prec: tuple            # compiled.Floats or compiled.Rgba8: the precision and the step's constants


class Uniform(NamedTuple):
    """The uniform acceleration (gravity): per step, its speed increment (float32 px/s or speed codes)."""

    increment: np.ndarray


@jit(inner=True)
def uniform_add(pack, k, band):
    gx, gy = pack.increment[k, 0], pack.increment[k, 1]
    columns, counts, speed = band.columns, band.counts, band.speed
    for y in range(band.y0, band.y1):
        for j in range(counts[y]):
            x = columns[y, j]
            speed[y, x, 0], speed[y, x, 1] = speed[y, x, 0] + gx, speed[y, x, 1] + gy


#: (phase, pack type) → the compiled rule
RULES: dict[tuple[str, type], Callable] = {("add", Uniform): uniform_add}
for _family in FAMILIES:
    for _phase, _rule in _family.compiled_rules.items():
        RULES[(_phase, _family.Pack)] = _rule


@jit(inner=True, counted=False)
def list_band(r0, r1, src, forced, held, columns, counts, run, spans):
    """Rows [r0, r1): the particles of the cells that run (``run``, cells.py) listed (``columns``,
    ``counts``), their speed before the forces copied into ``forced``, none held. ``spans``:
    scratch."""
    color32, speed = src.color32, src.speed
    w = color32.shape[1]
    for y in range(r0, r1):
        n = 0
        row, here = columns[y], color32[y]
        for j in range(row_spans(run[y], w, spans)):
            for x in range(spans[j, 0], spans[j, 1]):    # listed without a branch (sand lies at random)
                row[n] = x
                n += here[x] >> ALPHA_SHIFT != 0
        for j in range(n):
            x = row[j]
            forced[y, x, 0], forced[y, x, 1] = speed[y, x, 0], speed[y, x, 1]
            if held.shape[0]:
                held[y, x] = False
        counts[y] = n


def force_phase(band_rows, k, src, forced, held, columns, counts, steps, prec, forces, run, spans):
    """The force phase of step k, each band on one of numba's threads: its particles listed, then
    every force on them, their speed after the forces into ``forced`` and whether one holds them
    into ``held`` (where something may hold). ``spans``: a scratch a band. Compiled code only."""
    raise TypeError("force_phase runs only in compiled code")


@overload(force_phase)
def _force_phase(band_rows, k, src, forced, held, columns, counts, steps, prec, forces, run, spans):
    """The phase for these pack types, written out: each pack's rule for each phase, in order, in a
    parallel function that takes each pack as an argument of its own (numba's parallel loops take
    records that are arguments, but neither a tuple of them nor one taken out of it). Without
    packs (no force families: the sweep adds gravity), nothing: no parallel loop to compile."""
    if not forces.types:
        return lambda band_rows, k, src, forced, held, columns, counts, steps, prec, forces, run, spans: None
    packs = ", ".join(f"pack_{i}" for i in range(len(forces.types)))
    calls, env = [], {"prange": prange, "list_band": list_band, "Particles": Particles}
    for phase in PHASES:
        for i, pack_type in enumerate(forces.types):
            rule = RULES.get((phase, pack_type.instance_class))
            if rule is not None:
                env[f"{phase}_{i}"] = rule
                calls.append(f"        {phase}_{i}(pack_{i}, k, band)\n")
    source = (f"def bands(band_rows, k, src, forced, held, columns, counts, steps, prec, run, spans, {packs}):\n"
              "    h, w = src.color32.shape\n"
              "    for b in prange(band_rows.shape[0] - 1):\n"
              "        r0, r1 = band_rows[b], band_rows[b + 1]\n"
              "        list_band(r0, r1, src, forced, held, columns, counts, run, spans[b, 0, 0])\n"
              "        band = Particles(r0, r1, columns, counts, src.color, forced, held, w, h, steps.salt[k], prec)\n"
              + "".join(calls))
    exec(source, env)   # noqa: S102 - made above from the registry, no input in it
    # (not cached on its own: the batch that calls it is)
    bands = numba.njit(nogil=True, error_model="numpy", parallel=True, no_cpython_wrapper=True,
                       **link_only.LOOPS)(env["bands"])
    unpacked = ", ".join(f"forces[{i}]" for i in range(len(forces.types)))
    call = {"bands": bands}
    exec("def impl(band_rows, k, src, forced, held, columns, counts, steps, prec, forces, run, spans):\n"
         f"    bands(band_rows, k, src, forced, held, columns, counts, steps, prec, run, spans, {unpacked})\n",
         call)   # noqa: S102 - as above
    return call["impl"]
