"""What every backend is to the simulation: the :class:`Backend` protocol, and
what one step needs besides the state (:class:`StepParams`), built by the
simulation, a batch of consecutive steps at a time (:class:`StepBatch`), and
read by every backend, so all of them see the same numbers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Mapping, Protocol, runtime_checkable

import numpy as np


#: a rectangle of pixels: x0, y0, x1, y1, end exclusive
Box = tuple[int, int, int, int]


def window(box: Box | None) -> tuple[slice, slice]:
    """The array index (rows, columns) of a box; the whole canvas for None."""
    if box is None:
        return slice(None), slice(None)
    x0, y0, x1, y1 = box
    return slice(y0, y1), slice(x0, x1)


@dataclass(frozen=True)
class Explosion:
    """A one-shot radial push: centre (px), strength (px/s at the centre), radius (px)."""

    x: float
    y: float
    strength: float
    radius: float


@dataclass(frozen=True)
class StepParams:
    """One step's inputs (a :class:`StepBatch`'s item; no field has a default: each comes from
    the configuration, which has them).

    ``gravity`` is the speed increment of this step: float32 px/s in float
    precision, integer speed codes in rgba8 precision (already accumulated
    so small accelerations are not lost).
    """

    scan_order: int            # the gather scan: start and direction (model.scan_order)
    gravity: np.ndarray
    salt: int                  # the per-pixel coin's salt (model.step_salt)
    #: this step's records of each force family the configuration uses (pixelsand_ros.forces),
    #: by family name, one record per force in configuration order
    forces: Mapping[str, tuple]
    explosions: tuple[Explosion, ...]
    borders: tuple[int, int, int, int]    # border codes (model.BORDER_CODES): left, right, top, bottom
    bounce: float
    transfer_ratio: float


@dataclass(frozen=True)
class StepBatch(Sequence):
    """The inputs of consecutive steps, as arrays with a row a step (what the compiled CPU step
    reads as they are), and a sequence of their :class:`StepParams` (what the other backends
    read). A batch lies between two changes of the configuration, so the borders, bounce and
    transfer ratio are the same for all of its steps, and explosions come before its first."""

    gravity: np.ndarray        # Nx2: each step's increment (StepParams.gravity)
    scan_order: np.ndarray     # N int64
    salt: np.ndarray           # N int64
    #: each force family's records (StepParams.forces), one tuple a step
    forces: Mapping[str, Sequence[tuple]]
    explosions: tuple[Explosion, ...]
    borders: tuple[int, int, int, int]
    bounce: float
    transfer_ratio: float

    def __len__(self) -> int:
        return len(self.scan_order)

    def __getitem__(self, k: int) -> StepParams:
        if not -len(self) <= k < len(self):
            raise IndexError(k)
        k %= len(self)
        return StepParams(scan_order=int(self.scan_order[k]), gravity=self.gravity[k], salt=int(self.salt[k]),
                          forces={name: records[k] for name, records in self.forces.items()},
                          explosions=self.explosions if k == 0 else (), borders=self.borders,
                          bounce=self.bounce, transfer_ratio=self.transfer_ratio)


@dataclass(frozen=True)
class State:
    """A backend's whole state between two steps, as arrays: what another
    backend needs to go on from it bit for bit (``export_state``,
    ``import_state``: the hand-over while the CPU step compiles)."""

    color: np.ndarray          # HxWx4 uint8
    speed: np.ndarray          # HxWx2 float32 px/s, or int32 speed codes (rgba8)
    move: np.ndarray           # HxWx2 float32 px, or int32 move codes (rgba8)
    filled_before: np.ndarray  # HxW bool: the occupancy at the start of the last step (sliding reads it)
    rest_before: np.ndarray    # HxW bool: the last step's rest flags (the rest rule's supports)
    intent: np.ndarray         # HxW uint8: the last step's intents (a debug map)
    delete: np.ndarray         # HxW uint8: the last step's delete signals (a debug map)
    gone: int                  # particles that have left through open sides
    walls: np.ndarray | None = None    # HxW bool wall cells (SimConfig.walls), None without the wall rule


@runtime_checkable
class Backend(Protocol):
    """A simulation's state and its step, on one kind of machine.

    The GL backend (``backends.gl``), the compiled CPU backend
    (``backends.cpu``) and the numpy reference (``backends.reference``)
    implement it; none inherits it (a protocol's empty bodies would stand in
    for a missing method), and a test holds each class's methods to these
    signatures. Every method takes checked input (the simulation checks it),
    and the backends agree on what each returns: the tests hold them to the
    reference bit for bit.
    """

    #: gl, cpu or numpy
    name: str
    #: threads the step runs on (0: the GL driver's own)
    threads: int
    #: the last :meth:`run` was left out whole: nothing could change
    idle: bool
    #: particles that left through open sides
    gone: int

    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        """Reset the state: HxWx4 uint8 colours, HxWx2 float32 px/s speeds (0 where empty)."""

    def prepare(self) -> None:
        """Compile now what the steps and edits would compile on first use (GL programs, the
        compiled CPU step), so that none of them waits for a compiler later."""

    def run(self, steps: StepBatch) -> None:
        """Run a batch of consecutive steps."""

    def sync(self) -> None:
        """Wait until every step asked for has run (so that timing a step measures it)."""

    def read_color(self) -> np.ndarray:
        """HxWx4 uint8, row 0 on top."""

    def read_speed(self) -> np.ndarray:
        """HxWx2 float32 px/s."""

    def read_move(self) -> np.ndarray:
        """HxWx2 float32 px."""

    def read_intent(self) -> np.ndarray:
        """HxW uint8 codes of the last step (model.RING index, NONE, LEAVE)."""

    def read_delete(self) -> np.ndarray:
        """HxW uint8 delete signals of the last step."""

    def read_into(self, what: str, buffer) -> None:
        """``image``, ``speed`` or ``speed_color`` straight into a buffer of the right size."""

    def export_state(self, box: Box | None = None) -> State:
        """The whole state, for another backend to go on from (:meth:`import_state`); with ``box``,
        the state of those pixels only (its arrays the box's size)."""

    def import_state(self, state: State, box: Box | None = None, changed: tuple | None = None) -> None:
        """Go on from ``state`` (another backend's :meth:`export_state`, or one an edit of the
        simulation changed: walls moving sand) as if it had run here; with ``box``, ``state`` is
        that box's, and the rest stays as it is. ``changed`` (with ``box``: rows and columns in it,
        two int arrays) lists the pixels whose state differs from the backend's: one that leaves
        settled sand alone wakes only those; None: any may differ."""

    def set_walls(self, mask: np.ndarray, box: Box | None = None) -> None:
        """The wall cells (SimConfig.walls), HxW bool (with ``box``, only those pixels change);
        none of them holds sand (the simulation moves it first, with :meth:`import_state`)."""

    def particle_count(self) -> int: ...

    def shift(self, dx: int, dy: int) -> None:
        """Scroll the whole state; what leaves one side re-enters on the other."""

    def stamp(self, rgba: np.ndarray, x: int, y: int, speed: np.ndarray) -> int:
        """Opaque pixels become particles where the canvas is empty; returns how many."""

    def active_fraction(self) -> float:
        """Share of the canvas the last step ran on."""

    def memory_bytes(self) -> int: ...

    def close(self) -> None:
        """Release what it holds (GL objects, threads)."""
