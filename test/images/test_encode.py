"""Frames in the published encodings, written straight into a message's buffer."""

from __future__ import annotations

import array

import numpy as np
import pytest

from pixelsand_ros.images.codec import OUTPUT_ENCODINGS, encode_frame, encode_into


def _canvas(h: int, w: int) -> np.ndarray:
    rgba = np.random.default_rng(h * 1000 + w).integers(0, 256, (h, w, 4), dtype=np.uint8)
    rgba[..., 3][rgba[..., 3] < 90] = 0     # empty pixels among the particles
    return rgba


def _expected(rgba: np.ndarray, encoding: str) -> np.ndarray:
    """Each encoding as plain slicing makes it (what a subscriber reads back)."""
    if encoding == "mono8":
        lum = rgba[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
        return np.where(rgba[..., 3] > 0, np.rint(lum), 0).astype(np.uint8)
    return {"rgba8": rgba, "rgb8": rgba[..., :3], "bgr8": rgba[..., 2::-1]}[encoding]


@pytest.mark.parametrize("encoding", sorted(OUTPUT_ENCODINGS))
@pytest.mark.parametrize("shape", [(1, 1), (3, 7), (61, 33), (1080, 1920)])
def test_a_frame_written_into_a_message_buffer_is_the_encoding_of_the_canvas(encoding, shape):
    rgba = _canvas(*shape)
    buffer = array.array("B", bytes(shape[0] * shape[1] * OUTPUT_ENCODINGS[encoding]))
    encode_into(rgba, encoding, buffer)
    expected = np.ascontiguousarray(_expected(rgba, encoding)).tobytes()
    assert buffer.tobytes() == expected
    assert encode_frame(rgba, encoding) == (expected, shape[1] * OUTPUT_ENCODINGS[encoding])


def test_a_view_of_a_larger_canvas_is_encoded_as_its_own_pixels():
    rgba = _canvas(40, 50)[5:25, 10:40]       # not contiguous
    buffer = bytearray(20 * 30 * 3)
    encode_into(rgba, "bgr8", buffer)
    assert bytes(buffer) == np.ascontiguousarray(rgba[..., 2::-1]).tobytes()


@pytest.mark.parametrize("size,encoding,match", [(20 * 30 * 4, "rgb8", "holds 2400 bytes, not the rgb8"),
                                                  (20 * 30 * 3 - 1, "rgb8", "holds 1799 bytes"),
                                                  (20 * 30 * 3, "yuv422", "encoding must be one of")])
def test_a_buffer_of_another_size_or_an_unknown_encoding_is_refused_and_left_as_it_was(size, encoding, match):
    buffer = bytearray(b"\x07" * size)
    with pytest.raises(ValueError, match=match):
        encode_into(_canvas(20, 30), encoding, buffer)
    assert buffer == bytearray(b"\x07" * size)
