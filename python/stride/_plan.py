"""Gait planning for the five-link biped (Chapter 2): ``stride.plan`` (direct collocation,
SQP on Clarabel or the interior-point method) and ``stride.gcipm`` (the thesis's framework)."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import SolverError
from ._problems import model_of

PathLike = Union[str, "os.PathLike[str]"]
PLAN_MODEL = "five_link"


class PlanProblem:
    """A validated gait-planning problem (``model = "five_link"``): the five-link biped, the
    gait (period, step length, clearance), the transcription and the solver settings.
    ``PlanProblem()`` is the thesis's Chapter 2 case (``problems/five_link_ch2.toml``)."""

    def __init__(self, problem: Optional[PathLike] = None) -> None:
        if problem is None:
            self._native = _native.PlanProblem.default()
            return
        text = os.fspath(problem)
        shipped = dict(_native.shipped_problems())
        if not os.path.exists(text) and text in shipped:
            self._native = _native.PlanProblem.from_text(shipped[text], f"<shipped {text}.toml>")
        else:
            self._native = _native.PlanProblem.from_file(text)

    @classmethod
    def from_text(cls, text: str, origin: str = "<text>") -> "PlanProblem":
        """Parses and validates the text of a planning problem file."""
        problem = cls.__new__(cls)
        problem._native = _native.PlanProblem.from_text(text, origin)
        return problem

    @property
    def origin(self) -> str:
        """The file, shipped name or embedded problem it came from."""
        return str(self._native.origin)

    def to_dict(self) -> Dict[str, Any]:
        """The problem as a dict laid out like its file."""
        return dict(self._native.to_dict())

    def __repr__(self) -> str:
        return f"<PlanProblem from {self.origin}>"


def is_plan_problem(problem: PathLike) -> bool:
    """Whether a path or shipped name holds a ``five_link`` problem."""
    text = os.fspath(problem)
    shipped = dict(_native.shipped_problems())
    if os.path.exists(text):
        with open(text, encoding="utf-8", errors="replace") as f:
            content = f.read()
    elif text in shipped:
        content = shipped[text]
    else:
        return False
    return model_of(content) == PLAN_MODEL


