"""The GL backend (backends/gl/): its shaders hold only the force families a configuration uses,
each layered family its own image unit, and what it says it holds in GL memory adds up, debug
views included."""

import numpy as np
import pytest

from pixelsand_ros.backends.gl.passes import image_units
from pixelsand_ros.backends.gl.shaders import assemble
from pixelsand_ros.config import SimConfig
from pixelsand_ros.forces import Accelerate, NoiseWind, active_families
from pixelsand_ros.forces.vortex import Vortex
from pixelsand_ros.simulation import Simulation


def _rule_source(forces) -> str:
    families = active_families(forces)
    defines = {"LOCAL_X": 16, "LOCAL_Y": 8}
    for family, members in families:
        defines.update(family.defines(members))
    return assemble("intent", defines, families)


def test_the_intent_rule_calls_each_family_in_use_and_holds_no_other():
    plain = _rule_source(())
    assert "accelerate_add" not in plain and "vortex_add" not in plain and "FORCES_ADD \n" in plain
    both = _rule_source((Vortex(100.0), Accelerate(vector=(1.0, 0.0))))
    add_line = next(line for line in both.splitlines() if line.startswith("#define FORCES_ADD"))
    # the families' order (Family.order), not the configuration's
    assert add_line == "#define FORCES_ADD v = accelerate_add(p, c, v); v = vortex_add(p, c, v);"
    assert "SVEC2 vortex_add(" in both and "pin_hold" not in both


def test_a_layered_family_gets_an_image_unit_of_its_own_in_the_rule_passes_only():
    families = active_families((NoiseWind(50.0),))
    assert image_units("intent", families)[-1] == "field_layers"
    assert image_units("resolve", families)[-1] == "field_layers"
    assert "field_layers" not in image_units("explode", families)
    assert "field_layers" not in image_units("intent", active_families((Vortex(1.0),)))


@pytest.mark.needs_gl
def test_memory_bytes_counts_every_texture_debug_views_included(closing):
    w, h = 40, 30
    sim = closing(Simulation(SimConfig(width=w, height=h, backend="gl", forces=(NoiseWind(50.0),))))
    base = sim.memory_bytes()
    # colour, two states (float: 16 B), two intent maps, the field layer (16 B)
    assert base >= w * h * (4 + 2 * 16 + 2 + 16)
    sim.read_delete()                     # the delete-map view's texture: 1 B a pixel
    sim.read_speed_color()
    buffer = bytearray(w * h * 4)
    sim.read_into("speed_color", buffer)  # the export pass's texture: 4 B a pixel
    assert sim.memory_bytes() == base + w * h * (1 + 4)
    assert np.frombuffer(buffer, np.uint8).reshape(h, w, 4)[..., 3].all()
