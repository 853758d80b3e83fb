"""Fig. 3.5 of the thesis from Python: step length, step period and Froude number of the
flat-foot walker against the frontside ankle stiffness K_ft, one line per stiffness ratio
r = K_bk/K_ft, with the thesis's Tables 3.3/3.4 values overlaid (hollow squares).

    pip install ./python matplotlib
    python examples/python/stiffness_ratio.py --out fig_3_5.png

The study is the shipped problem `stiffness_ratio` (105 grid points, about 10 s on two cores).
"""

from __future__ import annotations

import argparse
from typing import Any, Dict, Tuple

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import stride

#: The panels of Fig. 3.5: metric, axis label (thesis convention).
PANELS = (
    ("step_length", "step length s_l = 2d/l"),
    ("step_period", "step period T/√(l/g)"),
    ("froude", "Froude number v = s_l/T"),
)


def run_study(threads: Any = None, progress: bool = True) -> stride.Sweep:
    """The stiffness-ratio sweep of Section 3.5.2 (problems/stiffness_ratio.toml)."""
    return stride.sweep("stiffness_ratio", threads=threads, progress=progress)


def branches(study: stride.Sweep) -> Dict[float, Tuple["np.ndarray", "np.ndarray"]]:
    """``{ratio: (k_ft values, row indices)}`` of the converged points, sorted by K_ft."""
    ratio, k_ft, converged = study["actuation.ratio"], study["actuation.k_ft"], study["converged"]
    out = {}
    for r in np.unique(ratio):
        rows = np.flatnonzero((ratio == r) & converged)
        rows = rows[np.argsort(k_ft[rows])]
        out[float(r)] = (k_ft[rows], rows)
    return out


def figure(study: stride.Sweep) -> Any:
    """The three panels, ours as lines and the thesis's values as hollow squares."""
    thesis = stride.thesis_tables()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (name, label), ax in zip(PANELS, axes):
        values = study[name]
        published = thesis["quantities"][name]["values"]
        for i, (r, (k, rows)) in enumerate(branches(study).items()):
            colour = colours[i % len(colours)]
            ax.plot(k, values[rows], "-o", ms=3, color=colour, label=f"r = {r:g}")
            j = int(np.flatnonzero(thesis["ratios"] == r)[0])
            ax.plot(thesis["stiffnesses"], published[j, :3], "s", mfc="none", ms=8, color=colour)
        ax.set_xlabel("K_ft [N·m/rad]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].plot([], [], "s", mfc="none", color="k", label="thesis (Tables 3.3/3.4)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 3.5: gait characteristics against the ankle stiffness (stride vs thesis)")
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="stiffness_ratio.png", help="figure file (PNG, SVG, PDF)")
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    matplotlib.use("Agg")  # a file, no window
    study = run_study(args.threads)
    print(study)
    figure(study).savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
