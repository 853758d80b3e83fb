"""`stride.plan` and `stride.gcipm` equal `stride plan`'s outputs bit for bit."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import stride

from conftest import canonical

# Differ by construction: who made it, when, and how long it took.
VOLATILE = ["generated_by", "*_time_s"]


def rust_e9(v: float) -> str:
    """`v` as Rust's `{:.9e}` writes it (`1.974576330e-1`: no sign or padding in the exponent)."""
    mantissa, exponent = f"{v:.9e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def without_times(summary: Any) -> Any:
    summary = json.loads(json.dumps(summary))
    return canonical(summary, drop=VOLATILE)


def test_plan_equals_the_cli(cli: Any, tmp_path: Path) -> None:
    cli("plan", "--nodes", "12", "--format", "json", "--out", str(tmp_path))
    theirs = json.loads((tmp_path / "summary.json").read_text())
    ours = stride.plan(nodes=12)
    assert ours.converged and ours.status == theirs["status"]
    assert without_times(ours.summary) == without_times(theirs)
    assert ours.solution.tolist() == theirs["solution"]
    rows = [r for r in csv.reader((tmp_path / "nodes.csv").open()) if not r[0].startswith("#")]
    header, rows = rows[0], rows[1:]
    frame = ours.nodes.to_pandas() if ours.nodes else None
    assert frame is not None and list(frame.columns) == header
    for i, row in enumerate(rows):
        assert row[0] == frame["kind"][i] and int(row[1]) == frame["k"][i]
        assert [rust_e9(float(v)) for v in frame.iloc[i, 3:]] == row[3:]


def test_gcipm_equals_the_cli(cli: Any, tmp_path: Path) -> None:
    cli("plan", "--method", "gcipm", "--nodes", "40", "--format", "json", "--out", str(tmp_path))
    theirs = json.loads((tmp_path / "summary.json").read_text())
    ours = stride.gcipm(nodes=40)
    assert without_times(ours.summary) == without_times(theirs)


def test_a_plan_that_stops_short_keeps_its_last_iterate() -> None:
    with pytest.raises(stride.SolverError) as e:
        stride.plan(nodes=12, max_iterations=2)
    err = e.value
    assert err.iterations == 2 and err.status != "Converged"
    assert err.partial.nodes is not None and len(err.partial.nodes) == 13
    # The last iterate starts a new solve, which converges.
    again = stride.plan(nodes=12, start=err.partial.solution)
    assert again.converged


def test_plan_inputs_name_their_field() -> None:
    for kwargs, field in [
        ({"nodes": 1}, "nodes"),
        ({"scheme": "rk4"}, "scheme"),
        ({"objective": "fast"}, "objective"),
        ({"solver": "newton"}, "solver"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"start": [0.0, 1.0]}, "start"),
    ]:
        with pytest.raises(stride.InputError) as e:
            stride.plan(**kwargs)  # type: ignore[arg-type]
        assert e.value.field == field, kwargs
    with pytest.raises(stride.InputError) as e:
        stride.gcipm(nodes=5)
    assert e.value.field == "nodes"


def test_plan_problems_load_by_name() -> None:
    assert isinstance(stride.load("five_link_fast"), stride.PlanProblem)
    assert stride.problems["five_link_ch2"].model == "five_link"
    assert np.isfinite(stride.plan("five_link_ch2", nodes=12).metrics["cot_mech"])
