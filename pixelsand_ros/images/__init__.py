"""Images in and out: the built-in images, image files, the sensor_msgs/Image
codec and MCAP recordings. ROS-free.

The names here are the public ones (``pixelsand_ros.images.builtin(name, w,
h)``); :mod:`.codec` and :mod:`.recording` are imported where they are used.
"""

from .builtin import BUILTINS, GLASS_RGB, builtin, sand, scatter
from .files import (fit_indices, fit_to_canvas, image_file_size, on_background, read_png,
                    resolve_image, write_png)

__all__ = ["BUILTINS", "GLASS_RGB", "builtin", "fit_indices", "fit_to_canvas",
           "image_file_size", "on_background", "read_png", "resolve_image", "sand", "scatter", "write_png"]
