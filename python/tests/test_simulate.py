"""`FlatFootWalker.simulate` samples the walk `stride simulate` writes."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import stride


def test_simulation_equals_the_cli_files(cli: Any, tmp_path: Path) -> None:
    cli("simulate", "problems/reference_gait.toml", "--steps", "3", "--out", str(tmp_path))
    rows = [r for r in csv.reader((tmp_path / "trajectory.csv").open()) if not r[0].startswith("#")]
    header, rows = rows[0], rows[1:]
    sim = stride.FlatFootWalker.reference().simulate(3)
    assert len(rows) == len(sim.t) and sim.steps == 3 and sim.failure is None
    for i, row in enumerate(rows):
        assert row[0] == f"{sim.t[i]:.6f}"
        assert row[1:13] == [f"{v:.9f}" for v in np.concatenate([sim.q[i], sim.qdot[i]])]
        assert row[13] == sim.posture[i]
        assert row[14:] == [f"{v:.6f}" for v in sim.normal_forces[i]]
    events = [r for r in csv.reader((tmp_path / "events.csv").open()) if not r[0].startswith("#")][1:]
    assert len(events) == len(sim.event_records)
    assert [int(r[0]) for r in events] == list(sim.events["step"])
    assert [r[2] for r in events] == list(sim.events["kind"])
    assert list(sim.to_pandas().columns) == header
