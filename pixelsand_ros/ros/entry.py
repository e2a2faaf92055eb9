"""What ``pixelsand_node`` (``ros2 run pixelsand_ros pixelsand_node``) runs.

SIGINT and SIGTERM are taken first, before rclpy, numpy or GL are imported (a second or more):
until the node exists there is nothing to shut down, so a signal then ends the process at once
with status 0 and no traceback. :func:`pixelsand_ros.ros.node.main` takes them over from there.
"""

from __future__ import annotations

import os
import signal
import sys


def _leave(_signum, _frame) -> None:
    os._exit(0)


def main(args: list[str] | None = None) -> int:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _leave)
    from .node import main as run
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
