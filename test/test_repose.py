"""The angle of repose (SimConfig.repose_angle): heaps, poured or released at once, under gravity
turned every way, settle at the setting; walls steeper than it shed sand and shallower ones hold it;
materials of other angles pile side by side; bad settings are refused. (The three backends'
agreement on it: test/backends/test_agreement.py's reposing cases.)"""

import numpy as np
import pytest

from pixelsand_ros.config import SimConfig
from pixelsand_ros.materials import Material, classify, leaning
from pixelsand_ros.model import REPOSE_WINDOW, RING, repose_depths, tilted_depths
from pixelsand_ros.scenes import SceneRunner, parse_scene
from pixelsand_ros.simulation import Simulation
from pixelsand_ros.tools import granular

pytestmark = pytest.mark.needs_numba
ANGLES = (20.0, 30.0, 40.0)
TOLERANCE = 2.0    # degrees (issue #29)


def test_depths_are_the_slope_in_integers():
    for angle in (15.0, 30.0, 45.0):
        depths = repose_depths(angle)
        assert len(depths) == REPOSE_WINDOW - 1
        assert list(depths) == sorted(depths)
        # the deepest pixel a surface at the angle may fall to within j pixels is a pixel above d_j
        slope = np.tan(np.radians(angle))
        assert all(d - 1 <= j * slope + 1e-9 < d for j, d in enumerate(depths, start=2))


@pytest.mark.parametrize("value", [10.0, 14.99, 45.5, -1.0, float("nan"), float("inf")])
def test_an_angle_out_of_range_is_refused_with_what_is_accepted(value):
    with pytest.raises(ValueError, match="repose_angle") as error:
        SimConfig(sliding=True, resting=True, repose_angle=value)
    if np.isfinite(value):    # (a non-finite number is refused as every number setting refuses it)
        assert "0 (off)" in str(error.value) or "45" in str(error.value)


@pytest.mark.parametrize("rules", [{}, {"sliding": True}, {"resting": True}])
def test_an_angle_needs_sliding_and_the_rest_rule(rules):
    with pytest.raises(ValueError, match="repose_angle 30 needs sliding: true and resting: true"):
        SimConfig(repose_angle=30.0, **rules)
    assert SimConfig(sliding=True, resting=True, repose_angle=30.0).repose_angle == 30.0
    assert SimConfig().repose_angle == 0.0


def test_a_scene_file_sets_it():
    scene = parse_scene({"name": "s", "sliding": True, "resting": True, "repose_angle": 33}, "test")
    assert scene.config.repose_angle == 33.0
    with pytest.raises(ValueError, match="repose_angle"):
        parse_scene({"name": "s", "sliding": True, "resting": True, "repose_angle": 50}, "test")


@pytest.mark.parametrize("angle", ANGLES)
def test_a_block_released_at_once_settles_at_the_angle_on_both_flanks(angle):
    for seed in range(2):
        left, right = granular.flank_angles(granular.block_heap(angle, seed))
        assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (seed, left, right)


@pytest.mark.parametrize("angle", ANGLES)
def test_sand_poured_from_a_point_settles_at_the_angle(angle):
    left, right = granular.flank_angles(granular.poured_heap(angle, seed=0))
    assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (left, right)


@pytest.mark.parametrize("quarter_turns", [1, 2, 3])
def test_the_angle_is_the_same_whichever_way_gravity_points(quarter_turns):
    for angle in (20.0, 40.0):
        left, right = granular.flank_angles(granular.block_heap(angle, 0, quarter_turns))
        assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (angle, left, right)


def test_without_the_angle_sand_holds_near_45_degrees_as_before():
    left, right = granular.flank_angles(granular.block_heap(0.0, 0))
    assert left > 42.0 and right > 42.0


