"""Scene YAML, read within bounds: YAML 1.2 numbers and booleans, and no input that can hang,
exhaust memory or overflow the stack.

A YAML file of a few hundred bytes can hold aliases that expand to billions of values, and a
few kilobytes can nest deeper than Python's stack. Before a node is built, the event stream
(libyaml's parser where PyYAML has it, which neither recurses nor expands aliases) is checked:
at most :data:`MAX_DEPTH` levels of nesting and :data:`MAX_VALUES` values once every alias is
expanded. Only then is the document composed and constructed. Refusals say where (line and key
path) and what is accepted, as :class:`YamlError` (a ValueError).
"""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml import events

from .user_files import read_user_file
from .validate import shown_path

#: nesting levels (mappings and lists) a scene may use; the schema needs 4
MAX_DEPTH = 32
#: values (scalars, lists and mappings, each alias counted as what it stands for) in a scene
MAX_VALUES = 20_000
#: digits an integer literal may have (more cannot be a number any setting accepts)
MAX_INT_DIGITS = 400

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)   # (libyaml: C speed; PyYAML alone: the same rules)


class YamlError(ValueError):
    """YAML that cannot be read within the bounds, or is not YAML."""


class _Yaml12Loader(_Base):
    """PyYAML's safe loader with YAML 1.2 core-schema scalars: ``1e3`` and
    ``1.0e30`` are numbers (YAML 1.1 reads them as strings), ``yes``/``on`` are
    strings, not booleans."""


def _yaml12_resolvers() -> None:
    resolvers = {k: [(tag, rx) for tag, rx in v if tag not in (
        "tag:yaml.org,2002:bool", "tag:yaml.org,2002:float", "tag:yaml.org,2002:int")]
        for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    _Yaml12Loader.yaml_implicit_resolvers = resolvers
    core = (("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
            ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
            ("tag:yaml.org,2002:float", r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                                        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", "-+0123456789."))
    for tag, rx, first in core:
        _Yaml12Loader.add_implicit_resolver(tag, re.compile(rx), list(first))


def _construct_int(loader: yaml.SafeLoader, node: yaml.Node) -> int:
    text = loader.construct_scalar(node)
    if len(text) > MAX_INT_DIGITS:
        raise yaml.constructor.ConstructorError(None, None, f"an integer of {len(text)} digits (at most "
                                                f"{MAX_INT_DIGITS})", node.start_mark)
    return int(text, 0) if text.startswith(("0o", "0x")) else int(text)


_yaml12_resolvers()
_Yaml12Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


class _Open:
    """A list or mapping being read: its anchor, its size so far (itself and what it holds), the
    items it has finished and, for a mapping, the key now being read."""

    def __init__(self, event) -> None:
        self.anchor = event.anchor
        self.mapping = isinstance(event, events.MappingStartEvent)
        self.size, self.items, self.key = 1, 0, "?"
        self.seen: dict[str, int] = {}      # a mapping's keys so far → the line each is on

    def where(self) -> str:
        return f".{self.key}" if self.mapping else f"[{self.items}]"


class _Bounds:
    """Follows the event stream: the nesting depth, the size of the document with every alias
    expanded, and the key path of where it is (for the message)."""

    def __init__(self) -> None:
        self.sizes: dict[str, int] = {}      # anchor → how many values it stands for
        self.open: list[_Open] = []
        self.total = 0

    def where(self, mark) -> str:
        path = "".join(c.where() for c in self.open).lstrip(".")
        return f"line {mark.line + 1}: {path or 'top level'}"

    def see(self, event) -> None:
        if isinstance(event, (events.SequenceStartEvent, events.MappingStartEvent)):
            if len(self.open) >= MAX_DEPTH:
                raise YamlError(f"{self.where(event.start_mark)}: nested more than {MAX_DEPTH} levels deep")
            self._count(1, event.start_mark)
            self.open.append(_Open(event))
        elif isinstance(event, (events.SequenceEndEvent, events.MappingEndEvent)):
            done = self.open.pop()
            if done.anchor is not None:
                self.sizes[done.anchor] = done.size
            self._finish(done.size)
        elif isinstance(event, events.ScalarEvent):
            if event.anchor is not None:
                self.sizes[event.anchor] = 1
            top = self.open[-1] if self.open else None
            if top is not None and top.mapping and top.items % 2 == 0:    # a key: it names what follows
                top.key = event.value if len(event.value) <= 60 else event.value[:60] + "…"
                self._check_unique(top, event)
            self._count(1, event.start_mark)
            self._finish(1)
        elif isinstance(event, events.AliasEvent):
            size = self.sizes.get(event.anchor, 1)
            self._count(size, event.start_mark)
            self._finish(size)

    def _check_unique(self, mapping: _Open, key) -> None:
        """A key a mapping already has would silently replace the first value: refused, with both
        lines (a quoted and a plain key of the same text are the same key)."""
        if key.value in mapping.seen:
            raise YamlError(f"{self.where(key.start_mark)}: duplicate key {key.value!r} (first on line "
                            f"{mapping.seen[key.value]}); each key may appear once")
        mapping.seen[key.value] = key.start_mark.line + 1

    def _count(self, values: int, mark) -> None:
        self.total += values
        if self.total > MAX_VALUES:
            raise YamlError(f"{self.where(mark)}: more than {MAX_VALUES} values (an alias counts as what it "
                            "stands for); a scene needs far fewer")

    def _finish(self, size: int) -> None:
        """A value of ``size`` values ended: it belongs to the collection open around it."""
        if self.open:
            self.open[-1].size += size
            self.open[-1].items += 1


def read_yaml(text: str) -> Any:
    """Parse YAML text with YAML 1.2 number and boolean rules, within the bounds; YamlError
    (a ValueError) saying where and why for anything else."""
    if not isinstance(text, str):
        raise YamlError(f"YAML must be given as text (a str), got {type(text).__name__}")
    bounds = _Bounds()
    try:
        for event in yaml.parse(text, Loader=_Yaml12Loader):
            bounds.see(event)
        return yaml.load(text, Loader=_Yaml12Loader)   # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise YamlError(f"not valid YAML ({_one_line(exc)})") from None
    except RecursionError:    # (the bounds keep the composer well inside the stack; this is the last guard)
        raise YamlError(f"nested too deeply (at most {MAX_DEPTH} levels)") from None


def read_yaml_file(path, what: str, max_bytes: int) -> Any:
    """A user's YAML file (``what``: "scene file"), read with :func:`user_files.read_user_file`'s
    checks and parsed with :func:`read_yaml`'s; ValueError naming the file."""
    raw = read_user_file(path, what, max_bytes)
    try:
        return read_yaml(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise YamlError(f"{shown_path(path)}: not UTF-8 text (byte {exc.start}); a {what} is YAML") from None
    except YamlError as exc:
        raise YamlError(f"{shown_path(path)}: {exc}") from None


def _one_line(exc: yaml.YAMLError) -> str:
    text = " ".join(str(exc).split()).replace('in "<unicode string>", ', "at ")
    return text if len(text) <= 300 else text[:300] + "…"
