"""Assemble compute shaders from the GLSL files in ``shaders/``.

A program is its pass file behind common.glsl, with #defines for exactly the
features it is built with, so nothing unused is compiled. A pass file that
says ``#include_rule`` gets intent_rule.glsl there.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Mapping

from .resources import shader_path

GLSL_VERSION = "#version 430\n"


@lru_cache(maxsize=None)
def _read(name: str) -> str:
    return shader_path(name).read_text()


def assemble(pass_name: str, defines: Mapping[str, object]) -> str:
    """Source of ``shaders/<pass_name>.glsl`` with common.glsl and ``defines``.

    A define whose value is ``True`` is written without a value; ``False`` or
    ``None`` leaves it out.
    """
    lines = [GLSL_VERSION]
    for key, value in sorted(defines.items()):
        if value is True:
            lines.append(f"#define {key}\n")
        elif value not in (False, None):
            lines.append(f"#define {key} {value}\n")
    lines.append(_read("common.glsl"))
    body = _read(pass_name + ".glsl")
    if "#include_rule" in body:   # the intent rule shared by the intent and resolve passes
        body = body.replace("#include_rule", f"#line 1 2\n{_read('intent_rule.glsl')}\n#line 1 1")
    lines.append(f"#line 1 1\n{body}")
    return "".join(lines)
