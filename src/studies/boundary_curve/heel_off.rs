//! The heel-off onset curve: cycles whose least stance-heel force in single support on the
//! flat foot (`SSP:L1F:L2S`) is zero, `g = min_t F_heel / (m g)`.
//!
//! Beyond the onset the heel lifts and the posture sequence changes, so `g` of the real step
//! map stops at zero; the condition is therefore evaluated with the stance heel held
//! bilaterally ([`SimSettings::hold_stance_heel`]), which leaves the step map unchanged where
//! `g > 0` and continues `g` smoothly through zero. One step on dual numbers over the three
//! states and both parameters gives `∂f/∂(u, x, y)` and `∂g/∂(u, x, y)` (the latter at the
//! minimising instant, see [`step_map::heel_force_minimum`]).

use super::{Condition, CurveError, Plane, Start};
use crate::hybrid::simulate::SimSettings;
use crate::hybrid::step_map;
use crate::studies::limit_cycle::sim_settings;
use crate::studies::sensitivity::SensitivityError;
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::PointResult;
use nalgebra::{DMatrix, DVector};
use stride_solvers::continuation::{Evaluation, ParametrisedMap};
use stride_solvers::newton::{self, solve_fixed_point, Status};
use stride_solvers::FlatDual;

/// Directions: the three states, `x`, `y`.
type D = FlatDual<5>;

/// The heel-off onset condition of a problem's cycles in the parameters `x` and `y`.
pub struct HeelOffCondition<'a>(Plane<'a>);

impl<'a> HeelOffCondition<'a> {
    /// The condition for `problem` with free parameters `x` and `y`.
    pub fn new(problem: &'a FlatFootSpec, x: &str, y: &str) -> Result<Self, SensitivityError> {
        let settings = SimSettings {
            hold_stance_heel: true,
            ..sim_settings(&problem.solver)
        };
        Plane::new(problem, x, y, settings).map(Self)
    }
}

impl Condition for HeelOffCondition<'_> {
    fn residual(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, CurveError> {
        let walker = self.0.walker((w[3], y), |k, v| D::variable(v, 3 + k))?;
        let us: [D; 3] = std::array::from_fn(|i| D::variable(w[i], i));
        let st = step_map::step(&walker, &us, &self.0.settings, None)?;
        let g = step_map::heel_force_minimum(&walker, &us, &self.0.settings)
            .ok_or(CurveError::NoFlatStance)?
            .force_ratio;
        let mut value = DVector::zeros(4);
        let mut jac_u = DMatrix::zeros(4, 4);
        let mut jac_lambda = DVector::zeros(4);
        let rows = st
            .u_next
            .iter()
            .map(|v| (v.re, v.eps))
            .chain([(g.re, g.eps)]);
        for (r, (v, d)) in rows.enumerate() {
            value[r] = v - if r < 3 { w[r] } else { 0.0 };
            for j in 0..4 {
                jac_u[(r, j)] = d[j] - f64::from(r == j && r < 3);
            }
            jac_lambda[r] = d[4];
        }
        Ok(Evaluation {
            value,
            jac_u,
            jac_lambda,
        })
    }
}

