"""Every exception type, with the field it names."""

from __future__ import annotations

from typing import Any

import pytest
import stride

from conftest import PROBLEMS


def test_a_non_physical_keyword_is_an_input_error_naming_the_field() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker(k_ft=-1.0)
    assert isinstance(e.value, ValueError)
    assert e.value.field == "actuation.k_ft"
    assert "actuation.k_ft" in str(e.value)


def test_an_unknown_keyword_names_itself() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker(kft=0.3)
    assert e.value.field == "kft"
    assert "actuation.k_ft" in str(e.value)  # the message lists the known names


def test_a_keyword_that_is_not_a_number() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker(k_ft="stiff")  # type: ignore[arg-type]
    assert e.value.field == "k_ft"


def test_nan_is_rejected_like_in_a_file() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker.reference().with_(b_a=float("nan"))
    assert e.value.field == "actuation.b_a"


def test_a_file_with_an_invalid_value(tmp_path: Any) -> None:
    path = tmp_path / "bad.toml"
    path.write_text((PROBLEMS / "reference_gait.toml").read_text().replace("leg_length = 1.0", "leg_length = -1.0"))
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker.from_file(path)
    assert e.value.field == "geometry.leg_length"
    assert str(path) in str(e.value)


def test_a_file_with_an_unknown_field(tmp_path: Any) -> None:
    path = tmp_path / "typo.toml"
    path.write_text((PROBLEMS / "reference_gait.toml").read_text().replace("k_ft = 0.2", "k_fft = 0.2"))
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker.from_file(path)
    assert "k_fft" in str(e.value)


def test_a_missing_file_is_file_not_found(tmp_path: Any) -> None:
    with pytest.raises(FileNotFoundError):
        stride.FlatFootWalker.from_file(tmp_path / "absent.toml")


def test_the_wrong_walker_class_names_the_model() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.KneedWalker.shipped("reference_gait")
    assert e.value.field == "model"


def test_an_unknown_shipped_name() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker.shipped("no_such_problem")
    assert e.value.field is None and "stiffness_ratio" in str(e.value)


def test_newton_without_a_cycle_is_a_solver_error_with_the_last_iterate(tmp_path: Any) -> None:
    text = (PROBLEMS / "reference_gait.toml").read_text()
    # Newton needs 8 iterations from the file's guess; 1 cannot converge.
    text = text.replace("[guess]", "[solver]\nmax_iterations = 1\n\n[guess]")
    walker = stride.FlatFootWalker.from_text(text, "one_iteration.toml")
    with pytest.raises(stride.SolverError) as e:
        walker.limit_cycle()
    err = e.value
    assert isinstance(err, RuntimeError)
    assert err.status != "converged" and err.iterations == 1
    assert set(err.last_iterate) == {"theta1", "theta2", "dtheta1"}
    assert err.report is not None and err.report["converged"] is False


def test_sweep_inputs_name_their_field() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.sweep(axes={"stiffness": [1.0, 2.0]}, progress=False)
    assert e.value.field == "stiffness"
    with pytest.raises(stride.InputError) as e:
        stride.sweep(axes={"k_ft": [0.2, 0.21]}, threads=0, progress=False)
    assert e.value.field == "threads"
    with pytest.raises(stride.InputError) as e:
        stride.sweep(axes={"k_ft": [0.2, -0.1]}, progress=False)
    assert e.value.field is not None and e.value.field.startswith("sweep.axes")
    with pytest.raises(stride.InputError) as e:
        stride.sweep("prototype", axes={"hip_stiffness": [1.0]}, progress=False)
    assert e.value.field == "model"


def test_optimise_and_simulate_inputs() -> None:
    with pytest.raises(stride.InputError) as e:
        stride.optimise(objective="fastest", progress=False)
    assert e.value.field == "objective"
    with pytest.raises(stride.InputError) as e:
        stride.optimise(variables=["actuation.gravity"], progress=False)
    assert e.value.field == "variables"
    with pytest.raises(stride.InputError) as e:
        stride.FlatFootWalker.reference().simulate(0)
    assert e.value.field == "steps"
