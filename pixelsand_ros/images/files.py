"""Image files (read through one checked open), fitting an image to a canvas, and what names an image:
``builtin:NAME`` or a path."""

from __future__ import annotations

import struct
import zlib
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from ..user_files import open_user_file
from ..validate import MAX_PIXELS, check_path, check_rgba, check_size, shown_path
from .builtin import builtin


def fit_to_canvas(rgba: np.ndarray, w: int, h: int) -> np.ndarray:
    """Fit an image to a w×h canvas: scaled to fit inside it (keeping its aspect,
    nearest neighbour, so colours stay exact), centred, the rest empty.
    An image of the canvas size is returned unchanged."""
    check_rgba("the image", rgba)
    w, h = check_size("the canvas", w, h)
    ih, iw = rgba.shape[:2]
    if (iw, ih) == (w, h):
        return rgba
    ys, xs, (x0, y0) = fit_indices(iw, ih, w, h)
    out = np.zeros((h, w, 4), np.uint8)
    out[y0:y0 + len(ys), x0:x0 + len(xs)] = rgba[ys][:, xs]
    return out


def fit_indices(iw: int, ih: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """How an iw×ih image fits a w×h canvas: the source rows and columns it
    keeps (nearest neighbour) and where the fitted block's top-left lands."""
    scale = min(w / iw, h / ih)
    nw, nh = max(1, min(w, round(iw * scale))), max(1, min(h, round(ih * scale)))
    ys = np.minimum((np.arange(nh) + 0.5) * ih / nh, ih - 1).astype(np.intp)
    xs = np.minimum((np.arange(nw) + 0.5) * iw / nw, iw - 1).astype(np.intp)
    return ys, xs, ((w - nw) // 2, (h - nh) // 2)


def read_png(path: str | Path, max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """Read an image file as HxWx4 uint8.

    The size is checked from the header before decoding, so an image that
    would decode to more than ``max_pixels`` is refused without allocating it.
    """
    with _open_checked(path, max_pixels) as im:
        try:
            source = im.fp            # (the open file: Pillow lets go of it once decoded)
            rgba = _as_rgba8(im)      # (what Pillow finds wrong, it says first)
            if im.format == "PNG" and (missing := png_shortfall(source)) is not None:
                raise ValueError(missing)
            return rgba
        except Exception as exc:  # noqa: BLE001 - Pillow raises many kinds
            raise ValueError(f"{shown_path(path)} is not a readable image ({exc})") from None


def _as_rgba8(im) -> np.ndarray:
    """HxWx4 uint8. A 16-bit grey image is scaled to 8 bits (Pillow's convert would clip it:
    60000 would become 255, not 233)."""
    if im.mode.startswith("I"):     # I;16, I;16B, I (32-bit grey: taken as 16-bit, as PNG stores it)
        grey = np.asarray(im).astype(np.int64)
        eight = ((np.clip(grey, 0, 65535) * 255 + 32767) // 65535).astype(np.uint8)
        return np.dstack([eight, eight, eight, np.full_like(eight, 255)])
    return np.asarray(im.convert("RGBA"), np.uint8).copy()


#: Adam7's passes: first column and row, and their steps
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def png_shortfall(fp) -> str | None:
    """What a PNG file's pixel data lacks against what its header says, or None when it is whole:
    Pillow decodes a file whose data ends early as if the missing rows were zero (black, opaque
    where there is no alpha)."""
    fp.seek(0)
    data = fp.read()
    pos, ihdr, idat = 8, None, []
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"IHDR":
            ihdr = data[pos + 8:pos + 8 + length]
        elif kind == b"IDAT":
            idat.append(data[pos + 8:pos + 8 + length])
        elif kind == b"IEND":
            break
        pos += 12 + length
    if ihdr is None or len(ihdr) < 13:
        return "no PNG header"
    w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", ihdr[:13])
    bits = _PNG_CHANNELS.get(colour, 4) * depth
    passes = _ADAM7 if interlace else ((0, 0, 1, 1),)
    sizes = [(-(-(w - x0) // dx), -(-(h - y0) // dy)) for x0, y0, dx, dy in passes if w > x0 and h > y0]
    expected = sum(rows * (1 + (cols * bits + 7) // 8) for cols, rows in sizes)
    try:   # (at most what the header asks for is inflated: a bomb inflates no further)
        got = len(zlib.decompressobj().decompress(b"".join(idat), expected))
    except zlib.error as exc:
        return f"its pixel data is corrupt ({exc})"
    if got >= expected:
        return None
    row = expected / max(1, h)
    return (f"its pixel data ends early: {got} of the {expected} bytes its {w}x{h} header needs (about "
            f"{int(got // row)} of {h} rows)")


#: image files are refused beyond this size (an 8192x8192 RGBA image is 256 MiB raw)
MAX_IMAGE_BYTES = 512 * 2**20


@contextmanager
def _open_checked(path: str | Path, max_pixels: int) -> Iterator:
    """The image file opened (header read, nothing decoded), or ValueError: not
    a regular readable file (:func:`~pixelsand_ros.user_files.open_user_file`),
    not an image, or more than ``max_pixels``."""
    from PIL import Image
    with open_user_file(path, "image file", MAX_IMAGE_BYTES) as f:
        try:
            im = Image.open(f)
        except Exception as exc:  # noqa: BLE001 - Pillow raises many kinds
            raise ValueError(f"{shown_path(path)} is not a readable image ({exc})") from None
        with im:
            w, h = im.size
            if w * h > max_pixels:
                raise ValueError(f"image {shown_path(path)} is {w}x{h}; at most {max_pixels} pixels are accepted")
            yield im


def image_file_size(path: str | Path, max_pixels: int = MAX_PIXELS) -> tuple[int, int]:
    """(width, height) from the file's header, without decoding it; the same
    errors as :func:`read_png`, so a file that passes this almost always decodes."""
    with _open_checked(path, max_pixels) as im:
        return im.size


def resolve_image(spec: str, w: int, h: int, seed: int = 0, max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """``builtin:NAME`` or a file path (at most ``max_pixels``) → an HxWx4 image fitted to the canvas."""
    check_path("image", spec)
    if isinstance(spec, str) and spec.startswith("builtin:"):
        return builtin(spec[len("builtin:"):], w, h, seed)
    return fit_to_canvas(read_png(spec, max_pixels), w, h)


BACKGROUND = (24, 26, 32)


def on_background(rgba: np.ndarray, bg: tuple[int, int, int] = BACKGROUND) -> np.ndarray:
    """RGB for display: the image alpha-blended over a dark background."""
    check_rgba("the image", rgba)
    a = rgba[..., 3:4].astype(np.float32) / 255.0
    return np.rint(rgba[..., :3] * a + np.array(bg, np.float32) * (1 - a)).astype(np.uint8)


def write_png(path: str | Path, rgba: np.ndarray) -> None:
    """Write an HxWx4 uint8 image as a PNG file."""
    from PIL import Image
    Image.fromarray(check_rgba("the image", rgba), "RGBA").save(check_path("path", path))
