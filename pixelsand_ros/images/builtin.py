"""Built-in images: sand poured, heaped, scattered, the hourglass, the logo;
generated for any canvas size from a seed."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..validate import check_int, check_size, shown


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


def dunes(w: int, h: int, seed: int = 0) -> np.ndarray:
    """A low landscape of rolling dunes along the floor (10 to 22 % of the height): ground to pour
    onto that settles within a few hundred steps."""
    rng = np.random.default_rng(seed)
    x = np.arange(w)[None, :] / max(w, 1)
    y = np.arange(h)[:, None]
    phase = rng.uniform(0, 2 * np.pi, 2)
    depth = 0.16 + 0.04 * np.sin(2 * np.pi * 1.5 * x + phase[0]) + 0.02 * np.sin(2 * np.pi * 4.0 * x + phase[1])
    return sand(h, w, rng, y >= h * (1 - depth))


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
    # a neck 4 px wide at 180 px: narrow enough that the sand left on the glass near the end
    # still feeds it as fast as it lets sand through, so the flow stays steady until it is empty
    neck = max(1.5, w * 0.012)
    # walls steeper than 45° everywhere (sand slides down them), upright at the neck and the caps
    half = neck + (w * 0.4 - neck) * np.sin(np.pi / 2 * np.clip(np.abs(u), 0, 1)) ** 2
    inside = (np.abs(u) < 1) & (np.abs(x - cx) < half)
    thick = max(1, round(w / 90))
    from scipy import ndimage    # (here: scipy.ndimage takes a start ~0.1 s to import, and most scenes need none)
    near = ndimage.binary_dilation(inside, np.ones((2 * thick + 1, 2 * thick + 1), bool))
    glass = near & ~inside
    img = sand(h, w, rng, inside & (u > -0.85) & (u < -0.12))
    img[glass, :3] = GLASS_RGB
    img[glass, 3] = 255
    return img


def sandbox(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Walls for a sandbox (as ``walls:``, opaque = wall): a sloped bank on the left, a low kerb
    and a post on the right, a shelf up on the left, each a few pixels thick."""
    y, x = np.mgrid[0:h, 0:w]
    t = max(2, round(h / 60))
    bank = (x < w * 0.16) & (y > h - 1 - (w * 0.16 - x) * 0.9)
    kerb = (np.abs(x - w * 0.82) < t) & (y > h * 0.82)
    post = (np.abs(x - w * 0.93) < t) & (y > h * 0.55)
    shelf = (np.abs(y - h * 0.35) < t / 2 + 0.5) & (x > w * 0.05) & (x < w * 0.3)
    img = np.zeros((h, w, 4), np.uint8)
    img[bank | kerb | post | shelf] = (110, 112, 128, 255)
    return img


BUILTINS: dict[str, Callable[..., np.ndarray]] = {
    "hourglass": hourglass, "dunes": dunes, "sandbox": sandbox,
    "pour": pour, "heap": heap, "sparks": sparks, "confetti": confetti, "logo": logo, "scatter": scatter,
    "full": full, "empty": empty, "dense": dense,
}


def builtin(name: str, w: int, h: int, seed: int = 0) -> np.ndarray:
    """A built-in image by name (see :data:`BUILTINS`)."""
    if not isinstance(name, str) or name not in BUILTINS:
        raise ValueError(f"unknown built-in image {shown(name)}; known: {', '.join(sorted(BUILTINS))}")
    w, h = check_size("a built-in image", w, h)
    return BUILTINS[name](w, h, check_int("seed", seed, 0, 2**63 - 1))
