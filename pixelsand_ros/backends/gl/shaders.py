"""Assemble compute shaders from the GLSL files in ``shaders/``.

A program is its pass file behind common.glsl, with #defines for exactly the
features it is built with, so nothing unused is compiled. A pass file that
says ``#include_rule`` gets intent_rule.glsl there, and intent_rule.glsl's
``#include_forces`` the GLSL of each force family in use
(``shaders/forces/<name>.glsl``), with a call of each family's function for
a phase of the force step (``<name>_<phase>``, forces.base.Family says what
it takes) in the macros ``FORCES_SET``, ``FORCES_MULTIPLY``, ``FORCES_ADD``
and ``FORCES_HOLD``, in the families' order.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Mapping, Sequence

from ... import model
from ...forces import PHASES
from ...materials import depth_table
from ...resources import shader_path

GLSL_VERSION = "#version 430\n"


@lru_cache(maxsize=None)
def _read(name: str) -> str:
    return shader_path(name).read_text()


def assemble(pass_name: str, defines: Mapping[str, object], families: Sequence = ()) -> str:
    """Source of ``shaders/<pass_name>.glsl`` with common.glsl and ``defines``,
    and the force ``families`` ((family, its forces) pairs) in use.

    A define whose value is ``True`` is written without a value; ``False`` or
    ``None`` leaves it out.
    """
    lines = [GLSL_VERSION]
    for key, value in sorted(defines.items()):
        if value is True:
            lines.append(f"#define {key}\n")
        elif value is not False and value is not None:   # 0 is a value (a binding unit)
            lines.append(f"#define {key} {value}\n")
    lines.append(MODEL_CONSTANTS)
    lines.append(_read("common.glsl"))
    body = _read(pass_name + ".glsl")
    if "#include_rule" in body:   # the intent rule shared by the intent and resolve passes
        body = body.replace("#include_rule", f"#line 1 2\n{_rule(families)}\n#line 1 1")
    lines.append(f"#line 1 1\n{body}")
    return "".join(lines)


def _model_constants() -> str:
    """Every number the shaders share with the Python side, from model.py (typed once)."""
    move_index = [model.NONE] * 9
    for i, (dx, dy) in enumerate(model.RING):
        move_index[(dy + 1) * 3 + dx + 1] = i
    consts = {"NONE": f"{model.NONE}u", "LEAVE": f"{model.LEAVE}u", "INTENT_BIAS": f"{model.INTENT_BIAS}u",
              "CODE_MASK": f"{model.CODE_MASK}u", "REST_BIT": f"{model.REST_BIT}u",
              "SCAN_BACKWARDS": f"{model.SCAN_BACKWARDS}u", "SPEED_CODE_MAX": model.SPEED_CODE_MAX,
              "SLIDE_TURN": model.SLIDE_TURN,
              "MOVE_CODES_PER_PX": model.MOVE_CODES_PER_PX, "CODE_OFFSET": model.CODE_OFFSET,
              "COIN_X": f"{model.COIN_X:#x}u", "COIN_Y": f"{model.COIN_Y:#x}u", "COIN_MIX": f"{model.COIN_MIX:#x}u",
              **{f"COIN_SHIFT_{i}": f"{s}u" for i, s in enumerate(model.COIN_SHIFTS)},
              **{kind.upper(): code for kind, code in model.BORDER_CODES.items()}}
    lines = [f"const {'uint' if str(v).endswith('u') else 'int'} {k} = {v};" for k, v in consts.items()]
    lines.append("const ivec2 RING[8] = ivec2[8](" + ", ".join(f"ivec2({dx}, {dy})" for dx, dy in model.RING) + ");")
    lines.append("// ring index of a unit move (dx, dy), at (dy + 1) * 3 + (dx + 1)")
    lines.append("const uint MOVE_INDEX[9] = uint[9](" + ", ".join(f"{k}u" for k in move_index) + ");")
    return "// from pixelsand_ros/model.py\n" + "\n".join(lines) + "\n"


MODEL_CONSTANTS = _model_constants()


def repose_defines(angle: float, materials: tuple = ()) -> dict[str, object]:
    """The defines of the angle of repose (SimConfig.repose_angle; 0: none): the depths of each
    material (materials.depth_table) as a GLSL array, row after row."""
    table = depth_table(angle, materials)
    if not table.size:
        return {}
    return {"REPOSE": True, "REPOSE_COUNT": table.shape[1], "REPOSE_MATERIALS": table.shape[0],
            "REPOSE_DEPTHS": f"int[{table.size}](" + ", ".join(str(d) for d in table.ravel()) + ")"}


def _call(family, phase: str) -> str:
    """The statement in next_intent (p, c, v, held in scope) that runs a family's phase."""
    function = f"{family.name}_{phase}"
    return f"held = held || {function}(p, c);" if phase == "hold" else f"v = {function}(p, c, v);"


def _rule(families: Sequence) -> str:
    """intent_rule.glsl with the force families' GLSL and phase calls in it."""
    hooks = "".join(f"#define FORCES_{phase.upper()} "
                    + " ".join(_call(family, phase) for family, _ in families if phase in family.phases) + "\n"
                    for phase in PHASES)
    snippets = "".join(f"#line 1 {3 + i}\n{_read(f'forces/{family.name}.glsl')}\n"
                       for i, (family, _) in enumerate(families))   # source string 3 + i: the i-th family
    before, after = _read("intent_rule.glsl").split("#include_forces\n", 1)
    return f"{before}{hooks}{snippets}#line {before.count(chr(10)) + 2} 2\n{after}"
