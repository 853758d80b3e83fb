//! The thesis's own gait planner (Sec. 2.2): the systematic trajectory-controlled framework on
//! the Gravity-Compensated Inverted Pendulum Model, as a baseline beside the NLP optimum.
//!
//! The framework, step by step as Sec. 2.2.6.2 lists it:
//! 1. the gait parameters `ω = (S_L, Z_hip*, H_m, T, 𝕏̇(0))` (Eq. 2.9; Eq. 2.25 by default);
//! 2. the boundary conditions of Table 2.1 and Eq. 2.23 ([`boundary`]);
//! 3. the framework equations (Eq. 2.20) on the GCIPM ([`pendulum`]) solved as a BVP whose
//!    four unknowns are the coefficients of the linear ZMP and `Ḣ` profiles ([`bvp`]);
//! 4. the hip and swing-ankle heights from their paths (Eqs. 2.11, 2.13; [`paths`]);
//! 5. the joint motion by inverse kinematics, and (for the checks of Sec. 2.3.1) the torques by
//!    inverse dynamics on the five-link model ([`joint_space`]).
//!
//! The result is a [`FrameworkGait`]: the same [`Point`]s as an NLP solution, so the planner's
//! metrics and figures apply unchanged, plus the GCIPM's own profiles.

pub mod boundary;
pub mod bvp;
pub mod joint_space;
pub mod paths;
pub mod pendulum;

use self::boundary::{boundary_conditions, BoundaryConditions};
use self::bvp::{FrameworkBvp, FrameworkNode};
use self::paths::{AnklePath, HipPath};
use self::pendulum::{Gcipm, Paths};
use super::metrics::{MetricsError, PlanMetrics, Point};
use super::GaitSpec;
use crate::models::five_link::NL;
use serde::Serialize;
use std::time::Instant;
use stride_solvers::root;

/// Initial task-space velocity `𝕏̇(0) = (Ẋ_hip, Ż_hip, ẋ_ankle, ż_ankle, θ̇_3)` of Eq. 2.25
/// \[m/s, m/s, m/s, m/s, rad/s\].
pub const THESIS_INITIAL_VELOCITY: [f64; NL] = [0.01, 0.01, 0.05, 0.05, 0.0];

/// Task velocity at `T⁻` printed in Table 2.3 \[m/s, m/s, m/s, m/s, rad/s\] (the torso rate
/// 0 by Eq. 2.10).
pub const THESIS_PRE_IMPACT_VELOCITY: [f64; NL] = [-0.02, -0.03, -0.01, 0.0, 0.0];

/// Number of BVP intervals by default (200, the size the timing target names).
pub const DEFAULT_INTERVALS: usize = 200;

/// Everything that defines a framework gait.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameworkSpec {
    /// Model, `S_L`, `Z_hip*`, `H_m`, `T` (the other fields of the NLP's specification, such
    /// as its limits, are used only to judge the result).
    pub gait: GaitSpec,
    /// `𝕏̇(0)`.
    pub initial_velocity: [f64; NL],
    /// Task velocity at `T⁻` to impose instead of Eq. 2.23's (e.g. Table 2.3's).
    pub pre_impact_velocity: Option<[f64; NL]>,
    /// Number of Hermite–Simpson intervals of the BVP (even, for Simpson's rule on the nodes).
    pub intervals: usize,
}

