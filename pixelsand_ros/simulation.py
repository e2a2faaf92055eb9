"""The public API: :class:`Simulation` over one of the backends.

It owns what is the same for every backend, each part handed to an object of its own: the checks
of its arguments (``arguments.py``), the choice of backend and the hand-over from a background
compile (``handover.py``), and simulated time with the per-step inputs it makes (``timeline.py``);
here the frame timing ties them together.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from . import arguments, walls
from .bodies import MAX_BODIES, Bodies, check_polygon
from .backends import Explosion
from .backends.gl.context import GLUnavailableError  # (without making a context)
from .config import SimConfig, settings
from .forces import same_build
from .handover import Handover, Preparation
from .materials import classify
from .model import speed_color
from .timeline import Timeline
from .validate import check_finite, check_int, check_range, is_int, shown

__all__ = ["Simulation", "SimConfig", "FrameResult", "Explosion", "GLUnavailableError", "Preparation"]

MAX_STEPS_PER_CALL = 10_000_000
STEP_BATCH = 1024       # steps handed to the backend at once


@dataclass(frozen=True)
class FrameResult:
    """What :meth:`Simulation.advance` did: steps run, simulated time dropped,
    and whether the deadline cut it short."""

    steps: int
    dropped_s: float
    cut: bool = False


class Simulation:
    """A pixel-sand canvas that steps on the chosen backend.

    Parameters
    ----------
    config
        The configuration; defaults to ``SimConfig()``.
    background_compile
        Where the compiled CPU backend is chosen but its step for this
        configuration is not cached yet: False (the default) compiles it on
        the first step, which then takes seconds; True starts on a backend
        that is ready at once (GL where a context can be made, else the numpy
        reference), compiles in a child process, and hands the state over to
        the CPU backend between two calls once it is ready. The backends agree
        bit for bit, so the result is the same either way.
    prepared
        A :class:`~pixelsand_ros.handover.Preparation` of this configuration, made while
        another simulation ran: this one starts on the backend it made ready (waiting for it if
        it is not done yet).

    Raises
    ------
    ValueError
        If the configuration does not fit the backend (e.g. larger than the GL
        context allows).
    pixelsand_ros.backends.gl.context.GLUnavailableError
        If the GL backend is chosen and no GL context can be made.
    """

    def __init__(self, config: SimConfig | None = None, background_compile: bool = False,
                 prepared: Preparation | None = None):
        if config is not None and not isinstance(config, SimConfig):
            raise ValueError(f"config must be a SimConfig, got {shown(config)}")
        self._config = config if config is not None else SimConfig()
        if prepared is not None and prepared.config != self._config:
            raise ValueError("prepared was made for another configuration than config")
        self._handover = Handover(self._config, background_compile, prepared)
        self._timeline = Timeline(self._config)
        self._step_cost: float | None = None   # wall seconds per step, last measured (advance with a deadline)
        self._walls = np.zeros((self.height, self.width), bool) if self._config.walls else None
        self._bodies = Bodies(self._walls, self._config.max_speed, self._config.precision == "rgba8") \
            if self._config.walls else None
        self._displaced = 0

    @property
    def _backend(self):
        """The backend that runs now (a hand-over replaces it between two steps)."""
        return self._handover.backend

    # -- configuration ---------------------------------------------------------
    @property
    def config(self) -> SimConfig:
        """The configuration, including live changes made with the set_* methods."""
        return self._config

    @property
    def width(self) -> int:
        return self._config.width

    @property
    def height(self) -> int:
        return self._config.height

    @property
    def steps(self) -> int:
        """Steps run since construction."""
        return self._timeline.steps

    @property
    def dt(self) -> float:
        """Length of one step in seconds (1/max_speed)."""
        return float(self._config.step_constants.dt)

    @property
    def sim_time(self) -> float:
        """Simulated seconds since construction."""
        return self._timeline.steps / self._config.max_speed

    @property
    def backend_name(self) -> str:
        """The backend that runs: gl, cpu or numpy (``auto`` resolved)."""
        return self._backend.name

    @property
    def backend_reason(self) -> str:
        """Why this backend runs (for ``auto``: the GL renderer, or why there is no GL), and, with
        ``background_compile``, that the CPU step is compiling or how long it took."""
        return self._handover.reason

    @property
    def compiling(self) -> bool:
        """Whether the CPU step compiles in the background while another backend runs."""
        return self._handover.compiling

    @property
    def threads(self) -> int:
        """Threads the step runs on (the CPU backend's; 1 for the numpy reference; GL: 0)."""
        return self._backend.threads

    def configure(self, **changes) -> None:
        """Change settings that may change while running (those whose
        :class:`~pixelsand_ros.config.Setting` is ``live``: gravity,
        transfer_ratio, borders, bounce). ValueError, and nothing changes, for
        a bad value or a setting fixed at construction."""
        live = {name for name, spec in settings().items() if spec.live}
        fixed = sorted(set(changes) - live)
        if fixed:
            raise ValueError(f"{', '.join(fixed)} cannot change on a running simulation; these can: "
                             f"{', '.join(sorted(live))}")
        self._config = replace(self._config, **changes)

    def set_gravity(self, gravity: Sequence[float]) -> None:
        """Change the uniform acceleration (px/s², x right, y down)."""
        self.configure(gravity=gravity)

    def set_transfer_ratio(self, ratio: float) -> None:
        self.configure(transfer_ratio=ratio)

    def set_borders(self, borders: Sequence[str]) -> None:
        """Border kinds, (left, right, top, bottom) or one for all sides."""
        self.configure(borders=borders)

    def set_bounce(self, factor: float) -> None:
        self.configure(bounce=factor)

    def set_forces(self, forces: Sequence, prepared: Preparation | None = None) -> None:
        """Change the forces' settings while running: the same kinds in the same order (a scene's
        named forces, retuned). Where the backend built for the old ones runs the new ones as well
        (:meth:`builds_anew` False: only their per-step records differ) that is all; otherwise
        the backend is built anew and takes the state over, bit for bit (``prepared``: a
        Preparation of the configuration with these forces, made while this one ran; without
        it the new backend is made now, which for a CPU step not cached yet means compiling).
        ValueError, and nothing changes, for forces that are not such a change."""
        config = self._forces_changed(forces)
        if prepared is not None and prepared.config.forces != config.forces:
            raise ValueError("prepared was made for other forces")
        if prepared is not None or not self._same_build(config):
            self._handover.rebuild(config, prepared)
        self._config = config
        self._timeline.set_forces(config)

    def builds_anew(self, forces: Sequence) -> bool:
        """Whether :meth:`set_forces` with these forces builds the backend anew (other GLSL
        defines, a compiled CPU step of another variant or other static field layers)."""
        return not self._same_build(self._forces_changed(forces))

    def _same_build(self, config: SimConfig) -> bool:
        return same_build(self._config.forces, config.forces, self.width, self.height, self._config.seed)

    def _forces_changed(self, forces: Sequence) -> SimConfig:
        forces = tuple(forces) if isinstance(forces, (list, tuple)) else forces
        config = replace(self._config, forces=forces)    # (SimConfig checks them)
        kinds = [f.kind for f in self._config.forces]
        if [f.kind for f in config.forces] != kinds:
            raise ValueError(f"set_forces takes forces of the kinds the simulation has, in its order ({kinds}); "
                             f"got {[f.kind for f in config.forces]}: another set of forces is another simulation")
        return config

    def prepare(self) -> None:
        """Compile now what the first steps, explosions and stamps would compile on first use (GL
        programs; the compiled CPU step, loaded from the disk cache or compiled), so that none of
        them waits later: a node calls it before its first frame."""
        self._backend.prepare()

    # -- state in --------------------------------------------------------------
    def load_image(self, rgba: np.ndarray, speed: np.ndarray | None = None) -> None:
        """Reset the canvas to an image: HxWx4 uint8, row 0 on top, alpha>0 = particle (with
        materials, its alpha is set to mark each particle's: materials.classify).

        Parameters
        ----------
        rgba
            The new canvas.
        speed
            Optional initial speeds, HxWx2 float px/s with |v| <= max_speed;
            zero where not given or where the pixel is empty. Moves are zeroed
            and queued explosions dropped.
        """
        self.check_load(rgba)
        speed = arguments.check_speed(speed, rgba, self._config.max_speed)
        self._backend.load(classify(rgba, self._config.materials), speed)
        self._timeline.restart()
        self._place_walls(self._walls)

    def check_load(self, rgba: np.ndarray) -> None:
        """ValueError unless :meth:`load_image` would take ``rgba`` now (its shape and type, and
        room for its sand beside the walls)."""
        arguments.check_image(rgba, self.height, self.width)
        if self._walls is not None:
            walls.check_room(rgba[..., 3] > 0, self._blocked())

    # -- walls -----------------------------------------------------------------
    @property
    def walls(self) -> np.ndarray | None:
        """The wall cells, HxW bool, row 0 on top (a copy); None without the wall rule
        (``SimConfig(walls=True)``)."""
        return None if self._walls is None else self._walls.copy()

    @property
    def displaced(self) -> int:
        """Particles moved off cells that became walls (by set_walls, or by a load or a shift that
        put sand on walls) since construction: moved, never lost."""
        return self._displaced

    def set_walls(self, mask: np.ndarray) -> int:
        """Make the cells of ``mask`` (HxW bool, row 0 on top) the walls, in place of those before.

        Walls block sand as a closed border does, never move and are no particles; a removed
        wall frees its cells. Sand on a cell that becomes a wall moves to the nearest free cells,
        at rest. Needs ``SimConfig(walls=True)``. Returns how many particles moved; ValueError,
        and nothing changes, for a mask of the wrong shape or one that leaves no room for the
        sand it covers."""
        mask = arguments.check_walls(mask, self.height, self.width, self._config.walls)
        walls.check_room(self.read_image()[..., 3] > 0, mask | (self._blocked() & ~self._walls))
        return self._place_walls(mask)

    def _place_walls(self, mask: np.ndarray | None) -> int:
        if mask is None:
            return 0
        self._walls[...] = mask    # (in place: the bodies stand on it)
        self._bodies.walls_changed()
        moved = walls.place(self._backend, self._bodies.solid)
        self._displaced += moved
        return moved

    def _blocked(self) -> np.ndarray:
        """The walls and the bodies' pixels (not a copy: for reading)."""
        return self._bodies.solid

    # -- bodies ----------------------------------------------------------------
    @property
    def bodies(self) -> dict[str, np.ndarray]:
        """Each body's footprint as it stands now (Nx2 px), by name; {} without the wall rule."""
        return {} if self._bodies is None else self._bodies.footprints()

    @property
    def blocked(self) -> np.ndarray | None:
        """The walls and the bodies' pixels now, HxW bool (None without the wall rule)."""
        return None if self._bodies is None else self._bodies.solid.copy()

    @property
    def blocked_changes(self) -> int:
        """How often :attr:`blocked` has changed since construction (a body that came, went or moved
        to other pixels, walls set): a display redraws it when this changes. 0 without the wall rule."""
        return 0 if self._bodies is None else self._bodies.changes

    @property
    def walls_changes(self) -> int:
        """How often the walls (not the bodies) have been set since construction: a display finds the
        cells of :attr:`walls` again only when this changes. 0 without the wall rule."""
        return 0 if self._bodies is None else self._bodies.wall_changes

    def body_pixels(self) -> np.ndarray:
        """Flat indices (row-major, y * width + x) of the pixels the bodies cover now, int64 (a pixel
        two bodies cover, twice); empty without bodies."""
        return np.zeros(0, np.int64) if self._bodies is None else self._bodies.pixels()

    def set_body(self, name: str, footprint, seconds: float = 0.0) -> int:
        """Put body ``name`` at ``footprint`` or move it there.

        A body (a robot, a blade: up to 8, ``SimConfig(walls=True)``) is a polygon of (x, y) px,
        concave ones too, covering the pixels whose centres it holds; it blocks sand as a wall
        does. A new body, or one given ``seconds`` 0, stands there at once and the sand under it
        moves to the nearest free pixels at rest; one given ``seconds`` > 0 moves there over that
        much simulated time, its vertices in a straight line, its pose updated every pixel,
        and the sand it comes to cover is pushed off with its velocity. Returns the particles moved
        now. ValueError, and nothing changes, for a bad name or footprint."""
        arguments.check_walled(self._config.walls)
        if not isinstance(name, str) or not name:
            raise ValueError(f"a body's name must be a non-empty string, got {shown(name)}")
        footprint = check_polygon(f"body {name!r}", footprint)
        seconds = check_range("seconds", seconds, 0.0, 1e6)
        if name not in self._bodies.items and len(self._bodies.items) >= MAX_BODIES:
            raise ValueError(f"at most {MAX_BODIES} bodies; remove one first (remove_body)")
        moved = self._bodies.set(self._backend, name, footprint, self.steps,
                                 int(round(seconds * self._config.max_speed)))
        self._displaced += moved
        return moved

    def remove_body(self, name: str) -> None:
        """Take body ``name`` away: its pixels are free again. ValueError for a name it does not have."""
        if self._bodies is None or name not in self._bodies.items:
            raise ValueError(f"no body {shown(name)}; bodies: {', '.join(self.bodies) or 'none'}")
        self._bodies.remove(self._backend, name)

    def explode(self, x: float, y: float, strength: float, radius: float) -> None:
        """Queue an explosion for the next step.

        Parameters
        ----------
        x, y
            Centre in pixels (pixel (i, j) has its centre at (i + 0.5, j + 0.5)).
        strength
            Speed gained at the centre, px/s, falling off linearly to 0 at ``radius``.
        radius
            Radius in pixels, > 0.
        """
        self._timeline.pending.append(arguments.check_explosion(x, y, strength, radius))

    def shift(self, dx: int, dy: int) -> None:
        """Scroll the whole state by (dx, dy) pixels (x right, y down); what
        leaves one side re-enters on the other."""
        self._backend.shift(*arguments.check_shift(dx, dy))
        self._place_walls(self._walls)    # the walls stay where they are: sand shifted onto them moves off

    def stamp(self, rgba: np.ndarray, x: int = 0, y: int = 0, speed: Sequence[float] = (0.0, 0.0)) -> int:
        """Stamp an image into the canvas with its top-left pixel at (x, y):
        its opaque pixels become particles moving at ``speed`` (px/s, at rest
        by default) where the canvas is empty (filled pixels keep theirs; what
        falls outside the canvas, or on a wall, is dropped). Returns how many were placed."""
        x, y, velocity = arguments.check_stamp(rgba, x, y, speed, self._config.max_speed)
        if self._walls is not None:
            rgba = walls.off_walls(rgba, x, y, self._blocked())
        return self._backend.stamp(classify(rgba, self._config.materials), x, y, velocity)

    # -- stepping --------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Run ``n`` steps of 1/max_speed seconds each."""
        if not is_int(n) or not 0 <= n <= MAX_STEPS_PER_CALL:
            raise ValueError(f"n must be an integer in [0, {MAX_STEPS_PER_CALL}], got {shown(n)}")
        self._handover.poll()
        left = int(n)
        while left:   # in batches, so a long run never holds the inputs of millions of steps
            take = min(left, STEP_BATCH, self._move_bodies())
            batch = self._timeline.next_batch(self._config, take)
            self._backend.run(batch)
            left -= len(batch)
        if n:
            self._move_bodies()    # (what is due when the last step has run: the bodies are where they are now)

    def _move_bodies(self) -> int:
        """Apply the bodies' pose updates due now; the steps until the next one is due."""
        if self._bodies is None:
            return STEP_BATCH
        self._displaced += self._bodies.apply_due(self._backend, self.steps)
        due = self._bodies.next_due()
        return STEP_BATCH if due is None else max(1, due - self.steps)

    def advance(self, seconds: float, time_scale: float = 1.0, max_substeps: int | None = None,
                deadline: float | None = None,
                before_steps: Callable[[float, float], None] | None = None) -> FrameResult:
        """Advance by a frame of ``seconds`` real time.

        Runs seconds·time_scale·max_speed steps, carrying the fraction to the
        next frame. At most ``max_substeps`` run, and none is started after
        ``deadline`` (a ``time.perf_counter()`` instant); the rest is dropped
        and reported, so a slow machine falls behind by a bounded amount
        instead of spiralling. ``before_steps(t0, t1)`` is called before each
        run of steps with the simulated interval they step (so what a scene
        makes happen in time, emitters and timed explosions, happens for the
        time that is stepped, and not for time dropped). A refused call
        changes nothing.
        """
        seconds = check_range("seconds", seconds, 0.0, 1e6)
        time_scale = check_range("time_scale", time_scale, 0.0, 1e3)
        if max_substeps is not None:
            check_int("max_substeps", max_substeps, 0, MAX_STEPS_PER_CALL)
        if deadline is not None:
            check_finite("deadline", deadline)
        if before_steps is not None and not callable(before_steps):
            raise ValueError(f"before_steps must be a function (t0, t1), got {shown(before_steps)}")
        n, carry = self._timeline.frame_steps(seconds, time_scale, self._config.max_speed)
        if max_substeps is None and n > MAX_STEPS_PER_CALL:
            raise ValueError(f"advance would run {n} steps, more than {MAX_STEPS_PER_CALL}; "
                             "give max_substeps to cap it")
        self._timeline.carry = carry
        capped = n if max_substeps is None else min(n, max_substeps)
        ran = self._step_until(capped, deadline, before_steps)
        return FrameResult(steps=ran, dropped_s=(n - ran) / self._config.max_speed, cut=ran < capped)

    def _step_until(self, n: int, deadline: float | None, before_steps) -> int:
        """Run up to ``n`` steps, none started after ``deadline``; return how many ran.

        Steps go in chunks sized from the cost per step measured last (kept
        between calls), so a frame that fits its budget runs as one batch with
        one wait for the GL queue, and one that does not stops within about a
        chunk of the deadline."""
        if deadline is None:
            self._chunk(n, before_steps)
            return n
        ran = 0
        while ran < n:
            start = time.perf_counter()
            if start >= deadline:
                break
            fits = 1 if self._step_cost is None else int(0.75 * (deadline - start) / self._step_cost)
            take = max(1, min(n - ran, STEP_BATCH, fits))
            self._chunk(take, before_steps)
            self._backend.sync()
            ran += take
            self._step_cost = max((time.perf_counter() - start) / take, 1e-7)
        return ran

    def _chunk(self, n: int, before_steps) -> None:
        if before_steps is not None and n:
            before_steps(self.sim_time, (self._timeline.steps + n) / self._config.max_speed)
        self.step(n)

    # -- state out -------------------------------------------------------------
    def read_image(self) -> np.ndarray:
        """The canvas, HxWx4 uint8, row 0 on top."""
        return self._backend.read_color()

    def read_speed(self) -> np.ndarray:
        """Speeds, HxWx2 float32 px/s (x right, y down); 0 where empty."""
        return self._backend.read_speed()

    def read_speed_color(self) -> np.ndarray:
        """Speeds in the original's colour encoding, HxWx4 uint8."""
        return speed_color(self.read_speed(), self._config.max_speed)

    #: bytes per pixel of what :meth:`read_into` writes
    READ_INTO_BYTES = {"image": 4, "speed": 8, "speed_color": 4}

    def read_into(self, what: str, buffer) -> None:
        """Copy a map straight into ``buffer`` (a writable bytes-like object of
        exactly height·width·bytes-per-pixel bytes): ``image`` (RGBA8),
        ``speed`` (float32 x, y px/s) or ``speed_color`` (RGBA8). On the GL
        backend this is the only copy between the GPU and the buffer, so a
        message's data array can be filled without an intermediate."""
        arguments.check_buffer(what, buffer, self.READ_INTO_BYTES, self.height * self.width)
        self._backend.read_into(what, buffer)

    def read_move(self) -> np.ndarray:
        """Sub-pixel move accumulators, HxWx2 float32 px."""
        return self._backend.read_move()

    def read_intent(self) -> np.ndarray:
        """Last step's intents, HxW uint8: ring index 0..7 (model.RING), 8 none, 9 leaving."""
        return self._backend.read_intent()

    def read_delete(self) -> np.ndarray:
        """Last step's delete signals, HxW uint8: ring index of the source, 8 none."""
        return self._backend.read_delete()

    def particle_count(self) -> int:
        """Number of filled pixels."""
        return self._backend.particle_count()

    def active_fraction(self) -> float:
        """Share of the canvas the last step ran on (GL: tiles, CPU backend: cells of 4 px of a row; the
        reference: 1.0)."""
        return self._backend.active_fraction()

    @property
    def idle(self) -> bool:
        """Whether the last :meth:`step` call was left out whole because nothing
        could change (with ``skip_idle``, on the GL and CPU backends: everything
        empty or at rest, and no explosion or change of forces). Its steps still count."""
        return self._backend.idle

    def memory_bytes(self) -> int:
        """Bytes the backend holds for the canvas (GL memory on the gl backend)."""
        return self._backend.memory_bytes()

    def particles_gone(self) -> int:
        """Particles that have left through open sides since construction."""
        return int(self._backend.gone)

    def close(self) -> None:
        """Release the backend's resources (GL textures and programs, threads, a compile under way)."""
        self._handover.close()

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
