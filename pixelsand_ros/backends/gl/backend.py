"""The OpenGL backend: the step as compute-shader passes over image textures.

A step is ``resolve`` (gather-move, delete and speed fix-up in one pass)
after the ``intent`` phases (forces, move accumulation, intents). Within a
batch of steps the intent phases of step k+1 are folded into step k's
resolve (the ``resolve_fused`` program), so a batch of n steps costs n + 1
passes: one intent pass, n − 1 fused resolves, one plain resolve that leaves
a finished state for reading. An explosion breaks the fusion for the step it
acts in. State and intent codes each ping-pong between two textures; colour
is one texture updated in place (resolve.glsl says why that is safe), which
saves 4 B/px against double-buffered colour. The intent codes carry the
occupancy (0: empty) between passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Iterator

import moderngl
import numpy as np

from ...config import SimConfig
from ...forces import active_families
from ...materials import leaning
from ...model import CODE_MASK, CODE_OFFSET, INTENT_BIAS, MOVE_CODES_PER_PX, NONE, REST_BIT, codes_to_speed, speed_to_codes
from ..interface import Box, Explosion, State, StepBatch, StepParams, window
from ..settling import REACH, forces_keys, leaves_settled, neutral, reach, settled_under, step_reach
from .context import create_context
from .passes import Pass
from .shaders import repose_defines

LOCAL_SIZE = (16, 8)
MAX_EXPLOSIONS = 16          # per dispatch of the explosion pass

_shared_ctx: moderngl.Context | None = None
_UNSET = object()


def shared_context() -> moderngl.Context:
    """One EGL context per process, created on first use (≈0.3 s here)."""
    global _shared_ctx
    if _shared_ctx is None:
        _shared_ctx = create_context()
    return _shared_ctx


def release_shared_context() -> None:
    """Give the shared context back (a later shared_context() makes a new one)."""
    global _shared_ctx
    if _shared_ctx is not None:
        _shared_ctx.release()
        _shared_ctx = None


def max_texture_size() -> int:
    return int(shared_context().info["GL_MAX_TEXTURE_SIZE"])


@lru_cache(maxsize=64)    # (bounded: an IMU turns gravity a little every frame)
def _leaning_uniforms(repose_angle: float, materials: tuple, gravity: tuple) -> tuple[tuple, ...]:
    """The angle of repose's uniforms (u_lean, u_tilted, u_first) for a step's gravity increment off the
    grid's axes: materials.leaning, flattened."""
    return tuple(tuple(row[0].ravel().tolist()) for row in leaning(repose_angle, materials, np.array([gravity])))


@dataclass
class StepState:
    """Where the state is between passes, and what the next step must redo.
    Every transition is a method here."""

    state: int = 0              # state{state}: the current state (final, or post-intent when fused)
    intent: int = 0             # intent{intent}: the current intent codes
    needs_intent: bool = True   # the next step starts with an intent pass
    fresh: bool = True          # just loaded or edited: no previous step's codes (sliding, rest flags)
    last_scan: int = 0          # the last resolve's scan order (the delete-map view re-runs its scan)

    def restart(self) -> None:
        """After a load or a whole-canvas edit."""
        self.needs_intent, self.fresh = True, True

    def stamped(self) -> None:
        """Particles were placed: their intents are due, the rest keeps its codes."""
        self.needs_intent = True

    def intent_ran(self) -> None:
        self.fresh = False

    def resolved(self, fused: bool, scan_order: int) -> None:
        """A resolve pass wrote the other textures; fused, it ran the next step's intents too."""
        self.swap()
        self.needs_intent = not fused
        self.last_scan = scan_order

    def swap(self) -> None:
        self.state ^= 1
        self.intent ^= 1


@dataclass
class TileState:
    """Tile skipping between steps."""

    marked: bool = True           # tiles were marked busy since the last listing
    last_forces: tuple | None = None   # what the last pass applied (a settled tile's fixed point depends on it)
    generation: int = 1           # stamp of busy tiles; see resolve.glsl


