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


#: what walls are drawn in unless told otherwise (the node's wall_color default)
WALL_COLOR = (110, 112, 128, 255)


class WallPaint:
    """Walls drawn into a shown frame in one RGBA colour (alpha 0: not drawn). The walls are no
    particles: the canvas has nothing there, and this is the only place they are seen."""

    def __init__(self) -> None:
        self.cells = np.zeros(0, np.int64)     # flat indices of the wall cells
        self.word = np.uint32(0)

    def set(self, walls: np.ndarray | None, color) -> None:
        """The walls (HxW bool, or None) and their colour (r, g, b, a, each 0-255)."""
        self.cells = np.zeros(0, np.int64) if walls is None or color[3] == 0 else np.flatnonzero(walls)
        self.word = np.frombuffer(bytes(int(c) for c in color), np.uint32)[0]

    def apply(self, frame) -> None:
        """Draw them into an RGBA8 frame in place: an HxWx4 uint8 array or its bytes (a message's data)."""
        if self.cells.size:
            np.frombuffer(frame, np.uint32).reshape(-1)[self.cells] = self.word
