"""`stride.sweep`: equal to `stride sweep`'s points bit for bit, independent of the thread
count, with the GIL released, progress reported and Ctrl-C keeping the finished points."""

from __future__ import annotations

import _thread
import json
import threading
import time
from pathlib import Path
from typing import Any, List, Tuple

import numpy as np
import pytest
import stride

from conftest import PROBLEMS, canonical

# Two branches (ratio 1 and 2) of four k_ft values each.
SWEEP = """
[sweep]
continuation = "actuation.k_ft"

[[sweep.axes]]
parameter = "actuation.k_ft"
values = [0.18, 0.2, 0.22, 0.24]

[[sweep.axes]]
parameter = "actuation.ratio"
values = [1.0, 2.0]
"""
AXES = {"k_ft": [0.18, 0.2, 0.22, 0.24], "ratio": [1.0, 2.0]}


def small_problem(tmp_path: Path) -> Path:
    text = (PROBLEMS / "reference_gait.toml").read_text()
    path = tmp_path / "small_sweep.toml"
    path.write_text(text + SWEEP)
    return path


def test_sweep_equals_the_cli(cli: Any, tmp_path: Path) -> None:
    path = small_problem(tmp_path)
    cli("sweep", str(path), "--out", str(tmp_path / "out"))
    theirs = json.loads((tmp_path / "out" / "points.json").read_text())["points"]
    from_file = stride.sweep(path, progress=False)
    from_keywords = stride.sweep(stride.FlatFootWalker.reference(), continuation="k_ft", axes=AXES, progress=False)
    assert len(from_file) == 8
    assert canonical(from_file.records) == canonical(theirs)
    assert canonical(from_keywords.records) == canonical(theirs)


def test_columns_and_thread_count(tmp_path: Path) -> None:
    one = stride.sweep(small_problem(tmp_path), threads=1, progress=False)
    two = stride.sweep(small_problem(tmp_path), threads=2, progress=False)
    assert canonical(one.records) == canonical(two.records)
    assert set(one.axes) == {"actuation.k_ft", "actuation.ratio"}
    assert list(one["actuation.ratio"]) == [1.0] * 4 + [2.0] * 4
    converged = one["converged"]
    assert converged.dtype == bool and converged.any()
    cot = one["cot"]
    assert np.isnan(cot[~converged]).all() and np.isfinite(cot[converged]).all()
    assert one.fixed_points.shape == (8, 3)
    frame = one.to_pandas()
    assert list(frame.columns) == one.columns and len(frame) == 8


def test_progress_callback_counts_every_point(tmp_path: Path) -> None:
    seen: List[Tuple[int, int]] = []
    stride.sweep(small_problem(tmp_path), progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (8, 8)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_the_gil_is_released_during_a_sweep(tmp_path: Path) -> None:
    ticks = 0
    running = True

    def count() -> None:
        nonlocal ticks
        while running:
            ticks += 1
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    start = time.perf_counter()
    stride.sweep(small_problem(tmp_path), threads=1, progress=False)
    elapsed = time.perf_counter() - start
    running = False
    counter.join()
    # Held for the whole sweep, the GIL would let the counter run only between polls.
    assert elapsed > 0.2 and ticks > 0.3 * elapsed / 0.001 / 2


def test_ctrl_c_keeps_the_finished_points(tmp_path: Path) -> None:
    def interrupt(done: int, total: int) -> None:
        if done == 1:
            _thread.interrupt_main()

    with pytest.raises(stride.SweepInterrupted) as e:
        stride.sweep(small_problem(tmp_path), threads=1, progress=interrupt)
    partial = e.value.partial
    assert isinstance(e.value, KeyboardInterrupt)
    assert partial.interrupted and partial.total == 8
    # The running branch finishes; the other is skipped.
    assert 1 <= len(partial) < 8
    assert len({r["branch"] for r in partial}) == 1
