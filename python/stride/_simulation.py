"""``FlatFootWalker.simulate``: a sampled walk of the Chapter 3 walker and its events."""

from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np


class Simulation:
    """A walk of the flat-foot walker from its guess, as ``stride simulate`` writes it.

    Trajectory (one row per sample, every ``dt`` = 2 ms):

    Attributes:
        t: time, s, shape (n,).
        q: generalized coordinates, shape (n, 6), columns ``coordinates``:
            ``x_h``, ``y_h`` (hip, m), ``theta1``, ``theta2`` (legs), ``theta_f1``,
            ``theta_f2`` (feet), rad. Legs keep their physical labels over the walk.
        qdot: their rates, m/s and rad/s, shape (n, 6).
        posture: the posture (contact mode) of each sample, e.g. ``"SSP:L1F:L2S"``.
        normal_forces: normal ground force, N, at heel 1, toe 1, heel 2, toe 2, shape (n, 4);
            0 out of contact.
        events: the event log as columns (numpy arrays of one entry per event): ``step``
            (from 1), ``t`` (s, since the step's start), ``kind``, ``point``, ``impact``,
            ``posture_after``, ``impulses`` (N·s at heel1, toe1, heel2, toe2; NaN where the
            event is no impact; shape (m, 4)), ``energy_loss`` (J, NaN likewise).
        event_records: the same events as dicts.
        steps: the number of steps completed.
        failure: why the walk ended early, or ``None``.
    """

    def __init__(self, data: Dict[str, Any]) -> None:
        self.coordinates = tuple(data["coordinates"])
        self.dt = float(data["dt"])
        self.t = np.asarray(data["t"], dtype=np.float64)
        self.q = np.asarray(data["q"], dtype=np.float64).reshape(-1, 6)
        self.qdot = np.asarray(data["qdot"], dtype=np.float64).reshape(-1, 6)
        self.posture = np.array(data["posture"], dtype=object)
        self.normal_forces = np.asarray(data["normal"], dtype=np.float64).reshape(-1, 4)
        self.event_records: List[Dict[str, Any]] = list(data["events"])
        self.events = _event_columns(self.event_records)
        self.steps = int(data["steps"])
        self.failure: Optional[str] = data["failure"]

    def to_pandas(self) -> Any:
        """The trajectory as a ``pandas.DataFrame`` (the columns of ``trajectory.csv``); needs
        pandas, which stride does not require."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Simulation.to_pandas needs pandas: pip install pandas") from e
        columns: Dict[str, Any] = {"t": self.t}
        columns.update({c: self.q[:, i] for i, c in enumerate(self.coordinates)})
        columns.update({"d" + c: self.qdot[:, i] for i, c in enumerate(self.coordinates)})
        columns["posture"] = self.posture
        for i, point in enumerate(("fn_heel1", "fn_toe1", "fn_heel2", "fn_toe2")):
            columns[point] = self.normal_forces[:, i]
        return pd.DataFrame(columns)

    def __repr__(self) -> str:
        ended = f"; ended early: {self.failure}" if self.failure else ""
        return f"<Simulation {self.steps} steps, {len(self.t)} samples, {len(self.event_records)} events{ended}>"


def _event_columns(records: List[Dict[str, Any]]) -> Dict[str, "np.ndarray"]:
    def kind_point(event: Any) -> Any:
        if isinstance(event, dict):
            return str(event.get("kind", "")), "" if event.get("point") is None else str(event["point"])
        return str(event), ""

    kinds = [kind_point(r["event"]) for r in records]
    nan4 = [float("nan")] * 4
    return {
        "step": np.array([r["step"] for r in records], dtype=np.int64),
        "t": np.array([r["t"] for r in records], dtype=np.float64),
        "kind": np.array([k for k, _ in kinds], dtype=object),
        "point": np.array([p for _, p in kinds], dtype=object),
        "impact": np.array([r["impact"] or "" for r in records], dtype=object),
        "posture_after": np.array([r["posture"] or "" for r in records], dtype=object),
        "impulses": np.array([r["impulses"] or nan4 for r in records], dtype=np.float64).reshape(-1, 4),
        "energy_loss": np.array(
            [np.nan if r["energy_loss"] is None else r["energy_loss"] for r in records], dtype=np.float64
        ),
    }
