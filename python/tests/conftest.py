"""Shared fixtures: the repository, and the `stride` command whose JSON the bindings must
equal bit for bit."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any, List

import pytest

REPO = Path(__file__).resolve().parents[2]
PROBLEMS = REPO / "problems"


def _cli() -> Path:
    """The `stride` binary: $STRIDE_CLI, else the newest of the workspace's debug and release
    builds (CI runs `cargo test` first, which builds the debug one)."""
    if "STRIDE_CLI" in os.environ:
        return Path(os.environ["STRIDE_CLI"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    built = [p for p in (target / "debug" / "stride", target / "release" / "stride") if p.exists()]
    if not built:
        pytest.fail(f"no stride binary under {target}: run `cargo build` (or set STRIDE_CLI)")
    return max(built, key=lambda p: p.stat().st_mtime)


@pytest.fixture(scope="session")
def cli() -> Any:
    """`cli(*args)` runs the command from the repository root and returns its stdout."""
    binary = _cli()

    def run(*args: str, check: bool = True) -> str:
        done = subprocess.run([str(binary), *args], cwd=REPO, capture_output=True, text=True)
        if check and done.returncode != 0:
            raise AssertionError(f"stride {' '.join(args)} failed ({done.returncode}): {done.stderr}")
        return done.stdout

    return run


def canonical(value: Any, drop: List[str] = ["wall_time_s"]) -> str:
    """JSON text of `value` with NaN as null and the keys in `drop` removed at every level (a
    key ending in `_time_s` too when `drop` holds `"*_time_s"`): two documents are equal bit
    for bit exactly when their canonical texts are (Python writes the shortest repr of each
    float, which identifies it)."""

    def dropped(key: str) -> bool:
        return key in drop or ("*_time_s" in drop and key.endswith("_time_s"))

    def clean(v: Any) -> Any:
        if isinstance(v, float) and math.isnan(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if not dropped(k)}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(value), sort_keys=True)