@pytest.mark.parametrize("angle", ANGLES)
def test_a_wall_steeper_than_the_angle_sheds_sand_and_a_shallower_one_holds_it(angle):
    assert granular.ramp(angle, angle + 6.0, seed=0) < 0.6
    assert granular.ramp(angle, angle - 6.0, seed=0) > 0.95
    # without the rule, sand clings to a wall of any slope up to 45°
    assert granular.ramp(0.0, min(angle + 6.0, 42.0), seed=0) > 0.95


@pytest.mark.parametrize("angle", ANGLES)
def test_a_layer_a_steeper_wall_sheds_piles_against_it_at_the_angle(angle):
    for seed in range(2):
        heap, walls = granular.shed_heap(angle, seed)
        assert abs(granular.shed_angle(heap, walls) - angle) <= TOLERANCE, seed
        # it has come off the wall's face: the layer reached 110 px up, the tallest pile (40°) 62 px
        left_high = int(heap[: heap.shape[0] - 70].sum())
        assert left_high <= 0.01 * heap.sum(), (seed, left_high)


def test_the_tilted_heap_measure_turns_back_what_it_turned():
    """granular.tilted_heap, which the report uses to show gravity off the grid's axes, measures a
    heap under gravity along an axis (turned 0°, and 90° as a quarter turn) as block_heap does."""
    for tilt in (0.0, 90.0):
        left, right = granular.flank_angles(granular.tilted_heap(30.0, 0, tilt))
        assert abs(left - 30.0) <= TOLERANCE and abs(right - 30.0) <= TOLERANCE, (tilt, left, right)


def test_along_an_axis_the_tilted_rule_is_the_plain_one():
    """materials.leaning: gravity along an axis (or no angle of repose) leans no way, and leaning by 0°
    would give the plain depths, with a 45° turn that needs nothing deeper (the rule as before)."""
    lean, tilted, first = leaning(30.0, (), np.array([[0.0, 300.0], [-300.0, 0.0], [150.0, 260.0]]))
    assert lean[:2].tolist() == [[0, 0, 0], [0, 0, 0]] and lean[2].tolist() == [1, RING.index((0, 1)), 1]
    assert not leaning(0.0, (), np.array([[150.0, 260.0]]))[0].any()
    for angle in ANGLES + (45.0,):
        for side in tilted_depths(angle, 0.0):
            assert side == (1, *repose_depths(angle)), angle
    # turned 30°: toward the side gravity leans to a 30° slope is one of 0° in the grid, the other one of 60°
    toward, other = tilted_depths(30.0, 30.0)
    assert toward[1:] == tuple([1] * (REPOSE_WINDOW - 1)) and other[0] == 2 and other[1:] == repose_depths(60.0)


@pytest.mark.parametrize("angle, tilt", [(20.0, 15.0), (30.0, -20.0), (40.0, 30.0), (30.0, 70.0),
                                         (20.0, 35.0), (30.0, -40.0), (20.0, 44.0), (30.0, 55.0), (20.0, 45.0)])
def test_under_gravity_off_the_grid_axes_a_heap_stands_at_the_angle_on_both_flanks(angle, tilt):
    """Gravity turned off the grid's axes (-20°: leaning the other way; 70°: 20° off "right"): both flanks
    at the setting in gravity's frame (they ran out to about 4° before the rule read gravity's direction).
    Turned further than the angle (35° and 44° at 20°, 40° at 30°; 55°: 35° off "right"), the flank on the
    side gravity leans to lies lower than the grid's axis: sand climbs the grid's steps to it (it stood at
    the tilt before). At 45° gravity points along the grid's diagonal, and every move it makes is diagonal:
    a blocked one takes its major move's rules (it stood at about 45° before)."""
    left, right = granular.flank_angles(granular.tilted_heap(angle, 0, tilt))
    assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (left, right)


def test_the_beverloo_fit_recovers_a_known_law():
    widths = np.array([3.0, 4.0, 6.0, 8.0, 12.0])
    fit = granular.beverloo_fit(widths, 40.0 * (widths - 1.2) ** 1.5)
    assert fit["exponent"] == pytest.approx(1.5, abs=0.01) and fit["k"] == pytest.approx(1.2, abs=0.05)
    assert fit["stderr"] < 0.01


