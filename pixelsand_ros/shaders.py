"""Assemble compute shaders from the GLSL files in ``shaders/``.

A program is its pass file behind common.glsl, with #defines for exactly the
features it is built with, so nothing unused is compiled.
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
    lines.append(f"#line 1 1\n{_read(pass_name + '.glsl')}")
    return "".join(lines)
