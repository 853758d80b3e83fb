"""``stride.load``: any problem file or shipped problem as its class."""

from __future__ import annotations

from typing import Any, Optional, Union

from ._walkers import PathLike, Walker, as_native, walker_of


def load(problem: Optional[Union[str, PathLike]] = None) -> Any:
    """A problem file (path) or shipped problem (name) as its class: a walker for limit-cycle
    models, a :class:`stride.PlanProblem` for the five-link planner (``model = "five_link"``).
    ``None`` is the reference gait."""
    from ._plan import PlanProblem, is_plan_problem

    if problem is not None and not isinstance(problem, Walker) and is_plan_problem(problem):
        return PlanProblem(problem)
    return walker_of(as_native(problem))
