"""The one checked open for every file a user names: scene files, images, collect targets.

A scene directory may hold anything its writer put there: a link to /dev/zero, a FIFO, a
symbolic link loop, a file of the kernel's, a file far larger than any scene. Each is refused
here with a :class:`ValueError` that says what the path is instead, before a byte is read; a
file is checked again on its open descriptor (a path swapped for a FIFO between the two checks
is still refused), opened without blocking, and read no further than the limit.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO

from .validate import check_path, shown_path

#: kernel file systems: their files say they are regular but are not files a user wrote
KERNEL_DIRS = ("/proc/", "/sys/")


def _refuse(what: str, path: str | Path, reason: str) -> ValueError:
    return ValueError(f"{what} {shown_path(path)} {reason}")


def _check_mode(what: str, path: str | Path, mode: int) -> None:
    if stat.S_ISDIR(mode):
        raise _refuse(what, path, "is a directory")
    if not stat.S_ISREG(mode):
        raise _refuse(what, path, "is not a regular file (a FIFO, socket or device)")


def _check_path(what: str, path: str | Path) -> None:
    """What ``path`` names, from its metadata only (nothing is opened)."""
    check_path(what, path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise _refuse(what, path, "is a broken symbolic link" if os.path.islink(path) else "does not exist") from None
    except OSError as exc:
        reason = ("is a symbolic link loop" if exc.errno == errno.ELOOP else
                  "has a name too long for the file system" if exc.errno == errno.ENAMETOOLONG else
                  f"cannot be opened: {exc.strerror}")
        raise _refuse(what, path, reason) from None
    _check_mode(what, path, mode)
    real = os.path.realpath(path)
    if real.startswith(KERNEL_DIRS):
        raise _refuse(what, path, f"is a file of the kernel ({real})")


def open_user_file(path: str | Path, what: str, max_bytes: int) -> BinaryIO:
    """``path`` opened for reading, or ValueError naming the path and what it is instead.

    Parameters
    ----------
    path
        The file a user named.
    what
        What it should be, for the message ("scene file", "image file").
    max_bytes
        Larger files are refused.
    """
    _check_path(what, path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except PermissionError:
        raise _refuse(what, path, "is not readable by this process (permissions)") from None
    except OSError as exc:
        raise _refuse(what, path, f"cannot be opened: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        _check_mode(what, path, st.st_mode)
        if st.st_size > max_bytes:
            raise _refuse(what, path, f"is {st.st_size} bytes; at most {max_bytes} are accepted")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_user_file(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of ``path`` (see :func:`open_user_file`), at most ``max_bytes`` of them: a file
    that grows past the limit while it is read is refused too."""
    with open_user_file(path, what, max_bytes) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as exc:
            raise _refuse(what, path, f"cannot be read: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise _refuse(what, path, f"is more than {max_bytes} bytes; at most {max_bytes} are accepted")
    return data
