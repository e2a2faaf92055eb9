"""Image files (images/files.py) read strictly: a PNG whose pixel data ends before its header's size
is refused with the shortfall (Pillow would decode the rest as black), interlaced or not, and a
16-bit grey image is scaled to 8 bits, not clipped."""

import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from pixelsand_ros.images import read_png
from pixelsand_ros.images.files import _ADAM7


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)


def _png(rgba: np.ndarray, interlaced: bool = False, keep: float = 1.0) -> bytes:
    """An RGBA8 PNG written by hand (filter 0 on every row), Adam7 if ``interlaced``; ``keep``: the
    share of its pixel data the file holds."""
    h, w = rgba.shape[:2]
    passes = _ADAM7 if interlaced else ((0, 0, 1, 1),)
    raw = b"".join(b"\x00" + row.tobytes() for x0, y0, dx, dy in passes for row in rgba[y0::dy, x0::dx]
                   if rgba[y0::dy, x0::dx].size)
    raw = raw[:int(len(raw) * keep)]
    header = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, int(interlaced))
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw)) + _chunk(b"IEND", b"")


@pytest.mark.parametrize("interlaced", [False, True])
def test_a_whole_png_reads_back_exactly(tmp_path, interlaced):
    rgba = np.random.default_rng(3).integers(0, 256, (29, 37, 4), dtype=np.uint8)
    path = tmp_path / "whole.png"
    path.write_bytes(_png(rgba, interlaced))
    assert np.array_equal(np.asarray(Image.open(path).convert("RGBA")), rgba)     # (the writer is right)
    assert np.array_equal(read_png(path), rgba)


@pytest.mark.parametrize("interlaced", [False, True])
def test_a_png_whose_data_ends_early_is_refused_with_the_shortfall(tmp_path, interlaced):
    rgba = np.full((100, 80, 4), 200, np.uint8)
    path = tmp_path / "short.png"
    path.write_bytes(_png(rgba, interlaced, keep=0.03))
    # (Pillow refuses an interlaced one itself; a plain one it would decode with black rows)
    shortfall = (r"image file is truncated" if interlaced else
                 r"pixel data ends early: \d+ of the 32100 bytes its 80x100 header needs \(about 3 of 100 rows\)")
    with pytest.raises(ValueError, match=shortfall):
        read_png(path)


def test_a_16_bit_grey_png_is_scaled_to_8_bits(tmp_path):
    grey = np.array([[0, 257, 60000, 65535]], np.uint16)
    Image.fromarray(grey).save(tmp_path / "grey16.png")
    rgba = read_png(tmp_path / "grey16.png")
    assert rgba[0, :, 0].tolist() == [0, 1, 233, 255] and (rgba[..., 3] == 255).all()
    assert (rgba[..., 0] == rgba[..., 1]).all() and (rgba[..., 1] == rgba[..., 2]).all()
