"""The exceptions stride raises.

Bad input raises :class:`InputError` (a ``ValueError``) naming the field; a solve that ends
without a result raises :class:`SolverError` (a ``RuntimeError``) with its status, the last
iterate and the whole report. An interrupted sweep raises :class:`SweepInterrupted` (a
``KeyboardInterrupt``) carrying the points that finished.
"""

from __future__ import annotations

from typing import Any, Dict, Optional


class StrideError(Exception):
    """Base class of the exceptions defined by stride."""


class InputError(StrideError, ValueError):
    """Malformed or non-physical input.

    Attributes:
        field: the dotted field the message names (``"actuation.k_ft"``, a keyword such as
            ``"k_ft"``, ``"nodes"``), or ``None`` when the input is not one field (a file
            that is not TOML, an unknown shipped name).
    """

    def __init__(self, message: str, field: Optional[str] = None) -> None:
        super().__init__(message)
        self.field = field


class SolverError(StrideError, RuntimeError):
    """A solve that ended without a result (Newton found no limit cycle, the SQP stopped
    short, a step of a simulation failed).

    Attributes:
        status: the solver's typed status as text (``"not converged: iteration limit"``).
        iterations: iterations spent, where the solver counts them.
        residual: the residual at the last iterate, where the solver has one.
        last_iterate: the last iterate (a dict of named values or a list of floats).
        report: the whole report the library returned (a dict, as the CLI's JSON), or
            ``None``.
        partial: what finished before the failure, where there is something (the steps of a
            :class:`stride.Simulation` before the one that failed), or ``None``.
    """

    def __init__(
        self,
        message: str,
        status: str,
        iterations: Optional[int] = None,
        residual: Optional[float] = None,
        last_iterate: Any = None,
        report: Optional[Dict[str, Any]] = None,
        partial: Any = None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.residual = residual
        self.last_iterate = last_iterate
        self.report = report
        self.partial = partial


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or another ``KeyboardInterrupt``) during :func:`stride.sweep`.

    Attributes:
        partial: the :class:`stride.Sweep` of the points that finished before the interrupt.
    """

    def __init__(self, partial: Any) -> None:
        super().__init__(f"sweep interrupted after {len(partial)} finished points")
        self.partial = partial
