"""The limit-cycle walkers: the Chapter 3 flat-foot walker, the kneed walkers of Chapter 4
and Garcia's simplest walker, each a validated problem with its studies as methods."""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Tuple, Type, TypeVar, Union

import numpy as np

from . import _native
from ._errors import InputError, SolverError
from ._named import NamedVector, flat_floats
from ._simulation import Simulation

PathLike = Union[str, "os.PathLike[str]"]
W = TypeVar("W", bound="Walker")


class LimitCycle:
    """A periodic gait: the fixed point of the step map (Newton–Poincaré with dual-number
    Jacobians) and its stability.

    Attributes:
        fixed_point: the independent section states (a :class:`NamedVector`: an array whose
            entries are also attributes, ``cycle.fixed_point.theta1``) in rad and rad/s (the
            model's order, ``fixed_point.names``).
        multipliers: the Floquet multipliers, eigenvalues of the step map's Jacobian at the
            fixed point, by decreasing modulus (complex array).
        spectral_radius: the largest modulus; the gait is stable when it is below 1.
        stable: ``spectral_radius < 1``.
        postures: the posture sequence of one step (Table 3.1's names, flat-foot walker).
        heel_off: whether single-support heel-off occurs (flat-foot walker).
        metrics: the model's gait metrics as ``{name: float}``, nested names joined by dots.
            Flat-foot walker, thesis convention: ``step_length`` (2d/l, a stride),
            ``step_period`` (T/√(l/g)), ``froude``, ``w_act`` (active work per step, J),
            ``cot`` (W_act/((m_h + 2m_l)g·2d)); plain convention under ``plain.``:
            ``step_length_m`` (m), ``step_period_s`` (s), ``speed`` (m/s), ``froude``,
            ``cot`` (W_act/(Mgd)). Kneed walkers: per-step values under ``steps.<i>.`` in SI
            units (``period_s``, ``length_m``, ``speed_m_s``, ``motor_work_j`` …).
        state: the full state at the section, ``{"q": array, "qdot": array}``.
        status: the Newton status as text (``"converged"``).
        newton_iterations: Newton iterations.
        residual: ‖f(u) − u‖∞ at the fixed point.
        history: ``[residual, step norm]`` per Newton iteration, shape (iterations, 2).
        wall_time_s: solver wall time in seconds.
        report: the whole report as a dict, equal to ``stride limit-cycle --format json``.
    """

    def __init__(self, report: Dict[str, Any]) -> None:
        self.report = report
        fixed = report["fixed_point"]
        self.fixed_point = NamedVector(fixed.values(), list(fixed))
        self.multipliers = np.array(
            [complex(re, im) for re, im in report["floquet_multipliers"]], dtype=np.complex128
        )
        self.spectral_radius = float(report["spectral_radius"])
        self.stable = bool(report["stable"])
        self.postures: List[str] = list(report["postures"])
        self.heel_off = bool(report["heel_off"])
        self.metrics = flat_floats(report.get("metrics") or {})
        self.state = {k: np.asarray(v, dtype=np.float64) for k, v in report["state"].items()}
        self.status: str = report["status"]
        self.newton_iterations = int(report["newton_iterations"])
        self.residual = float(report["residual"])
        self.history = np.asarray(report["history"], dtype=np.float64).reshape(-1, 2)
        self.wall_time_s = float(report["wall_time_s"])

    def __repr__(self) -> str:
        point = ", ".join(f"{k}={v:.6g}" for k, v in self.fixed_point.as_dict().items())
        verdict = "stable" if self.stable else "unstable"
        return f"<LimitCycle {point}; spectral radius {self.spectral_radius:.4f} ({verdict})>"


def _resolve(native: Any, parameters: Dict[str, Any]) -> List[Tuple[str, float]]:
    """Keyword names → the problem's dotted names (``k_ft`` or ``actuation_k_ft`` →
    ``actuation.k_ft``) with float values; an unknown name or a non-number is an InputError."""
    names: List[str] = native.parameter_names()
    out = []
    for key, value in parameters.items():
        matches = [n for n in names if key in (n, n.replace(".", "_"), n.rsplit(".", 1)[-1])]
        if len(matches) != 1:
            raise InputError(
                f"unknown parameter `{key}` for a {native.model} walker (known: {', '.join(names)})",
                key,
            )
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise InputError(f"`{key}` must be a number, not {type(value).__name__}", key)
        out.append((matches[0], float(value)))
    return out