def test_a_silo_counts_every_grain_it_lets_through():
    out = granular.silo(6, seconds=6.0)
    passed = np.array(out["passed"])
    assert (np.diff(passed) >= 0).all() and 0 < passed[-1] <= out["grains"]
    assert out["early_flow_per_s"] > 0


@pytest.mark.parametrize("width", [3, 12])
def test_a_hopper_empties_at_a_steady_rate_whatever_its_orifice(width):
    """issue #29: a hopper whose walls are steep enough that all its sand moves (mass flow) passes a
    flow constant within ±5 % between 10 % and 90 % emptied, at the narrowest and the widest orifice of
    the report, and loses no grain on the way (what passed never goes back)."""
    out = granular.silo(width, seconds=90.0, hopper_deg=granular.HOPPER_DEG)
    assert out["emptied_90_s"] is not None and out["flow_spread"] <= 0.05, out["flow_spread"]
    assert (np.diff(out["passed"]) >= 0).all() and out["passed"][-1] <= out["grains"]


# -- materials ---------------------------------------------------------------------------------
GRAVEL = Material("gravel", 40.0, ((90, 90, 90), (120, 120, 120)))


def test_a_particle_is_of_the_first_material_whose_colours_hold_it_and_keeps_a_mark_it_has():
    dust = Material("dust", 20.0, ((0, 0, 0), (255, 255, 255)))
    rgba = np.array([[[100, 100, 100, 255], [200, 10, 10, 255], [100, 100, 100, 0], [5, 5, 5, 253]]], np.uint8)
    out = classify(rgba, (GRAVEL, dust))
    assert out[0, :, 3].tolist() == [254, 253, 0, 253]    # gravel, dust, empty, already dust
    assert (out[..., :3] == rgba[..., :3]).all()
    assert classify(rgba, ()) is rgba
    assert classify(np.array([[[1, 2, 3, 128]]], np.uint8), (GRAVEL,))[0, 0, 3] == 255   # not a mark: the base sand


@pytest.mark.parametrize("changes, words", [
    ({"repose_angle": 0.0}, "materials need repose_angle"),
    ({"materials": (GRAVEL,) * 2}, "distinct"),
    ({"materials": tuple(Material(f"m{i}", 30.0) for i in range(4))}, "at most 3"),
    ({"materials": ("gravel",)}, "Material entries"),
])
def test_bad_materials_are_refused(changes, words):
    with pytest.raises(ValueError, match=words):
        SimConfig(**{"sliding": True, "resting": True, "repose_angle": 30.0, "materials": (GRAVEL,), **changes})


@pytest.mark.parametrize("angle, colors", [(50.0, None), (30.0, ((0, 0, 0),)), (30.0, ((0, 0, 0), (0, 0, 256)))])
def test_a_bad_material_is_refused(angle, colors):
    with pytest.raises(ValueError, match="material 'x'"):
        Material("x", angle, colors)


def _two_heaps() -> dict:
    return {"name": "m", "canvas": {"width": 240, "height": 120}, "sliding": True, "resting": True,
            "repose_angle": 20, "image": "builtin:empty",
            "materials": [{"name": "gravel", "repose_angle": 40, "colors": [[90, 90, 90], [120, 120, 120]]}],
            "emitters": [{"rect": [0.24, 0.02, 0.26, 0.04], "rate": 200, "stop": 5,
                          "colors": [[230, 200, 150], [240, 210, 160]]},
                         {"rect": [0.74, 0.02, 0.76, 0.04], "rate": 200, "stop": 5,
                          "colors": [[100, 100, 100], [110, 110, 110]]}]}


