"""Published values of the thesis, for overlaying on stride's results."""

from __future__ import annotations

from typing import Any, Dict

import numpy as np

from . import _native


def thesis_tables() -> Dict[str, Any]:
    """Tables 3.3 and 3.4 (the stiffness-ratio study of Section 3.5.2).

    Returns ``{"ratios": array (5,), "stiffnesses": array (3,) in N·m/rad, "quantities":
    {name: {"symbol": str, "values": array (5, 4)}}}``; ``values[i, j]`` is the thesis's value
    at ratio ``ratios[i]`` and stiffness ``stiffnesses[j]``, column 3 the table's average. The
    names are stride's metrics in the thesis convention: ``step_length``, ``step_period``,
    ``froude``, ``w_act`` (J), ``cot``.
    """
    raw = _native.thesis_tables_3_3_3_4()
    return {
        "ratios": np.asarray(raw["ratios"], dtype=np.float64),
        "stiffnesses": np.asarray(raw["stiffnesses"], dtype=np.float64),
        "quantities": {
            name: {"symbol": q["symbol"], "values": np.asarray(q["values"], dtype=np.float64)}
            for name, q in raw["quantities"].items()
        },
    }
