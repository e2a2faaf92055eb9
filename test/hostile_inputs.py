"""Scene files a careless or hostile user could hand the CLI or the node, each made in a folder.

Every case must be refused: by the library with a SceneError naming the file, by the CLI and
the node with one line, no traceback and a failed status, quickly and without much memory. The
cases follow the classes of issue #22 (structure, numbers, special files, file targets) and go
past them. ``benchmarks/hostile_inputs.py`` times them through the CLI and the node.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

HEAD = "canvas: {width: 32, height: 24}\nimage: builtin:scatter\n"
#: one more level of aliases makes 9 times as many values: 9 levels are 387 million
BOMB_LEVELS = 9


@dataclass(frozen=True)
class Case:
    name: str
    group: str                       # the class of input, as the issue's table names them
    make: Callable[[Path], Path]     # folder → the path to give as the scene
    words: str = ""                  # what the refusal must say (besides the file's name)
    names: str = ""                  # the file the refusal must name, if not the scene file


def _write(folder: Path, name: str, text: str | bytes) -> Path:
    path = folder / name
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def alias_bomb(levels: int = BOMB_LEVELS) -> str:
    """A flow list whose last item stands for 9**levels values, in a few hundred bytes."""
    items = ["&a0 [x, x, x, x, x, x, x, x, x]"]
    items += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "[" + ", ".join(items) + "]"


#: where a bomb can sit: a key path and the YAML that puts a value there
BOMB_PLACES = {
    "gravity": "gravity: {}\n", "borders": "borders: {}\n", "canvas": "canvas: {}\n", "name": "name: {}\n",
    "image": "image: {}\n", "seed": "seed: {}\n",
    "emitter colors": "emitters: [{{rect: [0, 0, 0.1, 0.1], rate: 10, colors: {}}}]\n",
    "force vector": "forces: [{{kind: accelerate, vector: {}}}]\n",
    "region rect": "forces: [{{kind: accelerate, vector: [1, 0], region: {{rect: {}}}}}]\n",
}


def _bomb(place: str) -> Callable[[Path], Path]:
    template = BOMB_PLACES[place]
    head = HEAD if place not in ("canvas", "image") else ""
    return lambda d: _write(d, "bomb.yaml", head + template.format(alias_bomb()))


def _merge_bomb(d: Path) -> Path:
    """Mappings of mappings, the last merged (``<<``) into a force entry."""
    keys = [f"k{j}" for j in range(9)]
    levels = ["&m0 {" + ", ".join(f"{k}: 1" for k in keys) + "}"]
    levels += [f"&m{i} {{" + ", ".join(f"{k}: *m{i - 1}" for k in keys) + "}" for i in range(1, BOMB_LEVELS)]
    return _write(d, "merge.yaml", HEAD + "name: [" + ", ".join(levels[:-1]) + "]\n"
                  + f"forces: [{{<<: {levels[-1]}, kind: pin}}]\n")


def _big(text_of: Callable[[int], str], size: int) -> Callable[[Path], Path]:
    return lambda d: _write(d, "big.yaml", text_of(size))


def _huge_int(template: str, digits: int = 400) -> Callable[[Path], Path]:
    return lambda d: _write(d, "int.yaml", HEAD + template.format("9" * digits))


def _link(target: str | Callable[[Path], str], name: str = "link.yaml") -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        os.symlink(target(d) if callable(target) else target, d / name)
        return d / name
    return make


def _loop(d: Path, name: str) -> Path:
    os.symlink(d / f"{name}.b", d / name)
    os.symlink(d / name, d / f"{name}.b")
    return d / name


def _fifo(d: Path, name: str = "fifo.yaml") -> Path:
    os.mkfifo(d / name)
    return d / name


def _target(kind: str, make_target: Callable[[Path], Path]) -> Callable[[Path], Path]:
    """A scene whose image (kind "image") or collect target names what ``make_target`` makes."""
    def make(d: Path) -> Path:
        target = make_target(d).name
        text = ("canvas: {width: 32, height: 24}\n" + f"image: {target}\n" if kind == "image" else
                HEAD + f"forces: [{{kind: collect, target: {target}, strength: 100}}]\n")
        return _write(d, f"{kind}.yaml", text)
    return make


def _png_bomb(d: Path) -> Path:
    """A PNG of a few hundred bytes whose header says 100000x100000 pixels."""
    import struct
    import zlib

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))
    ihdr = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 6, 0, 0, 0)
    idat = chunk(b"IDAT", zlib.compress(b"\0" * 1000))
    return _write(d, "bomb.png", b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + idat + chunk(b"IEND", b""))


def _truncated_png(d: Path) -> Path:
    from pixelsand_ros.images import builtin, write_png
    write_png(d / "whole.png", builtin("logo", 64, 48))
    return _write(d, "cut.png", (d / "whole.png").read_bytes()[:80])


CASES: list[Case] = [
    *(Case(f"alias bomb in {p}", "alias bomb", _bomb(p), "values") for p in BOMB_PLACES),
    Case("alias bomb through a merge key", "alias bomb", _merge_bomb, "values"),
    Case("30 MB comment", "oversized file", _big(lambda n: HEAD + "#" + "x" * n + "\n", 30 * 2**20), "bytes"),
    Case("30 MB name", "oversized file", _big(lambda n: HEAD + "name: " + "x" * n + "\n", 30 * 2**20), "bytes"),
    Case("50 MB of explosions", "oversized file",
         _big(lambda n: HEAD + "explosions:\n" + "  - {at: 1, x: 0.5, y: 0.5, strength: 9, radius: 0.1}\n"
              * (n // 56), 50 * 2**20), "bytes"),
    Case("20000-deep brackets", "deep nesting", lambda d: _write(d, "deep.yaml", "gravity: " + "[" * 20000
                                                                  + "]" * 20000 + "\n"), "nest"),
    Case("20000-deep block lists", "deep nesting", lambda d: _write(d, "deep.yaml", "forces:\n" + "- " * 20000
                                                                     + "x\n"), "nested"),
    Case("700-deep block maps", "deep nesting", lambda d: _write(d, "deep.yaml", "".join(
        f"{'  ' * i}k{i}:\n" for i in range(700)) + "  " * 700 + "v\n"), "nested"),
    Case("400-digit integer in gravity", "huge number", _huge_int("gravity: [0, {}]\n"), "finite"),
    Case("400-digit integer in max_speed", "huge number", _huge_int("max_speed: {}\n"), "finite"),
    Case("400-digit integer in an emitter's rate", "huge number",
         _huge_int("emitters: [{{rect: [0, 0, 0.1, 0.1], rate: {}}}]\n"), "finite"),
    Case("400-digit integer in a force's strength", "huge number",
         _huge_int("forces: [{{kind: color_sort, strength: {}}}]\n"), "finite"),
    Case("400-digit integer in an explosion's x", "huge number",
         _huge_int("explosions: [{{at: 1, x: {}, y: 0.5, strength: 9, radius: 0.1}}]\n"), "finite"),
    Case("5000-digit integer", "huge number", _huge_int("seed: {}\n", 5000), "digits"),
    Case("1e400 as a float", "huge number", lambda d: _write(d, "inf.yaml", HEAD + "max_speed: 1e400\n"),
         "finite"),
    Case("a symbolic link loop as the scene", "special file", lambda d: _loop(d, "loop.yaml"), "loop"),
    Case("/dev/zero as the scene", "special file", _link("/dev/zero"), "not a regular file"),
    Case("/dev/urandom as the scene", "special file", _link("/dev/urandom"), "not a regular file"),
    Case("a FIFO as the scene", "special file", _fifo, "not a regular file"),
    Case("a directory as the scene", "special file", lambda d: (d / "dir.yaml").mkdir() or d / "dir.yaml",
         "directory"),
    Case("/proc/self/environ as the scene", "special file", _link("/proc/self/environ"), "kernel"),
    Case("a missing scene", "special file", lambda d: d / "missing.yaml", "does not exist"),
    Case("a broken link as the scene", "special file", _link(lambda d: str(d / "gone.yaml")), "broken"),
    Case("binary bytes", "not a scene", lambda d: _write(d, "bin.yaml", bytes(range(256)) * 4), "UTF-8"),
    Case("a Python tag", "not a scene", lambda d: _write(d, "tag.yaml", HEAD + "name: !!python/object/apply:"
                                                          "os.system ['touch pwned']\n"), "tag"),
    Case("two documents", "not a scene", lambda d: _write(d, "two.yaml", HEAD + "---\n" + HEAD),
         "single document"),
    Case("a 100 kB key", "not a scene", lambda d: _write(d, "key.yaml", HEAD + "k" * 100_000 + ": 1\n"),
         "valid YAML"),
    Case("a 100 kB quoted key", "not a scene", lambda d: _write(d, "key.yaml", HEAD + "? " + "k" * 100_000
                                                                 + "\n: 1\n"), "unknown key"),
    *(Case(f"a symbolic link loop as {k}", "file target", _target(k, lambda d: _loop(d, "loop.png")), "loop")
      for k in ("image", "collect")),
    *(Case(f"/dev/zero as {k}", "file target", _target(k, lambda d: _link("/dev/zero", "zero.png")(d)),
           "not a regular file") for k in ("image", "collect")),
    *(Case(f"a FIFO as {k}", "file target", _target(k, lambda d: _fifo(d, "fifo.png")), "not a regular file")
      for k in ("image", "collect")),
    *(Case(f"/proc/self/mem as {k}", "file target", _target(k, lambda d: _link("/proc/self/mem", "mem.png")(d)),
           "kernel") for k in ("image", "collect")),
    *(Case(f"a 100000x100000 PNG as {k}", "file target", _target(k, _png_bomb), "pixels")
      for k in ("image", "collect")),
    *(Case(f"a truncated PNG as {k}", "file target", _target(k, _truncated_png), "truncated", "cut.png")
      for k in ("image", "collect")),   # (its header is whole: it fails as it is decoded, naming the image)
]

BY_NAME = {c.name: c for c in CASES}
#: one case of each class, for the (slower) runs through the CLI and the node
SAMPLE = {next(c.name for c in CASES if c.group == g) for g in dict.fromkeys(c.group for c in CASES)}


def sampled(names) -> list:
    """pytest params of case names: those in SAMPLE as they are, the rest marked slow."""
    return [pytest.param(n, marks=() if n in SAMPLE else pytest.mark.slow) for n in names]


def named_file(case: Case, path: Path) -> str:
    """The file name a refusal of ``case`` (made at ``path``) must show."""
    return case.names or path.name


def make_all(root: Path) -> dict[str, Path]:
    """Every case's file, each in a folder of its own under ``root``: name → path."""
    out = {}
    for i, case in enumerate(CASES):
        (root / str(i)).mkdir()
        out[case.name] = case.make(root / str(i))
    return out
