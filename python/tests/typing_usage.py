"""What a user writes, type-checked against the package by mypy in CI (not run by pytest):
the stubs and annotations must accept it."""

from __future__ import annotations

from typing import Dict, List

import numpy as np

import stride

cycle: stride.LimitCycle = stride.FlatFootWalker(k_ft=0.25, ratio=5.0).limit_cycle()
theta1: float = cycle.fixed_point.theta1
moduli: np.ndarray = np.abs(cycle.multipliers)
metrics: Dict[str, float] = cycle.metrics
postures: List[str] = cycle.postures

walker: stride.FlatFootWalker = stride.FlatFootWalker.reference().with_(k_h=18.0)
simulation: stride.Simulation = walker.simulate(2)
forces: np.ndarray = simulation.normal_forces

study: stride.Sweep = stride.sweep("stiffness_ratio", threads=2, progress=False)
cot: np.ndarray = study["cot"]

optimum: stride.Optimum = stride.optimise(objective="cot", progress=False)
design: Dict[str, float] = optimum.design

planned: stride.Plan = stride.plan(nodes=12, scheme="trap", solver="sqp")
framework: stride.FrameworkPlan = stride.gcipm(nodes=40)
kneed: stride.KneedWalker = stride.KneedWalker.from_file("problems/prototype.toml")

try:
    stride.FlatFootWalker(k_ft=-1.0)
except stride.InputError as e:
    field: object = e.field
except stride.SolverError as e:
    status: str = e.status
