//! Identification of the parameters Table 3.2 leaves out (`K_h`, `B_a`) from the reference gait
//! of Section 3.5.1.
//!
//! Method: weighted nonlinear least squares on the relative residuals
//! `(ours − thesis)/|thesis|` of the six independent reference numbers — the fixed point
//! `(θ1, θ2, θ̇1)`, the normalized step length and period, and `W_act` — over `(ln K_h, ln B_a)`
//! (logarithms keep both positive), by Levenberg–Marquardt with central-difference Jacobians.
//! Each residual evaluation is a full Newton–Poincaré solve, warm-started from the previous
//! fixed point. The Froude number and the cost of transport follow from the fitted numbers and
//! are reported, not fitted. If the starting values admit no limit cycle, a coarse grid over
//! `K_h × B_a` supplies the start with the smallest cost.

use crate::check::{Checker, FieldError};
use crate::gait::GaitMetrics;
use crate::models::flat_foot::FootMassReference;
use crate::studies::limit_cycle::{self, LimitCycleReport, LimitCycleStatus, Metrics};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{check_parameter, problem_at, VariantError};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::BTreeMap;
use stride_solvers::least_squares::{self, Status};

/// A published reference number.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Target {
    /// Name, as in the reports.
    pub name: &'static str,
    /// Thesis value.
    pub thesis: f64,
    /// Whether it enters the fit (the others are derived from fitted ones).
    pub fitted: bool,
}

/// The reference gait of Section 3.5.1 (Eq. 3.21 and the text after it).
pub const REFERENCE_TARGETS: [Target; 8] = [
    Target {
        name: "theta1",
        thesis: 0.1942,
        fitted: true,
    },
    Target {
        name: "theta2",
        thesis: -0.2166,
        fitted: true,
    },
    Target {
        name: "dtheta1",
        thesis: -0.7119,
        fitted: true,
    },
    Target {
        name: "step_length",
        thesis: 0.82,
        fitted: true,
    },
    Target {
        name: "step_period",
        thesis: 1.95,
        fitted: true,
    },
    Target {
        name: "w_act",
        thesis: 0.3841,
        fitted: true,
    },
    Target {
        name: "froude",
        thesis: 0.42,
        fitted: false,
    },
    Target {
        name: "cot",
        thesis: 0.0299,
        fitted: false,
    },
];

/// Our value of a target from a fixed point and its metrics.
pub fn value_of(name: &str, u: &[f64; 3], m: &GaitMetrics) -> f64 {
    match name {
        "theta1" => u[0],
        "theta2" => u[1],
        "dtheta1" => u[2],
        "step_length" => m.step_length,
        "step_period" => m.step_period,
        "w_act" => m.w_act,
        "froude" => m.froude,
        "cot" => m.cot,
        _ => f64::NAN,
    }
}

/// Record of a `stride calibrate` run, kept in the problem file it produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRecord {
    /// Method and settings, in words.
    pub method: String,
    /// Command that regenerates it.
    pub command: String,
    /// Parameters fitted (dotted names).
    pub fitted: Vec<String>,
    /// Weighted least-squares cost `½ Σ r_i²` at the optimum.
    pub cost: f64,
    /// Relative residual (ours − thesis) / thesis per target.
    pub residuals: BTreeMap<String, f64>,
    /// Optimiser iterations.
    pub iterations: usize,
}

impl CalibrationRecord {
    /// Checks the record: fitted names are parameters, the cost is finite and ≥ 0, residuals
    /// are finite and named after calibration targets; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (i, name) in self.fitted.iter().enumerate() {
            check_parameter(&format!("calibration.fitted[{i}]"), name)?;
        }
        let mut c = Checker::default();
        c.non_negative("calibration.cost", self.cost);
        for (name, v) in &self.residuals {
            let field = format!("calibration.residuals.{name}");
            if REFERENCE_TARGETS.iter().any(|t| t.name == name) {
                c.finite(&field, *v);
            } else {
                let known: Vec<&str> = REFERENCE_TARGETS.iter().map(|t| t.name).collect();
                c.fail(
                    &field,
                    format!("is not a calibration target (known: {})", known.join(", ")),
                );
            }
        }
        c.result()
    }
}