impl HeelOffCondition<'_> {
    /// The cycle of the held-heel step map at `(x, y)` by Newton's method from `u`, with its
    /// margin `g`; `None` if Newton does not converge.
    fn held_cycle(&self, x: f64, y: f64, u: [f64; 3]) -> Option<([f64; 3], f64)> {
        let residual =
            |v: &DVector<f64>| self.residual(&DVector::from_row_slice(&[v[0], v[1], v[2], x]), y);
        let found = solve_fixed_point(
            |v: &DVector<f64>, _| {
                residual(v).map(|e| {
                    let f = v + e.value.rows(0, 3);
                    let h = DMatrix::identity(3, 3) + e.jac_u.view((0, 0), (3, 3));
                    (f, Some(h))
                })
            },
            DVector::from_row_slice(&u),
            &newton::Settings::default(),
        );
        (found.status == Status::Converged).then_some(())?;
        let g = residual(&found.u).ok()?.value[3];
        Some(([found.u[0], found.u[1], found.u[2]], g))
    }

    /// The onset at `y` between the cycle `u` at `x_from` (no heel-off) and `x_to` (heel-off):
    /// the held family is followed in eight steps until its margin changes sign, then
    /// `R(·, y) = 0` is solved by Newton's method from the last positive point with `x`
    /// interpolated linearly. A description of the failure otherwise.
    fn onset_between(
        &self,
        y: f64,
        x_from: f64,
        x_to: f64,
        u: [f64; 3],
    ) -> Result<([f64; 3], f64), OnsetError> {
        const STEPS: usize = 8;
        let mut last = (x_from, u, f64::NAN);
        for k in 0..=STEPS {
            let x = x_from + (x_to - x_from) * k as f64 / STEPS as f64;
            let (u, g) = self
                .held_cycle(x, y, last.1)
                .ok_or(OnsetError::NoHeldCycle { x })?;
            if g > 0.0 {
                last = (x, u, g);
                continue;
            }
            if k == 0 {
                return Err(OnsetError::NotPositive { x });
            }
            let x0 = last.0 + last.2 / (last.2 - g) * (x - last.0);
            let w0 = DVector::from_row_slice(&[last.1[0], last.1[1], last.1[2], x0]);
            let map = super::Zeros(self);
            let found = solve_fixed_point(
                |w: &DVector<f64>, _| map.evaluate(w, y).map(|e| (e.value, Some(e.jac_u))),
                w0,
                &newton::Settings::default(),
            );
            if found.status != Status::Converged {
                return Err(OnsetError::Newton {
                    from: last.0,
                    to: x,
                    status: found.status,
                    iterations: found.iterations,
                    residual: found.residual,
                });
            }
            let w = found.u;
            return Ok(([w[0], w[1], w[2]], w[3]));
        }
        Err(OnsetError::StaysPositive { x: x_to })
    }
}

/// Why no heel-off onset was located between two sweep points (at values `x` of the
/// continuation parameter).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OnsetError {
    /// Newton found no held-heel cycle at `x`.
    #[error("no held-heel cycle at {x:.5}")]
    NoHeldCycle {
        /// The parameter value.
        x: f64,
    },
    /// The heel-force margin is not positive at the point without heel-off.
    #[error("the margin is not positive at {x:.5}")]
    NotPositive {
        /// The parameter value.
        x: f64,
    },
    /// Newton's method for the onset did not converge.
    #[error("Newton's method for the onset between {from:.5} and {to:.5}: {status} after {iterations} iterations (residual {residual:.2e})")]
    Newton {
        /// Last parameter value with a positive margin.
        from: f64,
        /// First parameter value with a non-positive margin.
        to: f64,
        /// How Newton ended.
        status: Status,
        /// Newton iterations.
        iterations: usize,
        /// `‖F(w) − w‖∞` at the last iterate.
        residual: f64,
    },
    /// The margin stays positive up to the point with heel-off.
    #[error("the margin stays positive up to {x:.5}")]
    StaysPositive {
        /// The parameter value of the point with heel-off.
        x: f64,
    },
}

