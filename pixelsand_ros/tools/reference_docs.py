"""The generated parts of the reference in ``docs/``: the node's parameter table (docs/ROS.md) and
the force reference (docs/SCENES.md), made from the parameter table and the force registry, so a
new parameter or force documents itself. ``pixelsand docs`` writes them; the tests check them.

A generated part stands between ``<!-- NAME: begin -->`` and ``<!-- NAME: end -->``.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Callable

from ..forces import FAMILIES, limits
from ..ros.parameters import markdown_table
from ..scenes import FORCE_COMMON_KEYS, load_scene

#: the scene-file key types in words (scenes.py's schema)
_TYPE_WORDS = {"number": "number", "int": "integer", "pair": "[x, y]", "list": "list", "bool": "true/false",
               "string": "string"}


def _prose(docstring: str) -> str:
    """A numpy-style docstring's text as Markdown: paragraphs joined, ``code`` as `code`."""
    text = inspect.cleandoc(docstring)
    paragraphs = [" ".join(p.split()) for p in re.split(r"\n\s*\n", text) if p.strip()]
    return "\n\n".join(p.replace("``", "`") for p in paragraphs)


def force_reference() -> str:
    """Every force kind in the order the step runs them: what it does (its docstring) and its keys."""
    parts = [f"Keys every force takes: {', '.join(f'`{k}`' for k in FORCE_COMMON_KEYS if k != 'kind')} "
             "(`name`: unique among the scene's forces, unnamed ones are `force0`, `force1`, … by place, the "
             "node's parameters `forces.NAME.FIELD`; `enabled: false`: built in, so it can be switched on "
             "while running, but it never acts; `region`: a rectangle in fractions of the canvas whose edges "
             "may move at `rate` per second, clamped to the canvas; from `start` for `duration` simulated "
             "seconds: absent, forever; 0, one step). Within a step the forces run phase by phase (set, "
             "multiply, then gravity, add, then hold), each phase in the order listed here."]
    for family in FAMILIES:
        for cls in family.kinds:
            keys = ", ".join(f"`{key}` ({_TYPE_WORDS.get(kind, kind)})" for key, kind in cls.SCENE_KEYS.items())
            parts.append(f"### `{cls.kind}` ({' and '.join(family.phases)}; up to {cls.MAX_COUNT})\n\n"
                         f"{_prose(cls.__doc__)}\n\nKeys: {keys or 'none of its own'}.")
    parts.append(f"How many a scene may have: {limits()}.")
    return "\n\n".join(parts) + "\n"


#: file (relative to the repository) → generated part → what makes it
GENERATED: dict[str, dict[str, Callable[[], str]]] = {
    "docs/ROS.md": {"parameters": lambda: markdown_table(load_scene("default"))},
    "docs/SCENES.md": {"forces": force_reference},
}


def render(text: str, name: str, body: str) -> str:
    """``text`` with its generated part ``name`` replaced by ``body``."""
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    if begin not in text or end not in text:
        raise ValueError(f"no {begin} … {end} in the file")
    head, rest = text.split(begin, 1)
    return f"{head}{begin}\n{body}{end}{rest.split(end, 1)[1]}"


def update(root: Path, check: bool = False) -> list[str]:
    """Bring every generated part under ``root`` up to date (``check``: only say which are not);
    returns the files that were (or would be) changed."""
    stale = []
    for relative, parts in GENERATED.items():
        path = root / relative
        text = path.read_text()
        new = text
        for name, make in parts.items():
            new = render(new, name, make())
        if new != text:
            stale.append(relative)
            if not check:
                path.write_text(new)
    return stale