/// Why the framework produced no gait.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FrameworkError {
    /// A boundary posture cannot be reached by the legs.
    #[error("the posture at {0} is out of the legs' reach")]
    Unreachable(&'static str),
    /// A node of the solution cannot be reached by the legs.
    #[error("the posture at node {0} is out of the legs' reach")]
    UnreachableNode(usize),
    /// `J*` is singular (a straight knee).
    #[error("the task-space Jacobian J* is singular (a straight knee)")]
    SingularTaskJacobian,
    /// The impact map has no inverse at the touchdown posture.
    #[error("the impact map is not invertible at the touchdown posture")]
    ImpactNotInvertible,
    /// The impact model failed.
    #[error("impact: {0}")]
    Impact(String),
    /// A path slope `Ż/Ẋ` is undefined.
    #[error("{0}: the path slope is undefined (zero horizontal velocity)")]
    Slope(&'static str),
    /// The BVP did not converge.
    #[error("the BVP did not converge: {status} after {iterations} Newton iterations, residual {residual:.3e} (largest in {row})")]
    Bvp {
        /// Termination status.
        status: String,
        /// Newton iterations.
        iterations: usize,
        /// Max-norm of the residual.
        residual: f64,
        /// Name of the largest row.
        row: String,
    },
    /// The number of intervals is odd or below 2.
    #[error(
        "the BVP needs an even number of intervals ≥ 2 (Simpson's rule on the nodes), got {0}"
    )]
    Intervals(usize),
    /// The five-link dynamics failed at a node.
    #[error("five-link dynamics: {0}")]
    Dynamics(String),
}

/// The linear profiles the BVP found: `X_zmp = a t + b`, `Ḣ_Gy = c t + d` (Eqs. 2.15, 2.17).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Profiles {
    /// `(a, b)` \[m/s, m\].
    pub zmp: [f64; 2],
    /// `(c, d)` \[N·m/s, N·m\].
    pub momentum_rate: [f64; 2],
}

impl Profiles {
    /// `(a, b, c, d)`, the BVP's four unknowns in their order.
    pub fn coefficients(&self) -> [f64; 4] {
        [
            self.zmp[0],
            self.zmp[1],
            self.momentum_rate[0],
            self.momentum_rate[1],
        ]
    }
    /// `X_zmp(t)` \[m\].
    pub fn zmp_at(&self, t: f64) -> f64 {
        self.zmp[0] * t + self.zmp[1]
    }
    /// `Ḣ_Gy(t)` \[N·m\].
    pub fn momentum_rate_at(&self, t: f64) -> f64 {
        self.momentum_rate[0] * t + self.momentum_rate[1]
    }
}

/// How the BVP solve went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BvpReport {
    /// Newton iterations.
    pub iterations: usize,
    /// Max-norm of the final residual (defects and boundary rows).
    pub residual: f64,
    /// Unknowns (= rows).
    pub unknowns: usize,
    /// Wall time of the BVP solve \[s\].
    pub solve_time_s: f64,
    /// Wall time of inverse kinematics and dynamics \[s\].
    pub joint_space_time_s: f64,
}

/// A gait designed by the framework.
#[derive(Clone, Debug)]
pub struct FrameworkGait {
    /// The specification.
    pub spec: FrameworkSpec,
    /// Table 2.3's boundary conditions and Table 2.4's joint states.
    pub boundary: BoundaryConditions,
    /// Hip and swing-ankle paths.
    pub paths: Paths,
    /// The GCIPM's ZMP and momentum-rate profiles.
    pub profiles: Profiles,
    /// The BVP solution at its nodes.
    pub nodes: Vec<FrameworkNode>,
    /// The full-biped motion, torques and outputs at the nodes.
    pub points: Vec<Point>,
    /// The BVP solve.
    pub bvp: BvpReport,
}

impl FrameworkGait {
    /// The planner's metrics of the gait ([`super::metrics::metrics`] at its points).
    pub fn metrics(&self) -> Result<PlanMetrics, MetricsError> {
        super::metrics::metrics(&self.spec.gait, &self.points)
    }
}