class Nodes:
    """The collocation points of a planned step (nodes, and the Hermite–Simpson midpoints),
    as ``nodes.csv`` holds them.

    Attributes:
        kind: ``"node"`` or ``"mid"`` per point; ``k``: node (or interval) index; ``t``: s.
        theta, dtheta: link angles (rad) and rates (rad/s), shape (points, 5).
        tau: joint torques, N·m, shape (points, 5).
        zmp, cmp: zero-moment point and centroidal moment pivot, m.
        fx, fz: ground reaction force, N; hdot: rate of angular momentum, N·m.
        swing_x, swing_z, hip_x, hip_z: swing-ankle and hip positions, m.
    """

    def __init__(self, data: Dict[str, Any]) -> None:
        self.kind = np.array(data["kind"], dtype=object)
        self.k = np.asarray(data["k"], dtype=np.int64)
        self.t = np.asarray(data["t"], dtype=np.float64)
        self.theta = np.asarray(data["theta"], dtype=np.float64)
        self.dtheta = np.asarray(data["dtheta"], dtype=np.float64)
        self.tau = np.asarray(data["tau"], dtype=np.float64)
        for name in ("zmp", "cmp", "fx", "fz", "hdot", "swing_x", "swing_z", "hip_x", "hip_z"):
            setattr(self, name, np.asarray(data[name], dtype=np.float64))

    def __len__(self) -> int:
        return len(self.t)

    def to_pandas(self) -> Any:
        """The points as a ``pandas.DataFrame`` with the columns of ``nodes.csv`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Nodes.to_pandas needs pandas: pip install pandas") from e
        columns: Dict[str, Any] = {"kind": self.kind, "k": self.k, "t": self.t}
        for prefix, values in (("theta", self.theta), ("dtheta", self.dtheta), ("tau", self.tau)):
            columns.update({f"{prefix}{i + 1}": values[:, i] for i in range(values.shape[1])})
        for name in ("zmp", "cmp", "fx", "fz", "hdot", "swing_x", "swing_z", "hip_x", "hip_z"):
            columns[name] = getattr(self, name)
        return pd.DataFrame(columns)


class Plan:
    """A planned step, as ``stride plan`` writes it (``summary.json`` and ``nodes.csv``).

    Attributes:
        summary: ``summary.json`` as a dict (status, metrics, iteration log, problem,
            ``solution`` …), equal to the CLI's but for ``generated_by`` and wall times.
        nodes: the collocation points (:class:`Nodes`), or ``None`` if the last iterate could
            not be evaluated.
        converged: whether the solver converged.
        status: the solver's status as text.
        solution: every NLP variable of the last iterate (a start for another run).
        metrics: the Section 6 metrics, ``{name: float}`` (cost of transport, Froude number,
            ZMP range, CMP–ZMP ratio …).
    """

    def __init__(self, summary: Dict[str, Any], nodes: Optional[Dict[str, Any]], converged: bool) -> None:
        self.summary = summary
        self.nodes = None if nodes is None else Nodes(nodes)
        self.converged = converged
        self.status = str(summary.get("status", ""))
        self.solution = np.asarray(summary.get("solution", []), dtype=np.float64)
        metrics = summary.get("metrics") or {}
        self.metrics = {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}

    def __repr__(self) -> str:
        return f"<Plan {self.status}: {len(self.nodes or [])} points, cot {self.metrics.get('cot_mech', float('nan')):.4g}>"


def _problem(problem: Optional[Union[PlanProblem, PathLike]]) -> Any:
    if isinstance(problem, PlanProblem):
        return problem._native
    return PlanProblem(problem)._native


def plan(
    problem: Optional[Union[PlanProblem, PathLike]] = None,
    *,
    nodes: Optional[int] = None,
    scheme: Optional[str] = None,
    objective: Optional[str] = None,
    clearance_profile: Optional[float] = None,
    max_iterations: Optional[int] = None,
    solver: str = "sqp",
    start: Union[None, str, Sequence[float], "np.ndarray"] = None,
) -> Plan:
    """Plans one periodic step of the five-link biped (``stride plan``): the direct-collocation
    NLP solved by the SQP (QP subproblems on Clarabel) or, with ``solver="ipm"``, the
    interior-point method. The GIL is released while it solves.

    Args:
        problem: a :class:`PlanProblem`, a problem file, a shipped name or ``None`` (the
            thesis's Chapter 2 case).
        nodes: collocation intervals N (default: the file's).
        scheme: ``"trap"`` or ``"hs"`` (Hermite–Simpson).
        objective: ``"cot"`` or ``"torque2"``.
        clearance_profile: swing-foot clearance profile as a fraction of the clearance.
        max_iterations: solver iteration limit.
        solver: ``"sqp"`` or ``"ipm"``.
        start: ``None`` (the benchmark's initial guess), ``"gcipm"`` (the framework's gait) or
            every NLP variable (``Plan.solution`` of an earlier run).

    Raises:
        InputError: a bad option or problem (``.field`` names it).
        SolverError: the solver did not converge; ``.partial`` is the :class:`Plan` of the
            last iterate and ``.report`` its summary.
    """
    if start is not None and not isinstance(start, str):
        start = [float(v) for v in np.asarray(start, dtype=np.float64).ravel()]
    text, points, converged = _native.plan(
        _problem(problem), nodes, scheme, objective, clearance_profile, max_iterations, solver, start
    )
    result = Plan(json.loads(text), points, converged)
    if not converged:
        s = result.summary
        raise SolverError(
            f"{solver.upper()} did not converge: {result.status} after {s.get('iterations')} iterations",
            result.status,
            iterations=s.get("iterations"),
            residual=s.get("constraint_violation"),
            last_iterate=result.solution,
            report=s,
            partial=result,
        )
    return result


class FrameworkPlan:
    """A step planned by the thesis's GCIPM framework (Sec. 2.2), as
    ``stride plan --method gcipm`` writes it.

    Attributes:
        summary: ``summary.json`` as a dict (profiles, boundary conditions, path coefficients,
            metrics …).
        nodes: the biped's collocation points of the framework gait (:class:`Nodes`).
        metrics: the planner's metrics, ``{name: float}``.
    """

    def __init__(self, summary: Dict[str, Any], nodes: Dict[str, Any]) -> None:
        self.summary = summary
        self.nodes = Nodes(nodes)
        metrics = summary.get("metrics") or {}
        self.metrics = {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}

    def __repr__(self) -> str:
        return f"<FrameworkPlan {len(self.nodes)} points, cot {self.summary.get('cot', float('nan')):.4g}>"


def gcipm(problem: Optional[Union[PlanProblem, PathLike]] = None, *, nodes: Optional[int] = None) -> FrameworkPlan:
    """Plans the step with the thesis's GCIPM framework (``stride plan --method gcipm``): task
    -space paths and a boundary-value problem on ``nodes`` Hermite–Simpson intervals (even, in
    [4, 4000]; default: the file's). Raises :class:`stride.SolverError` when it finds no gait."""
    text, points = _native.gcipm(_problem(problem), nodes)
    return FrameworkPlan(json.loads(text), points)