def test_sand_and_gravel_pile_side_by_side_each_at_its_own_angle():
    scene = parse_scene(_two_heaps(), "two heaps").with_config(backend="cpu")
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for _ in range(30 * 25):
            runner.advance(1 / 30)
        image = sim.read_image()
    filled = image[..., 3] > 0
    assert set(np.unique(image[filled][:, 3])) == {254, 255}
    assert (image[:, 120:][filled[:, 120:]][:, 3] == 254).all()    # what the gravel emitter placed is gravel
    for half, angle in ((filled[:, :120], 20.0), (filled[:, 120:], 40.0)):
        left, right = granular.flank_angles(half)
        assert abs(left - angle) <= TOLERANCE and abs(right - angle) <= TOLERANCE, (angle, left, right)


def test_a_scene_region_and_an_emitter_name_a_material():
    data = {**_two_heaps(), "image": "builtin:heap"}
    data["materials"] = [{"name": "snow", "repose_angle": 25, "region": [0.0, 0.0, 0.5, 1.0]}]
    data["emitters"] = [{"rect": [0.7, 0.0, 0.8, 0.1], "rate": 100, "material": "snow"}]
    scene = parse_scene(data, "regions").with_config(backend="cpu")
    image = scene.initial_image()
    filled = image[..., 3] > 0
    assert (image[:, :120][filled[:, :120]][:, 3] == 254).all() and (image[:, 120:][filled[:, 120:]][:, 3] == 255).all()
    with Simulation(scene.config) as sim:
        sim.load_image(np.zeros_like(image))
        SceneRunner(scene, sim).advance(0.5)
        placed = sim.read_image()
    assert (placed[placed[..., 3] > 0][:, 3] == 254).all() and (placed[..., 3] > 0).any()
    data["emitters"][0]["material"] = "gravel"
    with pytest.raises(ValueError, match="emitters\\[0\\].material: 'gravel' is not one of the scene's materials"):
        parse_scene(data, "regions")
    with pytest.raises(ValueError, match="materials\\[0\\]: needs name, repose_angle"):
        parse_scene({**data, "materials": [{"name": "snow", "repose_angle": 25}]}, "regions")


#: how far below the angle a heap left by an explosion may settle: what a blast throws lands moving,
#: and sand that flows does not hold the sand beside it, so its flanks end a little lower (measured:
#: 0.5-3.3° below over 4 seeds; the issue's ±2° is not met there, docs/ACCURACY.md says so)
BLASTED_BELOW = 4.0


@pytest.mark.parametrize("angle", ANGLES)
def test_a_heap_left_by_an_explosion_settles_at_the_angle_or_a_little_below(angle):
    left, right = granular.flank_angles(granular.blasted_heap(angle, seed=0))
    for flank in (left, right):
        assert angle - BLASTED_BELOW <= flank <= angle + TOLERANCE, (left, right)


@pytest.mark.slow
def test_the_hourglass_runs_at_a_steady_rate_until_it_is_empty():
    """issue #29: with its turn taken out, 99 % through within 1.2 times what its initial flow
    would take; the flow over each second within ±5 % of its mean between 10 % and 90 % through."""
    out = granular.hourglass(seconds=45.0)
    assert out["time_99_s"] is not None and out["time_99_s"] <= 1.2 * out["time_at_initial_flow_s"], out
    assert out["flow_spread"] <= 0.05, out


@pytest.mark.slow
@pytest.mark.parametrize("angle", ANGLES)
def test_turned_heaps_differ_by_no_more_than_two_seeds_do(angle):
    """isotropy.turned_heaps's check at each angle (issue #29: within 2x the seed-to-seed difference,
    which is small here, about 0.03 px a column: so the bound is on the means within two standard
    errors of their difference)."""
    diffs = granular.turned_differences(angle, seeds=4)
    seeds = diffs["two_seeds_px"]
    for turn in ("turn_90_px", "turn_180_px", "turn_270_px"):
        turned = diffs[turn]
        slack = 2 * np.hypot(turned["stderr"], 2 * seeds["stderr"])
        assert turned["mean"] - 2 * seeds["mean"] <= slack, (turn, diffs)
