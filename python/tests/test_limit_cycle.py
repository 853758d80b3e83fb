"""Limit cycles from Python equal the `stride limit-cycle` command's JSON bit for bit."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import stride

from conftest import PROBLEMS, canonical


def test_reference_limit_cycle_equals_the_cli(cli: Any) -> None:
    ours = stride.FlatFootWalker.reference().limit_cycle()
    theirs = json.loads(cli("limit-cycle", "--format", "json"))
    assert canonical(ours.report) == canonical(theirs)


def test_kneed_prototype_equals_the_cli(cli: Any) -> None:
    ours = stride.KneedWalker.from_file(PROBLEMS / "prototype.toml").limit_cycle()
    theirs = json.loads(cli("limit-cycle", "problems/prototype.toml", "--format", "json"))
    assert canonical(ours.report) == canonical(theirs)


def test_simplest_walker_equals_the_cli(cli: Any) -> None:
    ours = stride.load("simplest_walker").limit_cycle()
    theirs = json.loads(cli("limit-cycle", "problems/simplest_walker.toml", "--format", "json"))
    assert canonical(ours.report) == canonical(theirs)


def test_keywords_give_the_cycle_of_the_edited_file(cli: Any, tmp_path: Any) -> None:
    """`FlatFootWalker(k_ft=…, ratio=…)` is the reference file with those two values."""
    text = (PROBLEMS / "reference_gait.toml").read_text()
    edited = text.replace("k_ft = 0.2 ", "k_ft = 0.25 ").replace("ratio = 1.0 ", "ratio = 2.0 ")
    assert edited != text
    path = tmp_path / "edited.toml"
    path.write_text(edited)
    theirs = json.loads(cli("limit-cycle", str(path), "--format", "json"))
    ours = stride.FlatFootWalker(k_ft=0.25, ratio=2.0).limit_cycle()
    assert canonical(ours.report, drop=["wall_time_s"]) == canonical(theirs)


def test_result_fields_mirror_the_report() -> None:
    cycle = stride.FlatFootWalker.reference().limit_cycle()
    report = cycle.report
    assert cycle.fixed_point.names == ("theta1", "theta2", "dtheta1")
    assert cycle.fixed_point.theta1 == report["fixed_point"]["theta1"]
    assert isinstance(cycle.fixed_point, np.ndarray) and cycle.fixed_point.dtype == np.float64
    assert cycle.multipliers.dtype == np.complex128
    assert np.max(np.abs(cycle.multipliers)) == cycle.spectral_radius
    assert cycle.stable == (cycle.spectral_radius < 1.0)
    assert cycle.postures == report["postures"]
    assert cycle.metrics["cot"] == report["metrics"]["cot"]
    assert cycle.metrics["plain.speed"] == report["metrics"]["plain"]["speed"]
    assert cycle.history.shape == (cycle.newton_iterations, 2)
    # Arithmetic on the named vector gives a plain array.
    assert type(cycle.fixed_point * 2.0) is np.ndarray


def test_with_changes_only_what_it_names() -> None:
    base = stride.FlatFootWalker.reference()
    stiffer = base.with_(k_h=20.0)
    assert stiffer.parameters["actuation.k_h"] == 20.0
    changed = {k for k in base.parameters if base.parameters[k] != stiffer.parameters[k]}
    assert changed == {"actuation.k_h"}
    # Dotted and underscored spellings name the same parameter.
    assert base.with_(**{"actuation.k_h": 20.0}).parameters == stiffer.parameters
    assert base.with_(actuation_k_h=20.0).parameters == stiffer.parameters


def test_kneed_walker_design_variables() -> None:
    walker = stride.KneedWalker()
    assert walker.origin == "<shipped prototype.toml>"
    softer = walker.with_(hip_stiffness=2.5)
    assert softer.parameters["hip.stiffness"] == 2.5
