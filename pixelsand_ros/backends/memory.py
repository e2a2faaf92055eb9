"""Whether a canvas fits in memory, asked before anything of its size is allocated.

A huge canvas (16384² is within the size range) used to start allocating and end in a
MemoryError gigabytes later. Each backend's memory grows with the canvas area, so a copy of
it built at a small size, with the same configuration otherwise, tells what the full one will
take (its :meth:`memory_bytes` per pixel; the per-row parts make the small copy's figure a
slight over-estimate).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Callable

from ..config import SimConfig

#: canvases up to this side are measured as they are; larger ones from a copy this size
PROBE_SIDE = 256
GIB = 2**30


def estimate(cfg: SimConfig, make: Callable[[SimConfig], object]) -> int:
    """Bytes the backend ``make(cfg)`` would hold, from a copy of it no larger than PROBE_SIDE²."""
    w, h = min(cfg.width, PROBE_SIDE), min(cfg.height, PROBE_SIDE)
    probe = make(replace(cfg, width=w, height=h))
    try:
        per_pixel = probe.memory_bytes() / (w * h)
    finally:
        probe.close()
    return int(per_pixel * cfg.width * cfg.height)


def _cgroup_room() -> int | None:
    """What this process's cgroup (v2, then v1) still lets it take, where it sets a limit."""
    for limit, usage in (("memory.max", "memory.current"),
                         ("memory/memory.limit_in_bytes", "memory/memory.usage_in_bytes")):
        try:
            text = (Path("/sys/fs/cgroup") / limit).read_text().strip()
            if text == "max" or int(text) >= 2**60:
                return None
            return int(text) - int((Path("/sys/fs/cgroup") / usage).read_text())
        except (OSError, ValueError):
            continue
    return None


def available() -> int | None:
    """Bytes this process can take now without swapping: MemAvailable, and a cgroup's limit where
    lower (None where neither can be read)."""
    room = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                room.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    cgroup = _cgroup_room()
    if cgroup is not None:
        room.append(cgroup)
    if not room and hasattr(os, "sysconf"):
        try:
            room.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (OSError, ValueError):
            pass
    return min(room) if room else None


def shown_size(size: float) -> str:
    """Bytes as people read them: GiB, or MiB below one GiB."""
    return f"{size / GIB:.1f} GiB" if size >= GIB else f"{size / 2**20:.1f} MiB"


def check(cfg: SimConfig, needs: dict[str, int]) -> None:
    """ValueError, before anything of the canvas's size exists, if the backends ``needs`` names
    (name → bytes, all held at once) take more than ``cfg.max_memory`` or, where that is 0, than
    the machine has available."""
    total = sum(needs.values())
    if cfg.max_memory > 0:
        limit, what, fix = cfg.max_memory * GIB, f"max_memory is {cfg.max_memory:g} GiB", "raise max_memory"
    else:
        limit = available()
        if limit is None:
            return
        what, fix = f"this machine has {shown_size(limit)} available", "free memory"
    if total > limit:
        parts = ", ".join(f"{name} {shown_size(size)}" for name, size in needs.items())
        raise ValueError(f"a {cfg.width}x{cfg.height} {cfg.precision} canvas needs about {shown_size(total)} "
                         f"({parts}) and {what}; make it smaller or {fix}")
