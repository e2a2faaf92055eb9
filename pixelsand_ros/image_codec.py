"""Raw image buffers ↔ RGBA canvases, as sensor_msgs/Image carries them.

ROS-free: it works on the message's fields (encoding, size, step, data), so
the node stays a thin mapping and this is testable on its own.
"""

from __future__ import annotations

import numpy as np

#: encodings the node publishes, with channels per pixel
OUTPUT_ENCODINGS = {"rgba8": 4, "rgb8": 3, "bgr8": 3, "mono8": 1}
#: encodings ~/reset_image accepts
INPUT_ENCODINGS = {"rgba8": 4, "bgra8": 4, "rgb8": 3, "bgr8": 3, "mono8": 1}


def encode_frame(rgba: np.ndarray, encoding: str) -> tuple[bytes, int]:
    """Canvas → (data, step) in ``encoding``; rows top first, no padding.

    mono8 is the luminance of particles over black (ITU-R BT.601 weights).
    """
    if encoding == "rgba8":
        out = rgba
    elif encoding == "rgb8":
        out = rgba[..., :3]
    elif encoding == "bgr8":
        out = rgba[..., 2::-1]
    elif encoding == "mono8":
        lum = rgba[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
        out = np.where(rgba[..., 3] > 0, np.rint(lum), 0).astype(np.uint8)
    else:
        raise ValueError(f"encoding must be one of {', '.join(OUTPUT_ENCODINGS)}, got {encoding!r}")
    return np.ascontiguousarray(out).tobytes(), rgba.shape[1] * OUTPUT_ENCODINGS[encoding]


def decode_image(encoding: str, width: int, height: int, step: int, data: bytes | memoryview,
                 max_pixels: int) -> np.ndarray:
    """A received image → HxWx4 uint8 RGBA, or ValueError saying what is wrong.

    Which pixels are particles: alpha > 0 for rgba8/bgra8; any non-zero
    channel for rgb8/bgr8 (black is empty); a non-zero value for mono8 (a
    grey particle).
    """
    if encoding not in INPUT_ENCODINGS:
        raise ValueError(f"encoding {encoding!r} is not accepted; use one of {', '.join(INPUT_ENCODINGS)}")
    if width <= 0 or height <= 0:
        raise ValueError(f"image is {width}x{height}; width and height must be > 0")
    if width * height > max_pixels:
        raise ValueError(f"image is {width}x{height}; at most {max_pixels} pixels are accepted")
    channels = INPUT_ENCODINGS[encoding]
    if step < width * channels:
        raise ValueError(f"step {step} is less than width*{channels} = {width * channels} for {encoding}")
    if len(data) != height * step:
        raise ValueError(f"data has {len(data)} bytes but height*step = {height * step}")
    rows = np.frombuffer(data, np.uint8).reshape(height, step)[:, :width * channels]
    px = rows.reshape(height, width, channels)
    rgba = np.zeros((height, width, 4), np.uint8)
    if encoding in ("rgba8", "rgb8"):
        rgba[..., :3] = px[..., :3]
    elif encoding in ("bgra8", "bgr8"):
        rgba[..., :3] = px[..., [2, 1, 0]]
    else:
        rgba[..., :3] = px
    if channels == 4:
        rgba[..., 3] = px[..., 3]
    else:
        rgba[..., 3] = np.where(px.any(axis=-1), 255, 0)
    rgba[rgba[..., 3] == 0] = 0
    return rgba
