"""Finding the installed shaders/ and config/ folders.

They live in ``share/pixelsand_ros`` of a pip or colcon install and beside the
package in a source checkout; the first of these that exists is used.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

PACKAGE = "pixelsand_ros"
_PACKAGE_DIR = Path(__file__).resolve().parent


def _candidates() -> list[Path]:
    found = []
    if os.environ.get("PIXELSAND_SHARE"):
        found.append(Path(os.environ["PIXELSAND_SHARE"]))
    found.append(_PACKAGE_DIR.parent)  # source checkout or editable install
    # <prefix>/lib/pythonX.Y/site-packages/pixelsand_ros → <prefix>/share/pixelsand_ros
    for parent in _PACKAGE_DIR.parents:
        found.append(parent / "share" / PACKAGE)
    try:  # colcon / ROS install: the ament index knows the share folder
        from ament_index_python.packages import get_package_share_directory
        found.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # noqa: BLE001 - not installed, or not on the index
        pass
    return found


@lru_cache(maxsize=None)
def share_dir() -> Path:
    """The folder that holds ``shaders/`` and ``config/``."""
    for candidate in _candidates():
        if (candidate / "shaders" / "common.glsl").is_file():
            return candidate
    raise FileNotFoundError(
        "pixelsand_ros: cannot find its shaders/ folder; looked in "
        + ", ".join(str(c) for c in _candidates())
        + ". Reinstall the package or set PIXELSAND_SHARE.")


def shader_path(name: str) -> Path:
    return share_dir() / "shaders" / name


def config_path(name: str) -> Path:
    return share_dir() / "config" / name
