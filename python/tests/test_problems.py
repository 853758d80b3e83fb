"""`stride.problems`: the shipped problem files, loadable by name."""

from __future__ import annotations

import stride

from conftest import PROBLEMS


def test_the_shipped_list_is_the_problems_folder() -> None:
    assert sorted(stride.problems) == sorted(p.stem for p in PROBLEMS.glob("*.toml"))
    for name, shipped in stride.problems.items():
        assert shipped.text == (PROBLEMS / f"{name}.toml").read_text()


def test_every_shipped_problem_loads_as_its_class() -> None:
    classes = {
        "flat_foot": stride.FlatFootWalker,
        "kneed": stride.KneedWalker,
        "simplest_walker": stride.SimplestWalker,
        "five_link": stride.PlanProblem,
    }
    for name, shipped in stride.problems.items():
        loaded = shipped.load()
        assert type(loaded) is classes[shipped.model], name
        assert loaded.origin == f"<shipped {name}.toml>"
