"""The problem files shipped with stride (the repository's ``problems/`` folder, embedded in
the package), by name."""

from __future__ import annotations

import re
from typing import Any, Dict, Iterator, Mapping

from . import _native


def model_of(text: str) -> str:
    """The ``model = "…"`` of a problem file's text (empty when it has none)."""
    found = re.search(r'^model\s*=\s*"([^"]+)"', text, re.MULTILINE)
    return found.group(1) if found else ""


class ShippedProblem:
    """One shipped problem file.

    Attributes:
        name: the file name without ``.toml`` (``"prototype"``).
        text: the file's TOML text.
        model: its ``model`` (``"flat_foot"``, ``"kneed"``, ``"simplest_walker"``,
            ``"five_link"``).
    """

    def __init__(self, name: str, text: str) -> None:
        self.name = name
        self.text = text
        self.model = model_of(text)

    def load(self) -> Any:
        """The problem as its class: a walker (:class:`stride.FlatFootWalker`,
        :class:`stride.KneedWalker`, :class:`stride.SimplestWalker`) or, for ``five_link``,
        a :class:`stride.PlanProblem`."""
        from ._load import load

        return load(self.name)

    def __repr__(self) -> str:
        return f"<shipped problem {self.name!r} ({self.model})>"


class Problems(Mapping[str, ShippedProblem]):
    """``stride.problems``: the shipped problem files by name; ``list(stride.problems)`` lists
    them, ``stride.problems["prototype"].load()`` loads one."""

    def __init__(self) -> None:
        self._items: Dict[str, ShippedProblem] = {
            name: ShippedProblem(name, text) for name, text in _native.shipped_problems()
        }

    def __getitem__(self, name: str) -> ShippedProblem:
        try:
            return self._items[name]
        except KeyError:
            raise KeyError(f"no shipped problem {name!r} (shipped: {', '.join(self._items)})") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return "stride.problems: " + ", ".join(f"{p.name} ({p.model})" for p in self._items.values())


problems = Problems()
