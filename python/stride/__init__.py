"""stride: bipedal walking in Python, with a Rust engine.

Limit cycles of hybrid walkers by Newton–Poincaré with dual-number Jacobians, their Floquet
stability, parameter sweeps with continuation, stiffness co-optimisation for the cost of
transport, and five-link gait planning (direct collocation solved by an SQP on Clarabel), from
the thesis *On Exploration of Mechanical Insights into Bipedal Walking* (Chapters 2–4).

>>> import stride
>>> cycle = stride.FlatFootWalker.reference().limit_cycle()
>>> cycle.stable, cycle.fixed_point.theta1
(True, 0.1963444176319164)

Errors: bad input raises :class:`InputError` (a ``ValueError``, ``.field`` names the field);
a solve without a result raises :class:`SolverError` (a ``RuntimeError``). Long calls release
the GIL; sweeps show a tqdm bar when tqdm is installed, and Ctrl-C keeps the finished points.
"""

from ._native import __version__
from ._errors import InputError, SolverError, StrideError, SweepInterrupted
from ._named import NamedVector
from ._walkers import FlatFootWalker, KneedWalker, LimitCycle, SimplestWalker, Walker
from ._problems import ShippedProblem, problems
from ._load import load
from ._sweep import Sweep, sweep
from ._simulation import Simulation
from ._optimise import Optimum, optimise
from ._thesis import thesis_tables
from ._plan import FrameworkPlan, Nodes, Plan, PlanProblem, gcipm, plan

__all__ = [
    "__version__",
    "FlatFootWalker",
    "FrameworkPlan",
    "InputError",
    "KneedWalker",
    "LimitCycle",
    "NamedVector",
    "Nodes",
    "Optimum",
    "Plan",
    "PlanProblem",
    "ShippedProblem",
    "SimplestWalker",
    "Simulation",
    "SolverError",
    "StrideError",
    "Sweep",
    "SweepInterrupted",
    "Walker",
    "gcipm",
    "load",
    "optimise",
    "plan",
    "problems",
    "sweep",
    "thesis_tables",
]
