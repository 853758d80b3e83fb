"""``stride.optimise``: design optimisation of a walker (``stride optimise``)."""

from __future__ import annotations

import json
import sys
from typing import Any, Callable, Dict, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import SolverError
from ._named import flat_floats
from ._walkers import PathLike, Walker, as_native

Progress = Union[bool, Callable[[str], Any], None]


class Optimum:
    """The best design an optimisation found, as ``stride optimise`` writes it to
    ``optimum.json``.

    Attributes:
        design: the design variables at the optimum, ``{dotted name: value}`` (N·m/rad for
            stiffnesses, rad, s).
        objective: the objective's value at the optimum (the cost of transport in the thesis
            convention for ``"cot"``).
        objective_kind: ``"cot"``, ``"speed"`` or ``"stability"``.
        status: the optimiser's status as text (``"optimal"``).
        feasible: whether the design meets the problem's constraints.
        metrics: the gait metrics at the optimum, ``{name: float}`` (nested names joined by
            dots; see :class:`stride.LimitCycle`).
        report: the whole document, a dict equal to ``optimum.json`` but for ``generated_by``
            and ``wall_time_s``.
    """

    def __init__(self, report: Dict[str, Any], feasible: bool) -> None:
        self.report = report
        self.feasible = feasible
        self.status = str(report.get("status", ""))
        self.objective_kind = str(report.get("objective_kind", report.get("objective", "")))
        design = report.get("design") or report.get("best", {}).get("design") or {}
        self.design: Dict[str, float] = {k: float(v) for k, v in design.items()}
        value = report.get("objective")
        self.objective = float(value) if isinstance(value, (int, float)) else float("nan")
        self.metrics = flat_floats(report.get("metrics") or {})

    @property
    def history(self) -> "np.ndarray":
        """The optimiser's history as in ``optimum.json`` (an object array of its entries)."""
        return np.array(self.report.get("history", []), dtype=object)

    def __repr__(self) -> str:
        design = ", ".join(f"{k.rsplit('.', 1)[-1]}={v:.6g}" for k, v in self.design.items())
        return f"<Optimum {self.objective_kind} = {self.objective:.6g} at {design} ({self.status})>"


def _progress(progress: Progress) -> Any:
    if callable(progress):
        return progress
    if not progress:
        return None

    def line(message: str) -> None:
        print(f"optimise: {message}", file=sys.stderr, flush=True)

    return line


def optimise(
    problem: Optional[Union[Walker, PathLike]] = None,
    *,
    objective: Optional[str] = None,
    variables: Optional[Sequence[str]] = None,
    progress: Progress = True,
) -> Optimum:
    """Optimises a walker's design (``stride optimise``): the Chapter 3 walker's ankle and hip
    stiffness (its ``[optimise]`` table, or the defaults), or a kneed walker's series-elastic
    hip. The GIL is released while it runs.

    Args:
        problem: a walker, a problem file, a shipped name or ``None`` (the reference gait).
        objective: ``"cot"`` (cost of transport), ``"speed"`` (Froude number) or
            ``"stability"`` (spectral radius); ``None`` for the problem's own.
        variables: only these of the problem's design variables (dotted names).
        progress: ``True`` prints the optimiser's progress lines to stderr, a callable
            ``progress(message)`` receives them, ``False`` silences them.

    Raises:
        InputError: a bad objective, variable or problem (``.field`` names it).
        SolverError: no design meets the constraints; ``.partial`` holds the best found.
    """
    native = as_native(problem)
    keep = None if variables is None else [str(v) for v in variables]
    text, feasible = _native.optimise(native, objective, keep, _progress(progress))
    result = Optimum(json.loads(text), feasible)
    if not feasible:
        raise SolverError(
            f"{native.origin}: no design meets the constraints ({result.status})",
            result.status,
            report=result.report,
            partial=result,
        )
    return result