/// Outcome of a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// Fitted `K_h` [N·m/rad].
    pub k_h: f64,
    /// Fitted `B_a` [N·m·s/rad].
    pub b_a: f64,
    /// Fixed point at the fitted parameters.
    pub fixed_point: [f64; 3],
    /// Metrics at the fitted parameters.
    pub metrics: GaitMetrics,
    /// `(name, thesis, ours)` for every target.
    pub comparison: Vec<(String, f64, f64)>,
    /// Record to store in the problem file.
    pub record: CalibrationRecord,
    /// Where the fit started `(K_h, B_a)`.
    pub start: [f64; 2],
}

/// Why calibration failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// No limit cycle anywhere on the start grid.
    #[error("no limit cycle found for any start (K_h, B_a) on the search grid (last: {0})")]
    NoStart(#[source] CalibrationPointError),
    /// The optimiser failed (its message).
    #[error("least-squares fit failed: {0}")]
    Fit(String),
    /// The fitted values have no limit cycle.
    #[error("least-squares fit failed: at the optimum: {0}")]
    AtOptimum(#[source] CalibrationPointError),
}

/// Why a point `(K_h, B_a)` of the calibration has no limit cycle.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationPointError {
    /// The values give an invalid problem.
    #[error(transparent)]
    Variant(#[from] VariantError),
    /// Newton–Poincaré found no limit cycle there.
    #[error("no limit cycle at K_h = {k_h}, B_a = {b_a}: {status}")]
    NoCycle {
        /// Hip stiffness `K_h` [N·m/rad].
        k_h: f64,
        /// Ankle damping `B_a` [N·m·s/rad].
        b_a: f64,
        /// How the solve ended.
        status: LimitCycleStatus,
    },
}

/// Fixed point and metrics of `p` with `(K_h, B_a)` set (the variant validated like a problem
/// file), Newton from `guess`; or why there is none.
fn solve_at(
    p: &FlatFootSpec,
    k_h: f64,
    b_a: f64,
    guess: [f64; 3],
) -> Result<([f64; 3], GaitMetrics), CalibrationPointError> {
    let names = ["actuation.k_h".to_string(), "actuation.b_a".to_string()];
    let q = problem_at(p, &names, &[k_h, b_a])?;
    let r = limit_cycle::flat_foot(&q, guess);
    match (r.converged, r.metrics) {
        (true, Some(Metrics::FlatFoot(m))) => Ok((r.fixed_point.flat_foot_state(), m)),
        _ => Err(CalibrationPointError::NoCycle {
            k_h,
            b_a,
            status: r.status,
        }),
    }
}

fn residuals(u: &[f64; 3], m: &GaitMetrics) -> Vec<f64> {
    REFERENCE_TARGETS
        .iter()
        .filter(|t| t.fitted)
        .map(|t| (value_of(t.name, u, m) - t.thesis) / t.thesis.abs())
        .collect()
}

/// Runs the calibration of `K_h` and `B_a` for problem `p`; `command` is recorded.
pub fn calibrate(p: &FlatFootSpec, command: &str) -> Result<Calibration, CalibrationError> {
    let guess0 = [p.guess.theta1, p.guess.theta2, p.guess.dtheta1];
    let cost_at = |kh: f64, ba: f64| {
        solve_at(p, kh, ba, guess0)
            .map(|(u, m)| 0.5 * residuals(&u, &m).iter().map(|r| r * r).sum::<f64>())
    };
    let mut start = [p.actuation.k_h, p.actuation.b_a];
    if p.actuation.k_h <= 0.0 || p.actuation.b_a <= 0.0 || cost_at(start[0], start[1]).is_err() {
        // The cheapest start with a cycle, else the last failure.
        let mut best: Option<Result<(f64, [f64; 2]), CalibrationPointError>> = None;
        for kh in [2.0, 4.0, 8.0, 12.0, 16.0, 24.0, 32.0] {
            for ba in [0.001, 0.003, 0.01, 0.03] {
                match cost_at(kh, ba) {
                    Ok(c) if matches!(&best, Some(Ok((b, _))) if *b <= c) => {}
                    Ok(c) => best = Some(Ok((c, [kh, ba]))),
                    Err(e) if !matches!(best, Some(Ok(_))) => best = Some(Err(e)),
                    Err(_) => {}
                }
            }
        }
        start = best
            .expect("the start grid has points")
            .map_err(CalibrationError::NoStart)?
            .1;
    }
    let warm = RefCell::new(guess0);
    let fit = least_squares::levenberg_marquardt(
        |x: &[f64]| {
            let g = *warm.borrow();
            let (u, m) = solve_at(p, x[0].exp(), x[1].exp(), g)
                .or_else(|_| solve_at(p, x[0].exp(), x[1].exp(), guess0))?;
            *warm.borrow_mut() = u;
            Ok::<_, CalibrationPointError>(residuals(&u, &m))
        },
        &[start[0].ln(), start[1].ln()],
        &least_squares::Settings {
            fd_step: 1e-4,
            step_tol: 1e-7,
            ..Default::default()
        },
    );
    if let Status::Failed(msg) = &fit.status {
        return Err(CalibrationError::Fit(msg.clone()));
    }
    let (k_h, b_a) = (fit.x[0].exp(), fit.x[1].exp());
    let (u, m) = solve_at(p, k_h, b_a, *warm.borrow()).map_err(CalibrationError::AtOptimum)?;
    let comparison: Vec<(String, f64, f64)> = REFERENCE_TARGETS
        .iter()
        .map(|t| (t.name.to_string(), t.thesis, value_of(t.name, &u, &m)))
        .collect();
    let record = CalibrationRecord {
        method: format!(
            "Levenberg-Marquardt on relative residuals of {} over (ln K_h, ln B_a), central-difference Jacobian (step 1e-4), each residual a Newton-Poincare solve (|du| < {:e}); start K_h = {}, B_a = {}; status {}",
            REFERENCE_TARGETS.iter().filter(|t| t.fitted).map(|t| t.name).collect::<Vec<_>>().join(", "),
            p.solver.newton_tol,
            start[0],
            start[1],
            fit.status
        ),
        command: command.to_string(),
        fitted: vec!["actuation.k_h".into(), "actuation.b_a".into()],
        cost: fit.cost,
        residuals: comparison
            .iter()
            .map(|(n, t, o)| (n.clone(), (o - t) / t.abs()))
            .collect(),
        iterations: fit.iterations,
    };
    Ok(Calibration {
        k_h,
        b_a,
        fixed_point: u,
        metrics: m,
        comparison,
        record,
        start,
    })
}

/// The fitted walker's cycle under both readings of where Table 3.2 measures the foot's centre
/// of mass `l_fc` from: the prose says the toe, Eq. 3.9 and Appendix C the ankle (our default).
#[derive(Clone, Debug)]
pub struct FootMassReadings {
    /// `l_fc` from the ankle.
    pub ankle: LimitCycleReport,
    /// `l_fc` from the toe.
    pub toe: LimitCycleReport,
}

/// The cycles of `p` with the fitted `K_h`, `B_a` of `cal` under both foot-mass readings, each
/// by Newton from the fitted fixed point.
pub fn foot_mass_readings(p: &FlatFootSpec, cal: &Calibration) -> FootMassReadings {
    let reading = |from: FootMassReference| {
        let mut q = p.clone();
        q.actuation.k_h = cal.k_h;
        q.actuation.b_a = cal.b_a;
        q.geometry.foot_mass_from = from;
        limit_cycle::flat_foot(&q, cal.fixed_point)
    };
    FootMassReadings {
        ankle: reading(FootMassReference::Ankle),
        toe: reading(FootMassReference::Toe),
    }
}
