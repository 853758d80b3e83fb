"""``stride.sweep``: a grid of parameters of the Chapter 3 walker solved by continuation."""

from __future__ import annotations

from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import InputError, SweepInterrupted
from ._named import flat_floats
from ._walkers import PathLike, Walker, _resolve, as_native

Progress = Union[bool, Callable[[int, int], Any], None]
AxisValues = Union[Sequence[float], "np.ndarray", Mapping[str, float]]

#: The section-state names of the columns ``theta1``, ``theta2``, ``dtheta1`` (rad, rad/s).
SECTION_STATES = ("theta1", "theta2", "dtheta1")


class Sweep(Sequence[Dict[str, Any]]):
    """The points of a sweep in grid order (branch, then index along the continuation axis).

    Each item is one point's record, a dict equal to an entry of the ``points`` of
    ``stride sweep``'s ``points.json``. :meth:`column` (or ``sweep["name"]``) gives a numpy
    column: ``branch``, ``index``, every axis by dotted name (``actuation.k_ft``),
    ``converged``, ``stable``, ``heel_off`` (bool), ``period``, ``newton_iterations`` (int),
    ``spectral_radius``, ``theta1``/``theta2``/``dtheta1`` (the fixed point, rad and rad/s),
    every metric (``cot``, ``froude``, ``plain.speed`` …, NaN where there is no cycle) and
    ``status`` (text). :meth:`to_pandas` gives them as a DataFrame.

    Attributes:
        records: the point records.
        axes: the dotted names of the grid axes, in grid order.
        total: the number of grid points (more than ``len(sweep)`` after an interrupt).
        interrupted: whether Ctrl-C stopped the sweep before every point finished.
    """

    def __init__(self, records: List[Dict[str, Any]], total: int, interrupted: bool) -> None:
        self.records = records
        self.total = total
        self.interrupted = interrupted
        self.axes = tuple(name for name, _ in records[0]["parameters"]) if records else ()

    def __len__(self) -> int:
        return len(self.records)

    def __iter__(self) -> Iterator[Dict[str, Any]]:
        return iter(self.records)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            return self.column(key)
        return self.records[key]

    @property
    def columns(self) -> List[str]:
        """The names :meth:`column` accepts."""
        metric_names: Dict[str, None] = {}
        for r in self.records:
            metric_names.update(dict.fromkeys(flat_floats(r.get("metrics") or {})))
        return (
            ["branch", "index", *self.axes, "converged", "stable", "heel_off", "period"]
            + ["newton_iterations", "spectral_radius", *SECTION_STATES, *metric_names, "status"]
        )

    def column(self, name: str) -> "np.ndarray":
        """One column as a numpy array (see the class docstring for the names)."""
        if name in ("converged", "stable", "heel_off"):
            return np.array([bool(r[name]) for r in self.records], dtype=bool)
        if name in ("branch", "index", "period", "newton_iterations"):
            return np.array([int(r[name]) for r in self.records], dtype=np.int64)
        if name == "status":
            return np.array([r["status"] for r in self.records], dtype=object)
        if name == "spectral_radius":
            return _floats(r["spectral_radius"] for r in self.records)
        if name in SECTION_STATES:
            i = SECTION_STATES.index(name)
            return _floats(r["fixed_point"][i] for r in self.records)
        if name in self.axes:
            return _floats(dict(r["parameters"])[name] for r in self.records)
        if name in self.columns:
            return _floats(flat_floats(r.get("metrics") or {}).get(name) for r in self.records)
        raise KeyError(f"no column {name!r} (columns: {', '.join(self.columns)})")

    @property
    def fixed_points(self) -> "np.ndarray":
        """The fixed points, shape (points, 3): θ1, θ2 (rad), θ̇1 (rad/s)."""
        return np.array([r["fixed_point"] for r in self.records], dtype=np.float64).reshape(-1, 3)

    @property
    def multipliers(self) -> List["np.ndarray"]:
        """The Floquet multipliers of each point (complex arrays; empty where no cycle)."""
        return [
            np.array([complex(re, im) for re, im in r["floquet_multipliers"]], dtype=np.complex128)
            for r in self.records
        ]

    def to_pandas(self) -> Any:
        """The columns as a ``pandas.DataFrame`` (needs pandas, which stride does not require)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Sweep.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame({name: self.column(name) for name in self.columns})

    def __repr__(self) -> str:
        found = int(self.column("converged").sum()) if self.records else 0
        state = ", interrupted" if self.interrupted else ""
        return f"<Sweep {len(self)}/{self.total} points over {', '.join(self.axes)}: {found} with a limit cycle{state}>"


def _floats(values: Any) -> "np.ndarray":
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def _axis(native: Any, name: str, values: AxisValues) -> Dict[str, Any]:
    (dotted, _), = _resolve(native, {name: 0.0})
    if isinstance(values, Mapping):
        unknown = set(values) - {"from", "to", "step"}
        if unknown:
            raise InputError(f"axis `{name}`: a range has keys from, to, step (not {', '.join(sorted(unknown))})", name)
        return {"parameter": dotted, **{k: float(v) for k, v in values.items()}}
    try:
        listed = [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]
    except (TypeError, ValueError) as e:
        raise InputError(f"axis `{name}`: values must be numbers ({e})", name) from None
    return {"parameter": dotted, "values": listed}


def _progress_callback(progress: Progress) -> Any:
    """(callback, close) for ``progress``: a tqdm bar when True and tqdm is installed."""
    if callable(progress):
        return progress, lambda: None
    if not progress:
        return None, lambda: None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, lambda: None
    bar: Dict[str, Any] = {}

    def update(done: int, total: int) -> None:
        if "bar" not in bar:
            bar["bar"] = tqdm(total=total, unit="point", desc="sweep")
        bar["bar"].update(done - bar["bar"].n)

    return update, lambda: bar["bar"].close() if "bar" in bar else None


def sweep(
    problem: Optional[Union[Walker, PathLike]] = None,
    *,
    continuation: Optional[str] = None,
    axes: Optional[Mapping[str, AxisValues]] = None,
    min_step_fraction: Optional[float] = None,
    threads: Optional[int] = None,
    progress: Progress = True,
) -> Sweep:
    """Solves a grid of parameters of the flat-foot walker by continuation (``stride sweep``).

    Args:
        problem: a :class:`stride.FlatFootWalker`, a problem file, a shipped name
            (``"stiffness_ratio"``) or ``None`` (the reference gait).
        continuation: the axis swept by continuation (keyword or dotted name); with one axis
            it may be left out.
        axes: ``{parameter: values}``; values are a sequence, or ``{"from", "to", "step"}``.
            Without ``axes`` the problem's own ``[sweep]`` table is run.
        min_step_fraction: the smallest continuation step as a fraction of the grid spacing
            (default 1/4).
        threads: worker threads (``None``: one per core). Results do not depend on it.
        progress: ``True`` for a tqdm bar when tqdm is installed, a callable
            ``progress(done, total)``, or ``False``.

    Raises:
        InputError: a bad axis, value or parameter name (``.field`` names it).
        SweepInterrupted: on Ctrl-C; its ``.partial`` holds the finished points.
    """
    native = as_native(problem)
    spec: Optional[Dict[str, Any]] = None
    if axes is not None:
        if not axes:
            raise InputError("axes: give at least one axis", "axes")
        listed = [_axis(native, name, values) for name, values in axes.items()]
        if continuation is None:
            if len(listed) != 1:
                raise InputError("continuation: name the axis swept by continuation", "continuation")
            dotted = listed[0]["parameter"]
        else:
            (dotted, _), = _resolve(native, {continuation: 0.0})
        spec = {"continuation": dotted, "axes": listed}
        if min_step_fraction is not None:
            spec["min_step_fraction"] = float(min_step_fraction)
    elif continuation is not None or min_step_fraction is not None:
        raise InputError("continuation and min_step_fraction need axes", "axes")
    callback, close = _progress_callback(progress)
    try:
        records, interrupted, total = _native.sweep(native, spec, threads, callback)
    finally:
        close()
    result = Sweep(list(records), total, interrupted)
    if interrupted:
        raise SweepInterrupted(result)
    return result