class Walker:
    """A validated walker problem (geometry, actuation, Newton guess, solver settings) and its
    studies. Build one with :meth:`from_file`, :meth:`shipped`, keywords (``Walker(k=…)``, the
    same checks as a problem file) or :meth:`with_` from another."""

    _model: str = ""
    _default: str = ""

    def __init__(self, **parameters: float) -> None:
        native = self._default_native()
        self._native = native.with_values(_resolve(native, parameters)) if parameters else native

    @classmethod
    def _default_native(cls) -> Any:
        return _native.Problem.shipped(cls._default)

    @classmethod
    def _wrap(cls: Type[W], native: Any) -> W:
        if native.model != cls._model:
            raise InputError(
                f"{native.origin}: a {native.model} problem, not a {cls._model} one "
                f"(use stride.load, which picks the class)",
                "model",
            )
        walker = cls.__new__(cls)
        walker._native = native
        return walker

    @classmethod
    def from_file(cls: Type[W], path: PathLike) -> W:
        """Reads and validates a problem file (TOML; the format of ``problems/``)."""
        return cls._wrap(_native.Problem.from_file(os.fspath(path)))

    @classmethod
    def from_text(cls: Type[W], text: str, origin: str = "<text>") -> W:
        """Parses and validates the text of a problem file; ``origin`` names it in messages."""
        return cls._wrap(_native.Problem.from_text(text, origin))

    @classmethod
    def shipped(cls: Type[W], name: str) -> W:
        """A problem file shipped with stride, by name (see ``stride.problems``)."""
        return cls._wrap(_native.Problem.shipped(name))

    def with_(self: W, **parameters: float) -> W:
        """A copy with parameters changed, checked as a problem file is."""
        return type(self)._wrap(self._native.with_values(_resolve(self._native, parameters)))

    @property
    def model(self) -> str:
        """The problem file's ``model``."""
        return str(self._native.model)

    @property
    def origin(self) -> str:
        """The file, shipped name or embedded problem this walker came from."""
        return str(self._native.origin)

    @property
    def parameters(self) -> Dict[str, float]:
        """The parameters :meth:`with_` can set, by dotted name, with their values."""
        return {n: self._native.get(n) for n in self._native.parameter_names()}

    def to_dict(self) -> Dict[str, Any]:
        """The whole problem as a dict laid out like its file."""
        return dict(self._native.to_dict())

    def limit_cycle(self) -> LimitCycle:
        """The limit cycle from the problem's guess (``stride limit-cycle``). The GIL is
        released while it runs. Raises :class:`stride.SolverError` when Newton finds none."""
        return LimitCycle(self._native.limit_cycle())

    def __repr__(self) -> str:
        values = ", ".join(f"{k.rsplit('.', 1)[-1]}={v:.6g}" for k, v in self.parameters.items())
        return f"{type(self).__name__}({values})  # from {self.origin}"


class FlatFootWalker(Walker):
    """The Chapter 3 flat-foot walker: two-sided compliant ankles (``k_ft``, ``ratio``), an
    ankle damper (``b_a``), a hip spring (``k_h``) and hip torque (``tau_hip``).

    ``FlatFootWalker(k_ft=0.25, ratio=5.0)`` is the reference gait with those values;
    keyword names are the problem file's (``k_ft``, ``actuation_k_ft`` or
    ``"actuation.k_ft"`` through ``**{…}``). Units: stiffness N·m/rad, damping N·m·s/rad,
    torque N·m, lengths m, masses kg.
    """

    _model = "flat_foot"

    @classmethod
    def _default_native(cls) -> Any:
        return _native.Problem.reference()

    @classmethod
    def reference(cls) -> "FlatFootWalker":
        """The embedded reference gait (what ``stride limit-cycle`` solves without a file)."""
        return cls._wrap(_native.Problem.reference())

    def simulate(self, steps: int) -> Simulation:
        """Walks ``steps`` steps from the problem's guess (``stride simulate``), sampled every
        2 ms with the contact forces; the GIL is released while it runs.

        Raises:
            SolverError: a step failed (a fall, running, a contact or integration failure);
                the steps before it are in its ``.partial`` (a :class:`Simulation`).
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise InputError(f"steps must be a whole number of at least 1, got {steps!r}", "steps")
        simulation = Simulation(_native.simulate(self._native, int(steps)))
        if simulation.failure is not None:
            error = SolverError(
                f"{self.origin}: step {simulation.steps + 1} failed: {simulation.failure}",
                "step failed",
                iterations=simulation.steps,
                last_iterate=simulation.q[-1] if len(simulation.t) else None,
                partial=simulation,
            )
            raise error
        return simulation


class KneedWalker(Walker):
    """A kneed walker of Chapter 4 (round or flat feet, knee latches, an optional
    series-elastic hip). ``KneedWalker()`` is the shipped prototype; design variables as
    keywords: ``hip_stiffness`` (N·m/rad), ``hip_amplitude`` (rad), ``hip_motor_delay``,
    ``knees_solenoid_time``, ``knees_release_delay`` (s)."""

    _model = "kneed"
    _default = "prototype"


class SimplestWalker(Walker):
    """Garcia's simplest walking model (point feet, massless legs); ``slope`` in rad."""

    _model = "simplest_walker"
    _default = "simplest_walker"


_CLASSES: Dict[str, Type[Walker]] = {
    c._model: c for c in (FlatFootWalker, KneedWalker, SimplestWalker)
}


def walker_of(native: Any) -> Walker:
    """The walker class for a native problem's model."""
    return _CLASSES[native.model]._wrap(native)


def as_native(problem: Optional[Union[Walker, PathLike]]) -> Any:
    """A native problem from a walker, a path, a shipped name or ``None`` (the reference)."""
    if problem is None:
        return _native.Problem.reference()
    if isinstance(problem, Walker):
        return problem._native
    text = os.fspath(problem)
    if not os.path.exists(text) and text in _native_names():
        return _native.Problem.shipped(text)
    return _native.Problem.from_file(text)


def _native_names() -> List[str]:
    return [name for name, _ in _native.shipped_problems()]
