"""SimConfig (config.py): each field declared once with its Setting, which validates it, documents
it and derives the step's constants."""

import math

import numpy as np
import pytest

from pixelsand_ros.config import SimConfig, settings
from pixelsand_ros.model import SPEED_CODE_MAX, step_constants


def test_every_setting_is_documented_in_the_docstring_with_what_it_accepts():
    doc = SimConfig.__doc__
    for name, spec in settings().items():
        assert f"    {name} : {spec.type}\n" in doc, name
    assert "    forces : tuple\n" in doc
    assert "Accepts [1, 16384] px." in doc and "Live: Simulation.configure changes it." in doc


def test_a_setting_normalises_what_it_takes():
    cfg = SimConfig(gravity=[0, 5], borders="open", max_speed=100)
    assert cfg.gravity == (0.0, 5.0) and cfg.borders == ("open",) * 4 and isinstance(cfg.max_speed, float)


@pytest.mark.parametrize("max_speed", [1.0, 240.0, 500.0, 99_999.0])
def test_the_step_constants_are_the_float32_every_backend_used_to_derive(max_speed):
    c = SimConfig(max_speed=max_speed).step_constants
    ms = np.float32(max_speed)
    assert c is step_constants(max_speed)                       # worked out once
    assert c.dt == np.float32(1.0 / max_speed) and c.half_dt == np.float32(c.dt * np.float32(0.5))
    assert c.max2 == ms * ms and c.clamp_target == np.float32(max_speed * (1 - 1e-6)) < ms
    assert c.code_scale == np.float32(SPEED_CODE_MAX / max_speed) and c.push_cap == np.float32(2) * ms
    rest = ms / np.float32(SPEED_CODE_MAX)
    assert c.rest2 == rest * rest
    assert all(isinstance(getattr(c, f), np.float32) for f in c.__dataclass_fields__)


def test_a_configuration_is_refused_whole_with_the_field_named():
    with pytest.raises(ValueError, match="max_speed"):
        SimConfig(max_speed=math.inf)
    with pytest.raises(ValueError, match="width must be in \\[1, 16384\\]"):
        SimConfig(width=16385)
