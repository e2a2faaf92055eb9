"""The GL passes by name: each pass's image and buffer units in one table.

A shader declares ``layout(binding = B_STATE, ...)``; the assembler turns the
table's entries for that pass into those defines, and the backend binds by
name (``pass_.bind(state=texture)``), so a unit is written in one place.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import moderngl

from .shaders import assemble

#: image units of each pass's shader, in binding order
IMAGES: dict[str, tuple[str, ...]] = {
    "intent": ("color", "state", "intent", "codes_prev"),
    "resolve": ("color", "state", "intent", "state_out", "intent_out"),
    "explode": ("occupancy", "state", "codes_prev"),
    "export_speed": ("state", "out"),
    "shift": ("color", "state", "occupancy", "color_out", "state_out", "occupancy_out"),
    "stamp": ("color", "state", "stamp", "occupancy", "codes_prev"),
    "tiles": ("codes", "codes_last"),
    "delete_map": ("intent", "src"),
}
#: the passes that run the intent rule (and with it the force families): after their own units, one
#: for each layered family in use, ``<name>_layers`` (Family.layered)
RULE_PASSES = ("intent", "resolve")
#: the tile list (tiles.glsl's output), which common.glsl declares in every pass built with TILED
TILE_LIST = 3
#: shader storage buffers of each pass, by binding point
BUFFERS: dict[str, dict[str, int]] = {
    "intent": {"tile_list": TILE_LIST},
    "resolve": {"gone": 0, "busy": 1, "tile_list": TILE_LIST},
    "tiles": {"busy": 1, "recent": 2, "tile_args": TILE_LIST, "held": 4},
    "stamp": {"counter": 0, "tile_list": TILE_LIST},
    "explode": {"tile_list": TILE_LIST},
    "shift": {"tile_list": TILE_LIST},
    "delete_map": {"tile_list": TILE_LIST},
}


def image_units(shader: str, families: Sequence = (), walls: bool = False) -> tuple[str, ...]:
    """A shader's image units in binding order, with the force ``families`` ((family, forces) pairs)
    in use and, with ``walls`` (SimConfig.walls), the wall cells."""
    if shader not in RULE_PASSES:
        return IMAGES.get(shader, ())
    layers = tuple(f"{family.name}_layers" for family, _ in families if family.layered)
    return IMAGES[shader] + layers + (("walls",) if walls else ())


def unit_defines(shader: str, families: Sequence = (), walls: bool = False) -> dict[str, int]:
    """``B_<NAME>`` for each image unit and buffer of a shader."""
    units = {f"B_{name.upper()}": unit for unit, name in enumerate(image_units(shader, families, walls))}
    units.update({f"B_{name.upper()}": point for name, point in BUFFERS.get(shader, {}).items()})
    return units


class Pass:
    """One compute program: its name, the program, and its units by name."""

    def __init__(self, ctx: moderngl.Context, name: str, defines: Mapping[str, object], shader: str | None = None,
                 families: Sequence = ()) -> None:
        self.name = name
        self.shader = shader or name
        walls = bool(defines.get("WALLS"))
        units = unit_defines(self.shader, families, walls)
        self.program = ctx.compute_shader(assemble(self.shader, {**defines, **units}, families))
        self._images = {unit_name: unit for unit, unit_name in enumerate(image_units(self.shader, families, walls))}
        self._buffers = BUFFERS.get(self.shader, {})

    def bind(self, **resources) -> None:
        """Bind textures (as images, read-write) and buffers to the units of those names."""
        for name, resource in resources.items():
            if name in self._buffers:
                resource.bind_to_storage_buffer(self._buffers[name])
            else:
                resource.bind_to_image(self._images[name], read=True, write=True)

    def release(self) -> None:
        self.program.release()