class GLBackend:
    """State in GL textures; :meth:`run` dispatches the passes of a batch of steps."""

    name = "gl"
    threads = 0      # (the GL driver's own)

    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        self.ctx = ctx = shared_context()
        self.rgba8 = cfg.precision == "rgba8"
        w, h = cfg.width, cfg.height
        state_dtype = "u1" if self.rgba8 else "f4"
        self._textures = {
            "color": ctx.texture((w, h), 4, dtype="u1"),
            "state0": ctx.texture((w, h), 4, dtype=state_dtype),
            "state1": ctx.texture((w, h), 4, dtype=state_dtype),
            "intent0": ctx.texture((w, h), 1, dtype="u1"),
            "intent1": ctx.texture((w, h), 1, dtype="u1"),
        }
        self.pingpong = StepState()  # which textures are current, what the next step must redo
        self.idle = False            # the last run() was left out: nothing could change
        self._gone = ctx.buffer(reserve=4)
        self._gone.write(np.zeros(1, np.uint32).tobytes())
        self._groups = (-(-w // LOCAL_SIZE[0]), -(-h // LOCAL_SIZE[1]))
        self.tiled = cfg.skip_idle
        self._uniform_cache: dict[tuple[str, str], object] = {}
        self._members: dict[str, set[str]] = {}
        self._families = active_families(cfg.forces)
        #: the images the intent rule reads besides the state, by image unit (passes.image_units): each
        #: layered family's static fields (a texture array), the wall cells
        self._rule_images = {f"{family.name}_layers": ctx.texture_array(
            (w, h, len(layers)), 4, data=np.stack(layers).tobytes(), dtype="f4")
            for family, members in self._families if family.layered
            and (layers := family.field_layers(members, w, h, cfg.seed))}
        if cfg.walls:
            self._rule_images["walls"] = ctx.texture((w, h), 1, dtype="u1", data=bytes(w * h))
        self._programs = {"intent": self._program("intent"), "resolve": self._program("resolve"),
                          "resolve_fused": self._program("resolve", fused=True)}   # the rest on first use
        if self.tiled:
            self._init_tiles()
        self._delete_map: moderngl.Texture | None = None     # the delete-map debug view's output
        self._exports: dict[str, moderngl.Texture] = {}     # export pass outputs, by map
        self._stamp_textures: dict[tuple[int, int], moderngl.Texture] = {}
        self._stamp_counter = ctx.buffer(reserve=4)
        for name in self._programs:
            self._set_static_uniforms(name)
        self.load(np.zeros((h, w, 4), np.uint8), np.zeros((h, w, 2), np.float32))

    # -- programs and uniforms ---------------------------------------------
    def _program(self, name: str, fused: bool = False) -> Pass:
        defines = {"LOCAL_X": LOCAL_SIZE[0], "LOCAL_Y": LOCAL_SIZE[1],
                   "PRECISION_RGBA8": self.rgba8, "MAX_EXPLOSIONS": MAX_EXPLOSIONS,
                   "SLIDING": self.cfg.sliding, "REST": self.cfg.resting, "TILED": self.tiled, "FUSED": fused,
                   "WALLS": self.cfg.walls, **repose_defines(self.cfg.repose_angle, self.cfg.materials),
                   "PIXEL_COIN": self.cfg.sliding or any(family.uses_coin(members) for family, members in self._families)}
        for family, members in self._families:
            defines.update(family.defines(members))
        return Pass(self.ctx, f"{name}_fused" if fused else name, defines, name, self._families)

    # -- tile skipping -------------------------------------------------------------
    def _init_tiles(self) -> None:
        n = self._groups[0] * self._groups[1]
        self._n_tiles = n
        defines = {"LOCAL_X": 64, "LOCAL_Y": 1, "TILE_X": LOCAL_SIZE[0], "TILE_Y": LOCAL_SIZE[1]}
        self._far = reach(self.cfg) > REACH    # tiles within the reach, not a ring of pixels
        if self._far:
            defines.update(REACH_TILES=True)
        self._tile_prog = Pass(self.ctx, "tiles", defines)
        self._tile_prog.program["u_tiles"].value = self._groups
        self._busy = self.ctx.buffer(reserve=4 * n)
        self._recent = self.ctx.buffer(reserve=4 * n)
        self._held = self.ctx.buffer(data=bytes(4 * n))    # tiles run since the last nonzero uniform force
        self._tile_args = self.ctx.buffer(reserve=12 + 4 * n)
        self._args_reset = np.array([0, 1, 1], np.uint32).tobytes()
        self.tiles = TileState()

    def _mark_all_tiles(self) -> None:
        """After a load, an edit or a change of forces every tile runs for the next two steps."""
        self._busy.write(np.full(self._n_tiles, self.tiles.generation, np.uint32).tobytes())
        self._recent.write(np.ones(self._n_tiles, np.uint32).tobytes())
        self._held.write(np.ones(self._n_tiles, np.uint32).tobytes())
        self.tiles.marked = True

    def _mark_blasted_tiles(self, explosions: tuple[Explosion, ...]) -> None:
        """The tiles an explosion reaches (it may wake resting sand there) run for
        the next two steps: it acts after this step's listing."""
        for e in explosions:
            self._mark_rect_tiles(e.x - e.radius, e.y - e.radius, e.x + e.radius, e.y + e.radius)

    def _mark_rect_tiles(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """The tiles that hold pixels x0..x1, y0..y1 and the tiles next to them
        (what changed there may move into them) run for the next two steps."""
        tw, th = LOCAL_SIZE
        nx, ny = self._groups
        tx0, tx1 = (max(0, min(nx - 1, int(v // tw) + d)) for v, d in ((x0, -1), (x1, 1)))
        ty0, ty1 = (max(0, min(ny - 1, int(v // th) + d)) for v, d in ((y0, -1), (y1, 1)))
        span = tx1 - tx0 + 1
        for ty in range(ty0, ty1 + 1):
            self._busy.write(np.full(span, self.tiles.generation, np.uint32).tobytes(), offset=4 * (ty * nx + tx0))
            self._recent.write(np.ones(span, np.uint32).tobytes(), offset=4 * (ty * nx + tx0))

    def _list_tiles(self, applied: list[tuple], explosions: tuple[Explosion, ...], gravities: list) -> None:
        """List the tiles this step runs; ``applied``: the forces its passes apply, ``gravities``: the
        gravity of each step whose rules they run."""
        if explosions:
            self._mark_blasted_tiles(explosions)
        changed = False
        for key in applied:
            last = self.tiles.last_forces
            changed = changed or not leaves_settled(key, last)
            self.tiles.last_forces = settled_under(key, last)
        reach_tiles = self._reach_tiles(gravities) if self._far else ()
        if changed or reach_tiles is None:
            self._mark_all_tiles()
        if self._far:
            self._tile_prog.program["u_reach_tiles"].value = reach_tiles or (1, 1)
        self.tiles.marked = False
        self._tile_prog.program["u_generation"].value = self.tiles.generation
        self._tile_prog.program["u_uniform"].value = any(not neutral(key[0]) for key in applied)
        self.tiles.generation = (self.tiles.generation + 1) & 0xFFFFFFFF
        for name in ("resolve", "resolve_fused"):
            self._set(name, "u_generation", self.tiles.generation)
        self._tile_args.write(self._args_reset)
        self._tile_prog.bind(codes=self._intent(), codes_last=self._intent(1), busy=self._busy, recent=self._recent,
                             tile_args=self._tile_args, held=self._held)
        self._tile_prog.program.run(-(-self._n_tiles // 64))
        self.ctx.memory_barrier()

    def _reach_tiles(self, gravities: list) -> tuple[int, int] | None:
        """The tiles (across, down) a pass's steps may change sand in around a busy one (settling.step_reach
        of each step's gravity); None where a deeper reach than the configuration's makes it as far as the
        canvas (every tile runs)."""
        base = reach(self.cfg)
        rows, cols = np.max([step_reach(self.cfg, gravity) for gravity in gravities] or [(base, base)], axis=0)
        if (rows > base and rows >= self.cfg.height) or (cols > base and cols >= self.cfg.width):
            return None    # (cheaper than listing tiles around every one of them)
        return -(-int(cols) // LOCAL_SIZE[0]), -(-int(rows) // LOCAL_SIZE[1])

    def _dispatch(self, pass_: Pass) -> None:
        if self.tiled:
            pass_.bind(tile_list=self._tile_args)
            pass_.program.run_indirect(self._tile_args)
        else:
            pass_.program.run(*self._groups)
        self.ctx.memory_barrier()

    def memory_bytes(self) -> int:
        """GL memory this backend holds: textures and buffers."""
        textures = [*self._textures.values(), *self._exports.values(), *self._rule_images.values()]
        if self._delete_map:
            textures.append(self._delete_map)
        size = sum(t.width * t.height * getattr(t, "layers", 1) * t.components * (4 if t.dtype == "f4" else 1)
                   for t in textures)
        buffers = [self._gone] + ([self._busy, self._recent, self._held, self._tile_args] if self.tiled else [])
        return size + sum(b.size for b in buffers)

    def sync(self) -> None:
        """Wait until every queued pass has run (GL queues them), so timing a step measures it."""
        self.ctx.finish()

    def active_fraction(self) -> float:
        """Share of the tiles the last step ran (a GPU sync: for stats and tests)."""
        if not self.tiled:
            return 1.0
        return self._listed() / self._n_tiles

    def _listed(self) -> int:
        return int(np.frombuffer(self._tile_args.read(4), np.uint32)[0])

    def _quiet(self, steps: StepBatch, forces: list[tuple]) -> bool:
        """Whether these steps (``forces``: their settling.forces_key) can change
        nothing: the last step ran no tile, nothing was marked since, and they
        bring no explosion and no other forces than the last pass applied."""
        return (self.tiled and not self.tiles.marked and self.tiles.last_forces is not None
                and not steps.explosions
                and all(leaves_settled(key, self.tiles.last_forces) for key in forces)
                and self._listed() == 0)

    def _set(self, prog_name: str, uniform: str, value) -> None:
        """Set a uniform if the program uses it and it changed."""
        key = (prog_name, uniform)
        if self._uniform_cache.get(key, _UNSET) == value:
            return
        prog = self._programs[prog_name].program
        if prog_name not in self._members:     # `name in prog` walks every member: cache them
            self._members[prog_name] = set(prog)
        if uniform in self._members[prog_name]:
            prog[uniform].value = value
        self._uniform_cache[key] = value

    def _set_static_uniforms(self, name: str) -> None:
        """Uniforms fixed by the configuration, set once per program."""
        cfg, c = self.cfg, self.cfg.step_constants
        self._set(name, "u_size", (cfg.width, cfg.height))
        for uniform, value in (("u_half_dt", c.half_dt), ("u_max2", c.max2), ("u_clamp_target", c.clamp_target),
                               ("u_rest2", c.rest2), ("u_code_scale", c.code_scale), ("u_push_cap", c.push_cap)):
            self._set(name, uniform, float(value))
        self._set(name, "u_tiles_x", self._groups[0])

    def _state(self, which: int = 0) -> moderngl.Texture:
        return self._textures[f"state{self.pingpong.state ^ which}"]

    def _intent(self, which: int = 0) -> moderngl.Texture:
        return self._textures[f"intent{self.pingpong.intent ^ which}"]

    def _color(self) -> moderngl.Texture:
        return self._textures["color"]

    def _run(self, pass_: Pass, groups: tuple[int, int] | None = None) -> None:
        """Dispatch a pass over the canvas (or over ``groups`` work groups) and wait for its writes."""
        pass_.program.run(*(groups or self._groups))
        self.ctx.memory_barrier()

    # -- state in and out ----------------------------------------------------
    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        state = np.zeros((self.cfg.height, self.cfg.width, 4), np.int32 if self.rgba8 else np.float32)
        if self.rgba8:
            state[..., :2] = speed_to_codes(speed, self.cfg.max_speed)
            state = (state + CODE_OFFSET).astype(np.uint8)
        else:
            state[..., :2] = speed
        self._color().write(np.ascontiguousarray(rgba, np.uint8).tobytes())
        occupancy = np.where(rgba[..., 3] > 0, NONE + INTENT_BIAS, 0).astype(np.uint8)
        self._intent().write(occupancy.tobytes())
        self._intent(1).write(np.zeros_like(occupancy).tobytes())   # no last step to show
        self._state().write(state.tobytes())
        self.pingpong.restart()
        self._changed()

    def set_walls(self, mask: np.ndarray, box: Box | None = None) -> None:
        """The wall cells, HxW bool (none of them holds sand: the simulation moved it first)."""
        self._write(self._rule_images["walls"], mask[window(box)].astype(np.uint8), box)
        self.pingpong.stamped()    # (between calls the intents are due anyway: a batch ends unfused)
        self._changed(box)

    def import_state(self, state: State, box: Box | None = None, changed: tuple | None = None) -> None:
        """Go on from ``state`` (an array backend's, or this one's changed by an edit; with
        ``box``, that box's) as if it had run here: the last step's codes carry its occupancy at the
        start and its rest flags. Right after a load (no last step) the codes of this step stand
        for both, as the state's occupancy at the start is then its occupancy now. Every tile of
        ``box`` runs next (``changed`` is not looked at: a tile is coarser than what it would save)."""
        speed, move = np.asarray(state.speed), np.asarray(state.move)
        if self.rgba8:
            packed = (np.concatenate([speed, move], axis=-1) + CODE_OFFSET).astype(np.uint8)
        else:
            packed = np.concatenate([speed, move], axis=-1).astype(np.float32)
        filled = state.color[..., 3] > 0
        self._write(self._color(), state.color.astype(np.uint8), box)
        self._write(self._state(), packed, box)
        self._write(self._intent(), np.where(filled, NONE + INTENT_BIAS, 0).astype(np.uint8), box)
        if not (self.pingpong.fresh and box is not None):
            before = np.where(state.filled_before, NONE + INTENT_BIAS, 0) | np.where(state.rest_before, REST_BIT, 0)
            self._write(self._intent(1), before.astype(np.uint8), box)
            self.pingpong.fresh = False
        self._gone.write(np.array([state.gone], np.uint32).tobytes())
        if self.cfg.walls and state.walls is not None:
            self._write(self._rule_images["walls"], state.walls.astype(np.uint8), box)
        self.pingpong.needs_intent = True
        self._changed(box)

    def _write(self, texture: moderngl.Texture, data: np.ndarray, box: Box | None) -> None:
        """A whole texture, or the box's pixels of it."""
        viewport = None if box is None else (box[0], box[1], box[2] - box[0], box[3] - box[1])
        texture.write(np.ascontiguousarray(data).tobytes(), viewport=viewport)

    def _changed(self, box: Box | None = None) -> None:
        """Outside a step, something changed (in ``box``, or anywhere): its tiles run for the next
        two steps."""
        self.idle = False
        if self.tiled and box is None:
            self._mark_all_tiles()
        elif self.tiled:
            self._mark_rect_tiles(box[0], box[1], box[2] - 1, box[3] - 1)
            self.tiles.marked = True

    def _read(self, tex: moderngl.Texture, dtype, channels: int, box: Box | None = None) -> np.ndarray:
        """A texture's pixels, HxWxchannels; with ``box``, only the box's, read through a framebuffer
        (a body's move or a small edit reads a few kB, not every texture whole)."""
        if box is None:
            return np.frombuffer(tex.read(), dtype).reshape(self.cfg.height, self.cfg.width, channels)
        x0, y0, x1, y1 = box
        if x1 <= x0 or y1 <= y0:
            return np.zeros((max(0, y1 - y0), max(0, x1 - x0), channels), dtype)
        fbo = self.ctx.framebuffer(color_attachments=[tex])
        try:
            data = fbo.read(viewport=(x0, y0, x1 - x0, y1 - y0), components=channels, dtype=tex.dtype)
        finally:
            fbo.release()
        return np.frombuffer(data, dtype).reshape(y1 - y0, x1 - x0, channels)

    def read_color(self) -> np.ndarray:
        return self._read(self._color(), np.uint8, 4).copy()

    def _read_state(self, box: Box | None = None) -> np.ndarray:
        if self.rgba8:
            return self._read(self._state(), np.uint8, 4, box).astype(np.int32) - CODE_OFFSET
        return self._read(self._state(), np.float32, 4, box)

    def read_speed(self) -> np.ndarray:
        v = self._read_state()[..., :2]
        return codes_to_speed(v, self.cfg.max_speed) if self.rgba8 else v.copy()

    def read_move(self) -> np.ndarray:
        m = self._read_state()[..., 2:]
        return (m.astype(np.float32) / np.float32(MOVE_CODES_PER_PX)) if self.rgba8 else m.copy()

    def export_state(self, box: Box | None = None) -> State:
        """The state as arrays (with ``box``, the box's: only it is read). The last step's codes hold
        what the reference keeps in arrays: the occupancy at the start of that step (a code, 0: empty)
        and its rest flags (REST_BIT); right after a load or an edit that is the current occupancy,
        with nothing resting."""
        state = self._read_state(box)    # (float px/s and px, or int32 codes)
        speed, move = state[..., :2].copy(), state[..., 2:].copy()
        before = self._read(self._intent(0 if self.pingpong.fresh else 1), np.uint8, 1, box)[..., 0]
        rest = np.zeros(before.shape, bool) if self.pingpong.fresh else (before & REST_BIT) != 0
        walls = self._read(self._rule_images["walls"], np.uint8, 1, box)[..., 0] != 0 if self.cfg.walls else None
        return State(self._read(self._color(), np.uint8, 4, box).copy(), speed, move, (before & CODE_MASK) != 0, rest,
                     self._intents(box), self._deletes(box), self.gone, walls)

    def read_intent(self) -> np.ndarray:
        """HxW uint8: the last step's intents (ring index, NONE: empty or staying)."""
        return self._intents(None)

    def _intents(self, box: Box | None) -> np.ndarray:
        stored = self._read(self._intent(1), np.uint8, 1, box)[..., 0] & CODE_MASK   # the last step's codes
        return np.where(stored == 0, NONE, stored - INTENT_BIAS).astype(np.uint8)   # 0: empty pixel

    def read_delete(self) -> np.ndarray:
        """HxW uint8: the last step's delete signals."""
        return self._deletes(None)

    def _deletes(self, box: Box | None) -> np.ndarray:
        """The last step's delete signals (in ``box``), recomputed from its intents."""
        if self._delete_map is None:
            self._delete_map = self.ctx.texture((self.cfg.width, self.cfg.height), 1, dtype="u1")
        pass_ = self._lazy("delete_map")
        x0, y0, x1, y1 = box or (0, 0, self.cfg.width, self.cfg.height)
        self._set("delete_map", "u_scan_order", self.pingpong.last_scan)
        self._set("delete_map", "u_origin", (x0, y0))
        pass_.bind(intent=self._intent(1), src=self._delete_map)
        self._run(pass_, (-(-(x1 - x0) // LOCAL_SIZE[0]), -(-(y1 - y0) // LOCAL_SIZE[1])))   # (the box only)
        return self._read(self._delete_map, np.uint8, 1, box)[..., 0].copy()

    def _export(self, kind: str) -> moderngl.Texture:
        """Run the export pass for ``speed`` or ``speed_color`` (compiled on first use)."""
        name = f"export_{kind}"
        if kind not in self._exports:
            defines = {"LOCAL_X": LOCAL_SIZE[0], "LOCAL_Y": LOCAL_SIZE[1], "PRECISION_RGBA8": self.rgba8,
                       "SPEED_COLOR": kind == "speed_color"}
            self._programs[name] = Pass(self.ctx, name, defines, "export_speed")
            self._set_static_uniforms(name)
            self._set(name, "u_max_speed", float(self.cfg.max_speed))   # unused (optimised out) for float speeds
            size = (self.cfg.width, self.cfg.height)
            self._exports[kind] = (self.ctx.texture(size, 4, dtype="u1") if kind == "speed_color"
                                   else self.ctx.texture(size, 2, dtype="f4"))
        self._programs[name].bind(state=self._state(), out=self._exports[kind])
        self._run(self._programs[name])
        return self._exports[kind]

    def read_into(self, what: str, buffer) -> None:
        """Copy ``image``, ``speed`` or ``speed_color`` straight into a writable buffer."""
        tex = self._color() if what == "image" else self._export(what)
        tex.read_into(buffer, alignment=1)

    def particle_count(self) -> int:
        return int(np.count_nonzero(self._read(self._intent(), np.uint8, 1)))   # occupancy between steps

    @property
    def gone(self) -> int:
        return int(np.frombuffer(self._gone.read(), np.uint32)[0])

    def close(self) -> None:
        for tex in self._textures.values():
            tex.release()
        self._gone.release()
        if self.tiled:
            for item in (self._tile_prog, self._busy, self._recent, self._held, self._tile_args):
                item.release()
        for prog in self._programs.values():
            prog.release()
        extra = [*self._rule_images.values(), *self._stamp_textures.values(), *self._exports.values()]
        for tex in extra + ([self._delete_map] if self._delete_map else []):
            tex.release()
        self._stamp_counter.release()
        self._textures.clear()
        self._programs.clear()

    # -- the step --------------------------------------------------------------
    def run(self, steps: StepBatch) -> None:
        """Run consecutive steps, folding each step's intent phases into the
        previous step's resolve where no explosion comes between them. Steps
        that can change nothing (:meth:`_quiet`) are left out whole."""
        forces = forces_keys(steps, bool(self.cfg.repose_angle)) if self.tiled else []
        self.idle = self._quiet(steps, forces)
        if self.idle:
            return
        for k, p in enumerate(steps):
            nxt = steps[k + 1] if k + 1 < len(steps) else None
            fused = nxt is not None and not nxt.explosions
            if self.tiled:
                runs = ([k] if self.pingpong.needs_intent else []) + ([k + 1] if fused else [])
                self._list_tiles([forces[i] for i in runs], p.explosions, [steps.gravity[i] for i in runs])
            if self.pingpong.needs_intent:
                for chunk in _chunks(p.explosions, MAX_EXPLOSIONS):
                    self._run_explosions(chunk)
                self._set_intent_uniforms("intent", p)
                self._set("intent", "u_fresh", self.pingpong.fresh)
                previous = self._intent(0 if self.pingpong.fresh else 1)
                self._programs["intent"].bind(color=self._color(), state=self._state(), intent=self._intent(),
                                              codes_prev=previous, **self._rule_images)
                self._dispatch(self._programs["intent"])
                self.pingpong.intent_ran()
            name = "resolve_fused" if fused else "resolve"
            self._set(name, "u_scan_order", p.scan_order)
            self._set(name, "u_ratio", float(np.float32(p.transfer_ratio)))
            if fused:
                self._set_intent_uniforms(name, nxt)
            self._programs[name].bind(gone=self._gone, color=self._color(), state=self._state(), intent=self._intent(),
                                      state_out=self._state(1), intent_out=self._intent(1),
                                      **(self._rule_images if fused else {}))
            if self.tiled:
                self._programs[name].bind(busy=self._busy)
            self._dispatch(self._programs[name])
            self.pingpong.resolved(fused, p.scan_order)

    def _set_intent_uniforms(self, name: str, p: StepParams) -> None:
        gravity = tuple(int(g) for g in p.gravity) if self.rgba8 else tuple(float(g) for g in p.gravity)
        self._set(name, "u_gravity", gravity)
        self._set(name, "u_borders", tuple(p.borders))
        self._set(name, "u_bounce", float(np.float32(p.bounce)))
        self._set(name, "u_salt", p.salt)
        if self.cfg.repose_angle:
            for uniform, value in zip(("u_lean", "u_tilted", "u_first"),
                                      _leaning_uniforms(self.cfg.repose_angle, self.cfg.materials, gravity)):
                self._set(name, uniform, value)
        for family, _ in self._families:
            family.set_uniforms(lambda uniform, value: self._set(name, uniform, value), p.forces[family.name],
                                self.rgba8)

    def prepare(self) -> None:
        """The programs otherwise compiled on first use: explosions, stamps (emitters), shifts and
        the delete-map view (each a GL shader compile, a tenth of a second or more on llvmpipe)."""
        for name in ("explode", "stamp", "shift", "delete_map"):
            self._lazy(name)

    def _lazy(self, name: str) -> Pass:
        """A program compiled on first use (features a scene may never touch)."""
        if name not in self._programs:
            self._programs[name] = self._program(name)
            self._set_static_uniforms(name)
        return self._programs[name]

    def shift(self, dx: int, dy: int) -> None:
        prog = self._lazy("shift")
        self._set("shift", "u_offset", (dx % self.cfg.width, dy % self.cfg.height))
        old = self._color()
        new = self.ctx.texture(old.size, 4, dtype="u1")   # a rare edit: a fresh texture, no spare kept
        prog.bind(color=old, state=self._state(), occupancy=self._intent(), color_out=new, state_out=self._state(1),
                  occupancy_out=self._intent(1))
        self._run(prog)
        old.release()
        self._textures["color"] = new
        self.pingpong.swap()
        self._after_edit()

    def stamp(self, rgba: np.ndarray, x: int, y: int, speed: np.ndarray) -> int:
        prog = self._lazy("stamp")
        self._set("stamp", "u_speed", tuple(int(v) for v in speed_to_codes(speed, self.cfg.max_speed))
                  if self.rgba8 else tuple(float(v) for v in speed))
        h, w = rgba.shape[:2]
        # emitters stamp every frame with a patch of the same size: keep its texture
        if (w, h) not in self._stamp_textures:
            self._stamp_textures[(w, h)] = self.ctx.texture((w, h), 4, dtype="u1")
        tex = self._stamp_textures[(w, h)]
        tex.write(np.ascontiguousarray(rgba).tobytes())
        self._stamp_counter.write(np.zeros(1, np.uint32).tobytes())
        self._set("stamp", "u_origin", (x, y))
        self._set("stamp", "u_stamp_size", (w, h))
        prog.bind(counter=self._stamp_counter, color=self._color(), state=self._state(), stamp=tex,
                  occupancy=self._intent(), codes_prev=self._intent(1))
        prog.program.run(-(-w // LOCAL_SIZE[0]), -(-h // LOCAL_SIZE[1]))
        self.ctx.memory_barrier()
        placed = int(np.frombuffer(self._stamp_counter.read(), np.uint32)[0])
        # only the stamped rectangle changed: the rest keeps its codes, rest flags and skipped tiles
        self.pingpong.stamped()
        self.idle = False
        if self.tiled:
            self._mark_rect_tiles(x, y, x + w - 1, y + h - 1)
            self.tiles.marked = True
        return placed

    def _after_edit(self) -> None:
        """The whole canvas moved outside a step (a shift): as after a load, the
        next step starts afresh, and sliding's "previous step" is the shifted
        canvas, with no rest flags."""
        self.pingpong.restart()
        self._changed()

    def _run_explosions(self, chunk: list[Explosion]) -> None:
        explode = self._lazy("explode")
        data = np.zeros((MAX_EXPLOSIONS, 4), np.float32)
        data[:len(chunk)] = [(e.x, e.y, e.strength, e.radius) for e in chunk]
        explode.program["u_explosions"].write(data.tobytes())
        self._set("explode", "u_count", len(chunk))
        # between steps the current codes are the occupancy, the other ones the last step's (rest flags)
        explode.bind(occupancy=self._intent(), state=self._state(), codes_prev=self._intent(1))
        self._run(explode)


def _chunks(items: tuple, size: int) -> Iterator[list]:
    for start in range(0, len(items), size):
        yield list(items[start:start + size])
