#!/bin/bash
# Regenerates every figure and report under results/ (about 15 minutes on 2 cores), then the
# gallery results/README.md. Each command is also the one the gallery names for its figures.
#
#   cargo build --release && results/regenerate.sh
#
# STRIDE overrides the binary (default target/release/stride). Not rerun here:
# results/reference_gait.md (`stride calibrate problems/reference_gait.toml --write --report
# results/reference_gait.md` rewrites the problem file), results/five_link/comparison.md
# (`python3 results/five_link/make_comparison.py`) and results/bench/ (criterion, see each file).
set -euo pipefail
cd "$(dirname "$0")/.."
s=${STRIDE:-target/release/stride}
"$s" sweep problems/stiffness_ratio.toml --out results/stiffness_ratio
"$s" sweep problems/heel_off_onset.toml --out results/heel_off_onset
"$s" sweep problems/stiffness_plane.toml --out results/stiffness_plane
"$s" optimise --objective cot --out results/optimise --report results/optimise/cot.md
"$s" optimise problems/cot_min_froude.toml --out results/optimise/cot_min_froude \
    --report results/optimise/cot_min_froude.md
"$s" prototype-report
"$s" optimise problems/prototype.toml --objective cot --out results/prototype/optimise \
    --report results/prototype/optimise/report.md
"$s" optimise problems/prototype.toml --objective cot \
    --variables hip.stiffness,hip.amplitude,hip.motor_delay \
    --out results/prototype/optimise_spring --report results/prototype/optimise_spring/report.md
"$s" gcipm-report
"$s" plan --nodes 40 --scheme trap --format json --out results/five_link/ref_trap_n40
"$s" plan --nodes 40 --scheme hs --format json --out results/five_link/ref_hs_n40
"$s" gallery
