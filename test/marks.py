"""Parametrizations that keep the everyday suite (`make test-fast`) short: the values a case is
checked with every time, the rest marked slow (`make test` and CI run them all)."""

from __future__ import annotations

from typing import Any, Callable, Iterable

import pytest


def fast_only(values: Iterable[Any], fast: Iterable[Any], key: Callable[[Any], Any] = lambda v: v,
              several: bool = False) -> list:
    """``values`` for ``parametrize``, each whose ``key`` is not in ``fast`` marked slow;
    ``several``: each value is a tuple of several arguments."""
    fast = set(fast)
    return [v if key(v) in fast else pytest.param(*(v if several else (v,)), marks=pytest.mark.slow)
            for v in values]