/// The framework BVP of `spec` (steps 1–3 of the [module](self): boundary conditions, paths,
/// collocation), with the boundary conditions and paths it was built from.
pub fn framework_bvp(
    spec: &FrameworkSpec,
) -> Result<(FrameworkBvp, BoundaryConditions, Paths), FrameworkError> {
    if spec.intervals < 2 || !spec.intervals.is_multiple_of(2) {
        return Err(FrameworkError::Intervals(spec.intervals));
    }
    let g = &spec.gait;
    let model = &g.model;
    let bc = boundary_conditions(
        model,
        g.step_length,
        g.hip_height,
        &spec.initial_velocity,
        spec.pre_impact_velocity.as_ref(),
    )?;
    let slope = |v: &[f64; NL], z: usize, what: &'static str| {
        let s = v[z] / v[z - 1];
        if s.is_finite() {
            Ok(s)
        } else {
            Err(FrameworkError::Slope(what))
        }
    };
    let (start, end) = (&bc.start.velocity, &bc.before_impact.velocity);
    let hip = HipPath::new(
        g.step_length,
        g.hip_height,
        slope(start, 1, "hip at t = 0")?,
        slope(end, 1, "hip at t = T⁻")?,
    );
    let ankle = AnklePath::new(
        g.step_length,
        g.clearance,
        slope(start, 3, "swing ankle at t = 0")?,
        slope(end, 3, "swing ankle at t = T⁻")?,
    );
    let (Some(hip), Some(ankle)) = (hip, ankle) else {
        return Err(FrameworkError::Slope("paths"));
    };
    let paths = Paths { hip, ankle };
    let bvp = FrameworkBvp::new(Gcipm::of(model), paths, &bc, g.period, spec.intervals);
    Ok((bvp, bc, paths))
}

/// Designs the framework gait of `spec` (the five steps of the [module](self)).
pub fn plan(spec: &FrameworkSpec) -> Result<FrameworkGait, FrameworkError> {
    let model = &spec.gait.model;
    let (bvp, bc, paths) = framework_bvp(spec)?;
    let clock = Instant::now();
    let solution = root::solve(&bvp, &bvp.initial_guess(), &root::Settings::default());
    let solve_time_s = clock.elapsed().as_secs_f64();
    let nodes = bvp.nodes(&solution.x);
    let (true, Some(nodes)) = (solution.converged(), nodes) else {
        return Err(FrameworkError::Bvp {
            status: solution.status.to_string(),
            iterations: solution.iterations,
            residual: solution.residual,
            row: bvp.row_name(solution.worst_row),
        });
    };
    let clock = Instant::now();
    let points = joint_space::joint_motion(model, &paths, &nodes)?;
    let joint_space_time_s = clock.elapsed().as_secs_f64();
    let p = |i| solution.x[bvp.parameter(i)];
    Ok(FrameworkGait {
        spec: spec.clone(),
        boundary: bc,
        paths,
        profiles: Profiles {
            zmp: [p(0), p(1)],
            momentum_rate: [p(2), p(3)],
        },
        nodes,
        points,
        bvp: BvpReport {
            iterations: solution.iterations,
            residual: solution.residual,
            unknowns: solution.x.len(),
            solve_time_s,
            joint_space_time_s,
        },
    })
}

/// Why the framework gait gives no start point for the NLP ([`nlp_start`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StartError {
    /// The framework produced no gait on the NLP's grid.
    #[error("the framework gait: {0}")]
    Framework(FrameworkError),
    /// The gait could not be assembled into an NLP vector.
    #[error(transparent)]
    Assemble(#[from] super::guess::GuessError),
}

/// A start point for the NLP of `nlp` from the framework gait of `spec`: the framework solved
/// on the NLP's grid (its `N` intervals, so the nodes coincide), its angles, rates and
/// torques assembled as by [`super::guess::assemble`] (work slacks from the joint powers, HS
/// midpoint torques averaged).
pub fn nlp_start(nlp: &super::nlp::GaitNlp, spec: &FrameworkSpec) -> Result<Vec<f64>, StartError> {
    let on_grid = FrameworkSpec {
        intervals: nlp.spec().intervals,
        ..spec.clone()
    };
    let gait = plan(&on_grid).map_err(StartError::Framework)?;
    let pick = |f: fn(&Point) -> [f64; NL]| gait.points.iter().map(f).collect::<Vec<_>>();
    Ok(super::guess::assemble(
        nlp,
        &pick(|p| p.theta),
        &pick(|p| p.omega),
        &pick(|p| p.tau),
    )?)
}
