"""Raw image buffers ↔ RGBA canvases, as sensor_msgs/Image carries them.

ROS-free: it works on the message's fields (encoding, size, step, data), so
the node stays a thin mapping and this is testable on its own.
"""

from __future__ import annotations

import numpy as np

from ..validate import check_rgba, check_size, is_int, shown
from .files import fit_indices

#: encodings the node publishes, with channels per pixel
OUTPUT_ENCODINGS = {"rgba8": 4, "rgb8": 3, "bgr8": 3, "mono8": 1}
#: encodings ~/reset_image accepts
INPUT_ENCODINGS = {"rgba8": 4, "bgra8": 4, "rgb8": 3, "bgr8": 3, "mono8": 1}


#: the RGBA channels the 3-channel encodings carry, in their order
CHANNELS = {"rgb8": (0, 1, 2), "bgr8": (2, 1, 0)}
#: mono8's luminance weights of r, g, b (ITU-R BT.601)
LUMA = np.array([0.299, 0.587, 0.114], np.float32)


def encode_into(rgba: np.ndarray, encoding: str, out) -> None:
    """Write the canvas (HxWx4) in ``encoding`` into ``out``, a writable buffer of exactly
    H·W·channels bytes (a message's data array: no copy in between); rows top first, no padding.

    mono8 is the luminance of particles over black.
    """
    size = frame_bytes(rgba, encoding)
    try:
        target = np.frombuffer(out, np.uint8)
    except (TypeError, ValueError):
        raise ValueError(f"the frame goes into a writable bytes-like buffer, got {shown(out)}") from None
    if not target.flags.writeable:
        raise ValueError("the frame goes into a writable buffer, got a read-only one")
    if target.size != size:
        raise ValueError(f"the buffer holds {target.size} bytes, not the {encoding} frame's "
                         f"{rgba.shape[0]}·{rgba.shape[1]}·{OUTPUT_ENCODINGS[encoding]}")
    source = rgba.reshape(-1, 4)
    if encoding == "rgba8":
        target[:] = source.reshape(-1)
    elif encoding == "mono8":
        lum = source[:, :3].astype(np.float32) @ LUMA
        target[:] = np.where(source[:, 3] > 0, np.rint(lum), 0)
    else:
        pixels = target.reshape(-1, 3)
        for i, c in enumerate(CHANNELS[encoding]):    # a channel at a time: numpy copies 3-byte pixels one by
            pixels[:, i] = source[:, c]               # one (16 ms at 1920×1080), three strided channels in 2 ms


def encode_frame(rgba: np.ndarray, encoding: str) -> tuple[bytes, int]:
    """Canvas → (data, step) in ``encoding``, as :func:`encode_into` writes it."""
    out = bytearray(frame_bytes(rgba, encoding))
    encode_into(rgba, encoding, out)
    return bytes(out), rgba.shape[1] * OUTPUT_ENCODINGS[encoding]


def frame_bytes(rgba: np.ndarray, encoding: str) -> int:
    """The size of the canvas's frame in ``encoding``; ValueError for a canvas that is not HxWx4
    uint8 or an encoding not published."""
    check_rgba("the canvas", rgba)
    if not isinstance(encoding, str) or encoding not in OUTPUT_ENCODINGS:
        raise ValueError(f"encoding must be one of {', '.join(OUTPUT_ENCODINGS)}, got {shown(encoding)}")
    return rgba.shape[0] * rgba.shape[1] * OUTPUT_ENCODINGS[encoding]