/// The failures of [`CurveError::NoOnset`] as text: `at {y_name} = {y}: {why}`, joined by `; `.
pub(super) fn describe(y_name: &str, failures: &[(f64, OnsetError)]) -> String {
    failures
        .iter()
        .map(|(y, e)| format!("at {y_name} = {y}: {e}"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The heel-force margin `g` of the held-heel cycle on both sides of one curve point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignCheck {
    /// The curve point's `y`.
    pub y: f64,
    /// The curve point's `x`.
    pub x: f64,
    /// `g` at `x − δ` (`None` where Newton finds no held-heel cycle).
    pub below: Option<f64>,
    /// `g` at `x + δ`.
    pub above: Option<f64>,
}

impl SignCheck {
    /// `true` if the margin changes sign across the point: the onset lies within `±δ`.
    pub fn brackets(&self) -> bool {
        matches!((self.below, self.above), (Some(a), Some(b)) if a * b < 0.0)
    }
}

/// An independent check of a traced onset curve: at every curve point `(y, x)` the held-heel
/// cycle is solved by Newton's method (from the curve's cycle) at `x − δ` and `x + δ`, and its
/// margin `g` must change sign between them. Unlike comparing with a grid boundary (only known
/// to half a grid step), this places the curve to `δ`.
pub fn sign_checks(
    base: &FlatFootSpec,
    x_name: &str,
    y_name: &str,
    curve: &super::Curve,
    delta: f64,
) -> Result<Vec<SignCheck>, SensitivityError> {
    let condition = HeelOffCondition::new(base, x_name, y_name)?;
    Ok(curve
        .points
        .iter()
        .map(|p| {
            let g = |x: f64| condition.held_cycle(x, p.y, p.u).map(|(_, g)| g);
            SignCheck {
                y: p.y,
                x: p.x,
                below: g(p.x - delta),
                above: g(p.x + delta),
            }
        })
        .collect())
}

/// [`sign_checks`] as a Markdown section for `heel_off_curve.md`.
pub fn sign_check_table(checks: &[SignCheck], names: [&str; 2], delta: f64) -> String {
    let [x_name, y_name] = names;
    let fmt = |g: Option<f64>| g.map_or("no cycle".to_string(), |g| format!("{g:+.2e}"));
    let mut s = format!(
        "\n## The curve against the heel force on both sides\n\nAt every curve point the held-heel cycle is solved by Newton's method at {x_name} ∓ {delta:.0e} and its least stance-heel force over the weight, g, must change sign between the two: the onset then lies within ±{delta:.0e} of the curve (the grid comparison above can only tell half a grid step).\n\n| {y_name} | curve {x_name} | g at −{delta:.0e} | g at +{delta:.0e} | verdict |\n|---|---|---|---|---|\n"
    );
    for c in checks {
        let verdict = if c.brackets() {
            format!("onset within ±{delta:.0e}")
        } else {
            format!("**no sign change within ±{delta:.0e}**")
        };
        s += &format!(
            "| {:.5} | {:.5} | {} | {} | {verdict} |\n",
            c.y,
            c.x,
            fmt(c.below),
            fmt(c.above)
        );
    }
    let n = checks.iter().filter(|c| c.brackets()).count();
    s += &format!("\n{n} of {} curve points bracketed.\n", checks.len());
    s
}

/// The first point of the heel-off onset curve of a sweep: between a pair of converged
/// neighbours on a branch, one with single-support heel-off and one without, the onset is
/// located by [`HeelOffCondition::onset_between`]; pairs are tried by the distance of their
/// `y` from `middle` until one succeeds.
pub(crate) fn start<'a>(
    base: &'a FlatFootSpec,
    [x_name, y_name]: &[String; 2],
    points: &[PointResult],
    middle: f64,
) -> Option<Result<Start<'a>, CurveError>> {
    let y_of = |p: &PointResult| p.parameters[0].1;
    let x_of = |p: &PointResult| p.parameters[1].1;
    let mut cycles: Vec<&PointResult> = points
        .iter()
        .filter(|p| p.converged && p.period == 1)
        .collect();
    cycles.sort_by(|a, b| a.branch.cmp(&b.branch).then(x_of(a).total_cmp(&x_of(b))));
    let mut pairs: Vec<(&PointResult, &PointResult)> = cycles
        .windows(2)
        .filter(|ab| ab[0].branch == ab[1].branch && ab[0].heel_off != ab[1].heel_off)
        .map(|ab| {
            if ab[0].heel_off {
                (ab[1], ab[0])
            } else {
                (ab[0], ab[1])
            }
        })
        .collect();
    if pairs.is_empty() {
        return None;
    }
    pairs.sort_by(|a, b| {
        (y_of(a.0) - middle)
            .abs()
            .total_cmp(&(y_of(b.0) - middle).abs())
    });
    Some((|| {
        let condition = HeelOffCondition::new(base, x_name, y_name)?;
        let mut failures = Vec::new();
        for (without, with) in pairs {
            let y = y_of(without);
            match condition.onset_between(y, x_of(without), x_of(with), without.fixed_point) {
                Ok((u, x)) => {
                    return Ok(Start {
                        condition: Box::new(condition),
                        u,
                        x,
                        y,
                    })
                }
                Err(e) => failures.push((y, e)),
            }
        }
        Err(CurveError::NoOnset {
            parameter: y_name.clone(),
            failures,
        })
    })())
}
