"""Initial images: built-in generators, PNG files, and fitting to a canvas."""

from __future__ import annotations

from pathlib import Path
from contextlib import contextmanager
from typing import Callable, Iterator

import numpy as np
from scipy import ndimage

from .config import MAX_PIXELS

#: Sand tones (RGB) the built-in images are layered from.
SAND_PALETTE = np.array([(237, 201, 150), (214, 170, 110), (196, 146, 88), (229, 186, 128),
                         (168, 116, 70), (245, 222, 179), (186, 132, 80)], np.int16)


def sand(h: int, w: int, rng: np.random.Generator, mask: np.ndarray) -> np.ndarray:
    """Layered sand colours where ``mask`` is set, transparent elsewhere."""
    img = np.zeros((h, w, 4), np.uint8)
    band = np.maximum(2, h // 24)
    rows = (np.arange(h) // band) % len(SAND_PALETTE)
    rgb = SAND_PALETTE[rng.permutation(len(SAND_PALETTE))][rows][:, None, :]
    rgb = rgb + rng.integers(-14, 15, (h, w, 1)) + rng.integers(-5, 6, (h, w, 3))
    img[..., :3] = np.clip(rgb, 0, 255).astype(np.uint8)
    img[..., 3] = np.where(mask, 255, 0)
    img[~mask, :3] = 0
    return img


def pour(w: int, h: int, seed: int = 0) -> np.ndarray:
    """A tall, loose column of layered sand above a shallow floor layer: it pours down."""
    rng = np.random.default_rng(seed)
    x = np.arange(w)[None, :]
    y = np.arange(h)[:, None]
    half = max(1, w // 14)
    column = (np.abs(x - w // 2) < half) & (y < int(h * 0.7)) & (rng.random((h, w)) < 0.8)
    floor = y >= h - max(1, h // 12)
    return sand(h, w, rng, column | floor)


def heap(w: int, h: int, seed: int = 0) -> np.ndarray:
    """A settled triangular heap on the floor."""
    rng = np.random.default_rng(seed)
    x = np.arange(w)[None, :]
    y = np.arange(h)[:, None]
    top = h - (h * 0.55) * np.maximum(0.0, 1.0 - np.abs(x - w / 2) / (w * 0.4))
    return sand(h, w, rng, y >= top)


def sparks(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Three bright clusters up in the air (for fireworks) over a thin floor layer."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    img = sand(h, w, rng, y >= h - max(1, h // 30))
    hues = ((255, 90, 40), (80, 230, 120), (180, 90, 255))
    for (cx, cy), rgb in zip(((0.25, 0.3), (0.5, 0.2), (0.75, 0.3)), hues):
        disc = (x - cx * w) ** 2 + (y - cy * h) ** 2 < (0.06 * w) ** 2
        shade = np.clip(np.array(rgb)[None, :] + rng.integers(-40, 41, (int(disc.sum()), 3)), 0, 255)
        img[disc, :3] = shade.astype(np.uint8)
        img[disc, 3] = 255
    return img


def confetti(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Sand of every red and green, scattered thinly (for colour sorting)."""
    rng = np.random.default_rng(seed)
    mask = rng.random((h, w)) < 0.15
    img = np.zeros((h, w, 4), np.uint8)
    n = int(mask.sum())
    img[mask, 0] = rng.integers(0, 256, n)
    img[mask, 1] = rng.integers(0, 256, n)
    img[mask, 2] = 140
    img[mask, 3] = 255
    return img


def logo(w: int, h: int, seed: int = 0) -> np.ndarray:
    """The word "ROS" in bold sand colours, filling most of the canvas (a collect target)."""
    from PIL import Image, ImageDraw, ImageFont
    size = max(8, int(min(h * 0.55, w * 0.3)))
    canvas = Image.new("L", (w, h))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default(size=size)
    draw.text((w / 2, h / 2), "ROS", font=font, fill=255, anchor="mm", stroke_width=max(1, size // 14),
              stroke_fill=255)
    return sand(h, w, np.random.default_rng(seed), np.asarray(canvas) > 0)


def scatter(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Loose sand scattered over the whole canvas (12 % of it)."""
    rng = np.random.default_rng(seed)
    return sand(h, w, rng, rng.random((h, w)) < 0.12)


def full(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Every pixel a particle."""
    return sand(h, w, np.random.default_rng(seed), np.ones((h, w), bool))


def empty(w: int, h: int, seed: int = 0) -> np.ndarray:
    """No particles."""
    return np.zeros((h, w, 4), np.uint8)


def dense(w: int, h: int, seed: int = 0) -> np.ndarray:
    """The benchmark scene: the lower 60 % about half filled with loose sand."""
    rng = np.random.default_rng(seed)
    mask = (rng.random((h, w)) < 0.5) & (np.arange(h)[:, None] >= int(h * 0.4))
    return sand(h, w, rng, mask)


#: the hourglass's glass (a pin force holds particles of this colour)
GLASS_RGB = (150, 200, 235)


def hourglass(w: int, h: int, seed: int = 0) -> np.ndarray:
    """An hourglass of glass particles (colour :data:`GLASS_RGB`), its upper
    bulb two-thirds full of layered sand; pinned, the glass is an obstacle."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    cy, cx = (h - 1) / 2, (w - 1) / 2
    u = (y - cy) / (h * 0.46)                       # -1 at the top cap, 1 at the bottom one
    neck = max(1.5, w * 0.018)
    # walls steeper than 45° everywhere (sand slides down them), upright at the neck and the caps
    half = neck + (w * 0.4 - neck) * np.sin(np.pi / 2 * np.clip(np.abs(u), 0, 1)) ** 2
    inside = (np.abs(u) < 1) & (np.abs(x - cx) < half)
    thick = max(1, round(w / 90))
    near = ndimage.binary_dilation(inside, np.ones((2 * thick + 1, 2 * thick + 1), bool))
    glass = near & ~inside
    img = sand(h, w, rng, inside & (u > -0.85) & (u < -0.12))
    img[glass, :3] = GLASS_RGB
    img[glass, 3] = 255
    return img


BUILTINS: dict[str, Callable[..., np.ndarray]] = {
    "hourglass": hourglass,
    "pour": pour, "heap": heap, "sparks": sparks, "confetti": confetti, "logo": logo, "scatter": scatter,
    "full": full, "empty": empty, "dense": dense,
}


def builtin(name: str, w: int, h: int, seed: int = 0) -> np.ndarray:
    """A built-in image by name (see :data:`BUILTINS`)."""
    if name not in BUILTINS:
        raise ValueError(f"unknown built-in image {name!r}; known: {', '.join(sorted(BUILTINS))}")
    return BUILTINS[name](w, h, seed)


def fit_to_canvas(rgba: np.ndarray, w: int, h: int) -> np.ndarray:
    """Fit an image to a w×h canvas: scaled to fit inside it (keeping its aspect,
    nearest neighbour, so colours stay exact), centred, the rest empty.
    An image of the canvas size is returned unchanged."""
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
            return np.asarray(im.convert("RGBA"), np.uint8).copy()
        except Exception as exc:  # noqa: BLE001 - Pillow raises many kinds
            raise ValueError(f"{str(path)!r} is not a readable image ({exc})") from None


@contextmanager
def _open_checked(path: str | Path, max_pixels: int) -> Iterator:
    """The image file opened (header read, nothing decoded), or ValueError: not
    a regular readable file, not an image, or more than ``max_pixels``."""
    from PIL import Image
    check_image_file(path)
    try:
        im = Image.open(path)
    except Exception as exc:  # noqa: BLE001 - Pillow raises many kinds
        raise ValueError(f"{str(path)!r} is not a readable image ({exc})") from None
    with im:
        w, h = im.size
        if w * h > max_pixels:
            raise ValueError(f"image {str(path)!r} is {w}x{h}; at most {max_pixels} pixels are accepted")
        yield im


def check_image_file(path: str | Path) -> None:
    """ValueError unless ``path`` is a regular file this process can read,
    saying what it is instead (missing, a directory, a FIFO, a link loop…)."""
    import os
    import stat
    where = repr(str(path))
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        what = "is a broken symbolic link" if os.path.islink(path) else "does not exist"
        raise ValueError(f"image file {where} {what}") from None
    except OSError as exc:   # ELOOP, EACCES on a parent, ENAMETOOLONG...
        raise ValueError(f"image file {where} cannot be opened: {exc.strerror}") from None
    if stat.S_ISDIR(mode):
        raise ValueError(f"image file {where} is a directory; give a PNG file")
    if not stat.S_ISREG(mode):
        raise ValueError(f"image file {where} is not a regular file (a FIFO, socket or device); give a PNG file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"image file {where} is not readable by this process (permissions)")


def image_file_size(path: str | Path, max_pixels: int = MAX_PIXELS) -> tuple[int, int]:
    """(width, height) from the file's header, without decoding it; the same
    errors as :func:`read_png`, so a file that passes this almost always decodes."""
    with _open_checked(path, max_pixels) as im:
        return im.size


def resolve_image(spec: str, w: int, h: int, seed: int = 0, max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """``builtin:NAME`` or a file path (at most ``max_pixels``) → an HxWx4 image fitted to the canvas."""
    if spec.startswith("builtin:"):
        return builtin(spec[len("builtin:"):], w, h, seed)
    return fit_to_canvas(read_png(spec, max_pixels), w, h)


BACKGROUND = (24, 26, 32)


def on_background(rgba: np.ndarray, bg: tuple[int, int, int] = BACKGROUND) -> np.ndarray:
    """RGB for display: the image alpha-blended over a dark background."""
    a = rgba[..., 3:4].astype(np.float32) / 255.0
    return np.rint(rgba[..., :3] * a + np.array(bg, np.float32) * (1 - a)).astype(np.uint8)


def write_png(path: str | Path, rgba: np.ndarray) -> None:
    from PIL import Image
    Image.fromarray(rgba, "RGBA").save(path)
