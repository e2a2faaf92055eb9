"""What a step may leave out (backends/settling.py): the forces a settled region depends on, by
step and by batch, and when a change of them wakes it."""

import numpy as np

from pixelsand_ros.backends.settling import (forces_key, forces_keys, leaves_settled, neutral, reach, reach_along,
                                             settled_under)
from pixelsand_ros.config import SimConfig
from pixelsand_ros.forces import Accelerate, Pin
from pixelsand_ros.model import REPOSE_WINDOW, depth
from pixelsand_ros.timeline import Timeline


def _batch(n=6, **config):
    cfg = SimConfig(width=16, height=12, **config)
    return Timeline(cfg).next_batch(cfg, n)


def test_a_batchs_keys_are_its_steps_keys_with_and_without_forces():
    for batch in (_batch(), _batch(forces=(Accelerate(vector=(5.0, 0.0)), Pin())),
                  _batch(precision="rgba8", gravity=(0.0, 3.0))):
        assert forces_keys(batch) == [forces_key(p) for p in batch]


def test_gravity_counts_by_its_signs_alone_until_another_force_adds_to_it():
    weak, strong = _batch(gravity=(0.0, 1.0)), _batch(gravity=(0.0, 900.0))
    assert forces_key(weak[0]) == forces_key(strong[0])      # a resting particle feels only the sign
    assert forces_key(_batch(gravity=(0.0, -1.0))[0]) != forces_key(weak[0])
    pushed = _batch(gravity=(0.0, 1.0), forces=(Accelerate(vector=(0.0, 1.0)),))
    pushed_more = _batch(gravity=(0.0, 900.0), forces=(Accelerate(vector=(0.0, 1.0)),))
    assert forces_key(pushed[0]) != forces_key(pushed_more[0])   # its values then matter


def test_a_settled_region_stays_settled_under_the_same_forces_or_none():
    key = forces_key(_batch()[0])
    other = forces_key(_batch(borders=("open",))[0])
    assert not leaves_settled(key, None)                     # nothing has settled yet
    assert leaves_settled(key, key) and not leaves_settled(other, key)
    rgba8 = _batch(precision="rgba8", gravity=(0.0, 1.0))    # 8-bit: gravity comes in whole codes, mostly 0
    zero = next(forces_key(p) for p in rgba8 if not np.any(p.gravity))
    assert neutral(zero[0]) and leaves_settled(zero, key)    # a zero increment changes nothing at all
    assert settled_under(zero, key) == (key[0], zero[1])     # and keeps what it was settled under


def test_with_an_angle_of_repose_gravity_off_the_axes_counts_by_its_direction():
    """The angle of repose reads gravity's direction where it is off the grid's axes (materials.leaning):
    a settled heap under gravity turned another way is not settled under this one. Along an axis, and
    without the angle, the signs alone still count."""
    steep, shallow = _batch(gravity=(100.0, 200.0)), _batch(gravity=(100.0, 300.0))
    assert forces_key(steep[0]) == forces_key(shallow[0])
    assert forces_key(steep[0], reposing=True) != forces_key(shallow[0], reposing=True)
    assert forces_keys(steep, reposing=True) == [forces_key(p, reposing=True) for p in steep]
    weak, strong = _batch(gravity=(0.0, 1.0)), _batch(gravity=(0.0, 900.0))
    assert forces_key(weak[0], reposing=True) == forces_key(strong[0], reposing=True)


def test_the_reach_covers_what_the_angle_of_repose_reads_and_reaches_farther_where_gravity_tilts_it_past_45():
    """The untilted thresholds (at most 45°) read no deeper than the reach; the steeper side of a tilted
    one (setting + tilt) may, and the reach along gravity's major axis grows with it."""
    cfg = SimConfig(sliding=True, resting=True, repose_angle=45.0)
    assert reach_along(45.0, 0.0) == reach(cfg) == reach_along(30.0, 15.0)
    assert reach_along(30.0, 30.0) == depth(REPOSE_WINDOW, 60.0) + 1 > reach(cfg)
    assert reach_along(45.0, 45.0) == depth(REPOSE_WINDOW, 89.0) + 1    # (model.TILTED_MAX)
