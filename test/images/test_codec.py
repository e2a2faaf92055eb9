"""Received images: CDR parsing without rclpy's conversion, and decoding only
what fitting to the canvas keeps."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from pixelsand_ros.images.codec import INPUT_ENCODINGS, decode_image, parse_image_cdr  # noqa: E402
from pixelsand_ros.images import fit_to_canvas  # noqa: E402


@pytest.mark.parametrize("frame_id,encoding,w,h,channels", [
    ("", "rgba8", 3, 2, 4), ("abc", "rgb8", 5, 3, 3), ("frame_12", "mono8", 7, 1, 1), ("x" * 13, "yuv422", 0, 0, 2)])
def test_parse_reads_what_rclpy_serializes(frame_id, encoding, w, h, channels):
    data = np.arange(w * h * channels, dtype=np.uint8).tobytes()
    msg = Image(height=h, width=w, encoding=encoding, step=w * channels, data=data)
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame_id, -5, 77
    parsed = parse_image_cdr(serialize_message(msg))
    assert parsed[:4] == (encoding, w, h, w * channels) and bytes(parsed[4]) == data


@pytest.mark.parametrize("raw", [b"", b"\x00\x01\x00\x00", b"\x07\x07\x00\x00" + bytes(40),
                                 serialize_message(Image(height=2, width=2, data=bytes(16)))[:-3]],
                         ids=["empty", "header only", "unknown encapsulation", "truncated"])   # (CDR padding is
                                                                                               # not zeroed)
def test_parse_refuses_what_is_not_an_image(raw):
    with pytest.raises(ValueError, match="sensor_msgs/msg/Image"):
        parse_image_cdr(raw)


@pytest.mark.parametrize("encoding", sorted(INPUT_ENCODINGS))
@pytest.mark.parametrize("size", [(80, 60), (7, 300), (320, 240), (1000, 3)])
def test_decoding_what_fits_equals_fitting_what_is_decoded(encoding, size):
    w, h = size
    channels = INPUT_ENCODINGS[encoding]
    step = w * channels + 3
    data = np.random.default_rng(w).integers(0, 256, h * step, dtype=np.uint8)
    data[::5] = 0
    whole = fit_to_canvas(decode_image(encoding, w, h, step, data.tobytes(), 10**8), 160, 120)
    np.testing.assert_array_equal(decode_image(encoding, w, h, step, data.tobytes(), 10**8, fit=(160, 120)), whole)
