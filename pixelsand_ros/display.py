"""What a viewer sees, never the state: speed lines (fading trails)."""

from __future__ import annotations

import numpy as np

from .validate import check_range, check_rgba


class SpeedLines:
    """The shown image is the previous shown image faded by ``fade``, with the
    current canvas drawn over it, so moving sand leaves trails.

    ``fade`` 0 shows the canvas as it is; 0.9 leaves long trails.
    """

    def __init__(self, fade: float):
        self.fade = check_range("speed_lines", fade, 0.0, 0.99)
        self._shown: np.ndarray | None = None

    def reset(self) -> None:
        self._shown = None

    def apply(self, rgba: np.ndarray) -> np.ndarray:
        """The image to show for this canvas (HxWx4 uint8); keeps it for the next call."""
        check_rgba("the canvas", rgba)
        if self.fade == 0.0 or self._shown is None or self._shown.shape != rgba.shape:
            self._shown = rgba.copy()
            return self._shown
        faded = (self._shown.astype(np.float32) * np.float32(self.fade)).astype(np.uint8)
        self._shown = np.where(rgba[..., 3:4] > 0, rgba, faded)
        return self._shown


#: no cells to draw
_NO_CELLS = np.zeros(0, np.int64)

#: what walls are drawn in unless told otherwise (the node's wall_color default)
WALL_COLOR = (110, 112, 128, 255)


class WallPaint:
    """Walls and bodies drawn into a shown frame in one RGBA colour (alpha 0: not drawn). They are no
    particles: the canvas has nothing there, and this is the only place they are seen."""

    def __init__(self) -> None:
        self.walls = self.bodies = _NO_CELLS    # flat indices of the cells drawn
        self.word = np.uint32(0)
        self._drawn: tuple | None = None        # (simulation's id, its walls_changes, blocked_changes, colour)

    def follow(self, sim, color) -> bool:
        """Draw what ``sim`` (a Simulation) blocks now, its walls and its bodies where they stand, in
        ``color`` (r, g, b, a, each 0-255); whether what is drawn changed. The walls' cells are found
        again only when the walls were set, so a body that moves costs only its own pixels."""
        color = tuple(int(c) for c in color)
        drawn = (id(sim), sim.walls_changes, sim.blocked_changes, color)
        if drawn == self._drawn:
            return False
        if self._drawn is None or drawn[:2] != self._drawn[:2] or color != self._drawn[3]:
            walls = sim.walls
            self.walls = _NO_CELLS if walls is None or color[3] == 0 else np.flatnonzero(walls)
        self.bodies = _NO_CELLS if color[3] == 0 else sim.body_pixels()
        self.word = np.frombuffer(bytes(color), np.uint32)[0]
        self._drawn = drawn
        return True

    def forget(self) -> None:
        """Work everything out again at the next :meth:`follow` (another simulation runs)."""
        self._drawn = None

    def apply(self, frame) -> None:
        """Draw them into an RGBA8 frame in place: an HxWx4 uint8 array or its bytes (a message's data)."""
        for cells in (self.walls, self.bodies):
            if cells.size:
                np.frombuffer(frame, np.uint32).reshape(-1)[cells] = self.word
