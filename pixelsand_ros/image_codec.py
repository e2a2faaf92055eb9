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


def check_image_fields(encoding: str, width: int, height: int, step: int, data_len: int, max_pixels: int) -> None:
    """ValueError unless a received image's fields are consistent and accepted
    (cheap: looks at no pixel)."""
    if encoding not in INPUT_ENCODINGS:
        raise ValueError(f"encoding {encoding!r} is not accepted; use one of {', '.join(INPUT_ENCODINGS)}")
    if width <= 0 or height <= 0:
        raise ValueError(f"image is {width}x{height}; width and height must be > 0")
    if width * height > max_pixels:
        raise ValueError(f"image is {width}x{height}; at most {max_pixels} pixels are accepted")
    channels = INPUT_ENCODINGS[encoding]
    if step < width * channels:
        raise ValueError(f"step {step} is less than width*{channels} = {width * channels} for {encoding}")
    if data_len != height * step:
        raise ValueError(f"data has {data_len} bytes but height*step = {height * step}")


def decode_image(encoding: str, width: int, height: int, step: int, data: bytes | memoryview,
                 max_pixels: int) -> np.ndarray:
    """A received image → HxWx4 uint8 RGBA, or ValueError saying what is wrong.

    Which pixels are particles: alpha > 0 for rgba8/bgra8; any non-zero
    channel for rgb8/bgr8 (black is empty); a non-zero value for mono8 (a
    grey particle).
    """
    check_image_fields(encoding, width, height, step, len(data), max_pixels)
    channels = INPUT_ENCODINGS[encoding]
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


#: the ``format`` of a PNG CompressedImage per encoding, as compressed_image_transport writes it
#: ("<encoding>; png compressed <channel order as OpenCV decodes it>"), so its subscriber, image_transport's
#: republish and Foxglove decode it; rgba8 keeps its alpha (OpenCV decodes a 4-channel PNG as bgra8)
PNG_FORMATS = {"rgba8": "rgba8; png compressed bgra8", "rgb8": "rgb8; png compressed bgr8",
               "bgr8": "bgr8; png compressed bgr8", "mono8": "mono8; png compressed "}
#: zlib level, compressed_image_transport's default png_level
PNG_LEVEL = 3


def encode_png(rgba: np.ndarray, encoding: str, level: int = PNG_LEVEL) -> tuple[bytes, str]:
    """A shown canvas (HxWx4) as a lossless PNG of what ``encoding`` carries
    (alpha only for rgba8), with the CompressedImage ``format`` string."""
    import io

    from PIL import Image
    if encoding not in PNG_FORMATS:
        raise ValueError(f"encoding must be one of {', '.join(PNG_FORMATS)}, got {encoding!r}")
    if encoding == "mono8":
        data, _ = encode_frame(rgba, "mono8")
        picture = Image.frombuffer("L", (rgba.shape[1], rgba.shape[0]), data, "raw", "L", 0, 1)
    elif encoding == "rgba8":
        picture = Image.fromarray(np.ascontiguousarray(rgba), "RGBA")
    else:   # PNG holds RGB; the format string tells the decoder the channel order wanted
        picture = Image.fromarray(np.ascontiguousarray(rgba[..., :3]), "RGB")
    out = io.BytesIO()
    picture.save(out, "PNG", compress_level=level)
    return out.getvalue(), PNG_FORMATS[encoding]