def check_image_fields(encoding: str, width: int, height: int, step: int, data_len: int, max_pixels: int) -> None:
    """ValueError unless a received image's fields are consistent and accepted
    (cheap: looks at no pixel)."""
    if not isinstance(encoding, str) or encoding not in INPUT_ENCODINGS:
        raise ValueError(f"encoding {shown(encoding)} is not accepted; use one of {', '.join(INPUT_ENCODINGS)}")
    if not all(is_int(v) for v in (width, height, step, data_len, max_pixels)):
        raise ValueError(f"width, height and step must be integers, got {shown((width, height, step))}")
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
                 max_pixels: int, fit: tuple[int, int] | None = None) -> np.ndarray:
    """A received image → HxWx4 uint8 RGBA, or ValueError saying what is wrong.

    Which pixels are particles: alpha > 0 for rgba8/bgra8; any non-zero
    channel for rgb8/bgr8 (black is empty); a non-zero value for mono8 (a
    grey particle). With ``fit`` (w, h) the result is the image fitted to a
    w×h canvas (:func:`pixelsand_ros.images.fit_to_canvas`), and only the
    pixels that fit keeps are decoded: a huge image costs what the canvas does.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"data must be bytes, got {shown(data)}")
    check_image_fields(encoding, width, height, step, len(data), max_pixels)
    channels = INPUT_ENCODINGS[encoding]
    rows = np.frombuffer(data, np.uint8).reshape(height, step)
    if fit is None:
        return _to_rgba(rows[:, :width * channels].reshape(height, width, channels), encoding)
    if not (isinstance(fit, (tuple, list)) and len(fit) == 2):
        raise ValueError(f"fit must be a canvas size (width, height), got {shown(fit)}")
    ys, xs, (x0, y0) = fit_indices(width, height, *check_size("fit", *fit))
    picked = rows[ys][:, :width * channels].reshape(len(ys), width, channels)[:, xs]
    out = np.zeros((fit[1], fit[0], 4), np.uint8)
    out[y0:y0 + len(ys), x0:x0 + len(xs)] = _to_rgba(picked, encoding)
    return out


def _to_rgba(px: np.ndarray, encoding: str) -> np.ndarray:
    """Pixels of ``encoding`` (HxWxchannels) as RGBA, 0 where empty."""
    channels = INPUT_ENCODINGS[encoding]
    rgba = np.zeros(px.shape[:2] + (4,), np.uint8)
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
        raise ValueError(f"encoding must be one of {', '.join(PNG_FORMATS)}, got {shown(encoding)}")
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


def parse_image_cdr(raw: bytes | memoryview) -> tuple[str, int, int, int, memoryview]:
    """(encoding, width, height, step, data) of a serialized sensor_msgs/msg/Image
    (CDR, as a raw ROS 2 subscription hands it over), without copying the pixels.

    The node takes ~/reset_image serialized and parses it here, off the
    executor thread: rclpy's own conversion of a large image to a Python message
    holds the executor (about 2.3 s for 8192x8192 rgba8 here).
    """
    import struct
    view = memoryview(raw).cast("B")
    if len(view) < 4 or view[0] != 0 or view[1] not in (0, 1):
        raise ValueError("not a CDR-serialized sensor_msgs/msg/Image (bad encapsulation header)")
    order = "<" if view[1] == 1 else ">"
    body = view[4:]
    pos = 0

    def take(fmt: str) -> int:
        nonlocal pos
        size = struct.calcsize(fmt)
        pos = (pos + size - 1) // size * size          # CDR aligns a primitive to its size
        if pos + size > len(body):
            raise ValueError("truncated sensor_msgs/msg/Image")
        (value,), pos = struct.unpack_from(order + fmt, body, pos), pos + size
        return value

    def sequence() -> memoryview:
        nonlocal pos
        n = take("I")
        if pos + n > len(body):
            raise ValueError("truncated sensor_msgs/msg/Image")
        out, pos = body[pos:pos + n], pos + n
        return out

    take("i"), take("I")                 # header.stamp
    sequence()                           # header.frame_id
    height, width = take("I"), take("I")
    encoding = bytes(sequence()).rstrip(b"\0").decode("utf-8", "replace")
    take("B")                            # is_bigendian
    step = take("I")
    return encoding, width, height, step, sequence()
