//! Families of flat-foot limit cycles in one actuation parameter, for pseudo-arclength
//! continuation ([`stride_solvers::continuation`]).
//!
//! [`Family`] is the step map `u ↦ f(u, λ)` on the Poincaré section `u = (θ1, θ2, θ̇1)` with
//! one actuation parameter `λ` (e.g. `K_ft` [N·m/rad] or the stiffness ratio `r` [–]) left free.
//! One step on dual numbers with four directions (three states, the parameter) gives `f`,
//! `∂f/∂u` and `∂f/∂λ` exactly. The step map is smooth only while the posture sequence of the
//! step does not change, so [`trace`] records the sequence at every accepted point and reports
//! where it changes, beside the fold, flip and Neimark–Sacker points of the continuation.

use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map;
use crate::hybrid::Failure;
use crate::studies::limit_cycle::{sim_settings, walker};
use crate::studies::sensitivity::{seeded, SensitivityError};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::VariantError;
use nalgebra::{Const, DMatrix, DVector, U1};
use num_dual::DualSVec64;
use serde::{Deserialize, Serialize};
use stride_solvers::continuation::{
    continue_branch, Bifurcation, BifurcationKind, Branch, Evaluation, Location, ParametrisedMap,
    Settings, Status,
};

/// Three state directions and the parameter.
type D = DualSVec64<4>;

/// The step map of a flat-foot problem with actuation parameter `parameter` free.
pub struct Family<'a> {
    problem: &'a FlatFootSpec,
    parameter: String,
    settings: SimSettings,
}

impl<'a> Family<'a> {
    /// The family of `problem` in `parameter` (one of
    /// [`DIFFERENTIABLE`](crate::studies::sensitivity::DIFFERENTIABLE)); `Err` names a
    /// parameter without an exact derivative.
    pub fn new(problem: &'a FlatFootSpec, parameter: &str) -> Result<Self, SensitivityError> {
        let act = problem.actuation.actuation();
        seeded::<f64>(&act, &[parameter.to_string()], |_, v| v)?;
        Ok(Self {
            problem,
            parameter: parameter.to_string(),
            settings: sim_settings(&problem.solver),
        })
    }

    /// The problem with the free parameter set to `lambda`, validated like a problem file.
    pub fn problem_at(&self, lambda: f64) -> Result<FlatFootSpec, VariantError> {
        crate::studies::sweep::problem_at(
            self.problem,
            std::slice::from_ref(&self.parameter),
            &[lambda],
        )
    }

    /// Posture sequence of one step from `u` at `lambda`, or why the step fails.
    pub fn postures(&self, u: &[f64; 3], lambda: f64) -> Result<Vec<String>, FamilyError> {
        let p = self.problem_at(lambda)?;
        Ok(step_map::step(&walker(&p), u, &self.settings, None)
            .map(|s| s.postures.into_iter().map(|n| n.0).collect())?)
    }
}

/// Why the step map of a [`Family`] cannot be evaluated at a point.
#[derive(Clone, Debug, thiserror::Error)]
pub enum FamilyError {
    /// The parameter value gives an invalid problem.
    #[error(transparent)]
    Variant(#[from] VariantError),
    /// The parameter has no exact derivative.
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    /// The step could not be simulated.
    #[error(transparent)]
    Step(#[from] Failure),
}

impl ParametrisedMap for Family<'_> {
    type Error = FamilyError;
    fn evaluate(&self, u: &DVector<f64>, lambda: f64) -> Result<Evaluation, FamilyError> {
        // The validation of a problem variant refuses non-physical values (e.g. K_ft ≤ 0).
        let p = self.problem_at(lambda)?;
        let act = seeded(
            &p.actuation.actuation(),
            std::slice::from_ref(&self.parameter),
            |_, v| D::from_re(v).derivative(3),
        )?;
        let w = Walker {
            geometry: p.geometry.clone(),
            actuation: act,
            fall_angle: p.fall_angle_deg.to_radians(),
        };
        let us: [D; 3] = std::array::from_fn(|i| D::from_re(u[i]).derivative(i));
        let st = step_map::step(&w, &us, &self.settings, None)?;
        let mut jac_u = DMatrix::zeros(3, 3);
        let mut jac_lambda = DVector::zeros(3);
        for (r, x) in st.u_next.iter().enumerate() {
            let g = x.eps.unwrap_generic(Const::<4>, U1);
            for c in 0..3 {
                jac_u[(r, c)] = g[c];
            }
            jac_lambda[r] = g[3];
        }
        Ok(Evaluation {
            value: DVector::from_iterator(3, st.u_next.iter().map(|x| x.re)),
            jac_u,
            jac_lambda,
        })
    }
}

/// A point of a traced family with its step's posture sequence.
#[derive(Clone, Debug)]
pub struct TracedPoint {
    /// Parameter value.
    pub lambda: f64,
    /// Fixed point `(θ1, θ2, θ̇1)`.
    pub u: [f64; 3],
    /// Floquet multipliers `(re, im)`, by decreasing modulus.
    pub multipliers: Vec<(f64, f64)>,
    /// Arclength from the start.
    pub arclength: f64,
    /// Posture sequence of the step (or why the f64 step fails there).
    pub postures: Result<Vec<String>, FamilyError>,
}

/// A family traced from a converged cycle, with the posture changes along it.
#[derive(Clone, Debug)]
pub struct Trace {
    /// Accepted points.
    pub points: Vec<TracedPoint>,
    /// Folds, flips and Neimark–Sacker points, in order.
    pub bifurcations: Vec<Bifurcation>,
    /// Indices `i` where the posture sequence of point `i` differs from point `i − 1`.
    pub posture_changes: Vec<usize>,
    /// Why the continuation stopped.
    pub stop: Status,
}

/// Continues the family of `problem` in `parameter` through the cycle `u0` at `lambda0`, towards
/// increasing `lambda` if `forward`.
pub fn trace(
    family: &Family<'_>,
    u0: [f64; 3],
    lambda0: f64,
    forward: bool,
    settings: &Settings,
) -> Trace {
    let Branch {
        points,
        bifurcations,
        status: stop,
        ..
    } = continue_branch(
        family,
        &DVector::from_row_slice(&u0),
        lambda0,
        forward,
        settings,
    );
    let points: Vec<TracedPoint> = points
        .into_iter()
        .map(|p| {
            let u = [p.u[0], p.u[1], p.u[2]];
            TracedPoint {
                postures: family.postures(&u, p.lambda),
                lambda: p.lambda,
                u,
                multipliers: p.multipliers,
                arclength: p.arclength,
            }
        })
        .collect();
    // A failing step's sequence is its message: two failures that print alike are no change.
    let sequence = |p: &TracedPoint| p.postures.as_ref().map_err(ToString::to_string).cloned();
    let posture_changes = (1..points.len())
        .filter(|&i| sequence(&points[i]) != sequence(&points[i - 1]))
        .collect();
    Trace {
        points,
        bifurcations,
        posture_changes,
        stop,
    }
}

/// What arclength continuation from a converged neighbour found about a grid point where
/// natural-parameter continuation failed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Settlement {
    /// The family passes the point: its cycle was corrected there by Newton.
    Found {
        /// Parameter value of the neighbour the family was traced from.
        from: f64,
    },
    /// The family turns back at a fold before reaching the point: the located turning point
    /// has a real multiplier at +1 (checked, see `solvers::continuation`).
    Fold {
        /// Neighbour traced from.
        from: f64,
        /// Parameter value of the fold.
        at: f64,
    },
    /// The family turns back before reaching the point, but no multiplier is at +1 where it
    /// turns (a kink of the piecewise-smooth step map, say) or the turning point could not be
    /// located on the branch: a turning point of unknown type.
    TurningPoint {
        /// Neighbour traced from.
        from: f64,
        /// Parameter value of the turning point.
        at: f64,
        /// `true` if `at` comes from linear interpolation (refinement on the branch failed).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        interpolated: bool,
    },
    /// A multiplier passes through −1 before the point (period doubling).
    Flip {
        /// Neighbour traced from.
        from: f64,
        /// Parameter value of the flip.
        at: f64,
        /// `true` if `at` comes from linear interpolation (refinement on the branch failed).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        interpolated: bool,
    },
    /// The family ends before the point: the step map stops existing there (running, a
    /// contact failure, a fall, a posture the section cannot follow).
    Ends {
        /// Neighbour traced from.
        from: f64,
        /// Parameter value of the last point of the family.
        at: f64,
        /// Why the step map fails just beyond it.
        reason: String,
    },
}

impl Settlement {
    /// One sentence for a point's status; `name` is the parameter's dotted name.
    pub fn describe(&self, name: &str) -> String {
        let short = name.rsplit('.').next().unwrap_or(name);
        match self {
            Settlement::Found { from } => {
                format!("found by arclength continuation from {short} = {from}")
            }
            Settlement::Fold { from, at } => format!(
                "fold: the family traced from {short} = {from} turns back at {short} = {at:.5}"
            ),
            Settlement::TurningPoint {
                from,
                at,
                interpolated,
            } => format!(
                "turning point of unknown type (no multiplier at +1 there): the family traced \
                 from {short} = {from} turns back at {short} = {at:.5}{}",
                caveat(*interpolated)
            ),
            Settlement::Flip {
                from,
                at,
                interpolated,
            } => format!(
                "flip: the family traced from {short} = {from} period-doubles at {short} = \
                 {at:.5}{}",
                caveat(*interpolated)
            ),
            Settlement::Ends { from, at, reason } => format!(
                "the family traced from {short} = {from} ends at {short} = {at:.5} ({reason})"
            ),
        }
    }
}

/// The report's caveat for a location found by interpolation.
fn caveat(interpolated: bool) -> &'static str {
    if interpolated {
        Location::Interpolated.caveat()
    } else {
        Location::Refined.caveat()
    }
}

/// Continuation settings for settling grid points up to `farthest` from a neighbour at
/// `from`: steps of at most a fifth of the distance `d`, down to `1e-4·d` (where the family
/// ends is located to that), stopping at the first fold, λ bounded to the interval between
/// them widened by `d` on the neighbour's side and by `1e-3·d` beyond the farthest point.
fn settle_settings(from: f64, farthest: f64) -> Settings {
    let d = (farthest - from).abs();
    let (lo, hi) = if farthest > from {
        (from - d, farthest + 1e-3 * d)
    } else {
        (farthest - 1e-3 * d, from + d)
    };
    Settings {
        initial_step: 0.25 * d,
        max_step: 0.2 * d,
        min_step: 1e-4 * d,
        max_points: 60,
        tolerance: 1e-9,
        lambda_min: lo,
        lambda_max: hi,
        stop_at_fold: true,
        ..Settings::default()
    }
}

/// What a trace says about a grid point, with the cycle state interpolated there when the
/// family passes it (a start for Newton).
pub type Verdict = (Settlement, Option<[f64; 3]>);

/// What a trace from `from` says about `target`, with the cycle state interpolated at
/// `target` when the family passes it (a start for Newton there).
fn verdict(tr: &Trace, from: f64, target: f64) -> Verdict {
    let side = |l: f64| (l - target).signum();
    let start_side = side(from);
    let crossing = (1..tr.points.len()).find(|&i| side(tr.points[i].lambda) != start_side);
    let first_event = tr
        .bifurcations
        .iter()
        .find(|b| b.kind != BifurcationKind::NeimarkSacker);
    if let Some(b) = first_event.filter(|b| crossing.is_none_or(|c| b.after <= c)) {
        let at = b.lambda;
        let interpolated = b.location == Location::Interpolated;
        return match b.kind {
            BifurcationKind::Flip => (
                Settlement::Flip {
                    from,
                    at,
                    interpolated,
                },
                None,
            ),
            BifurcationKind::Fold => (Settlement::Fold { from, at }, None),
            _ => (
                Settlement::TurningPoint {
                    from,
                    at,
                    interpolated,
                },
                None,
            ),
        };
    }
    if let Some(c) = crossing {
        let (a, b) = (&tr.points[c - 1], &tr.points[c]);
        let w = (target - a.lambda) / (b.lambda - a.lambda);
        let u = std::array::from_fn(|k| a.u[k] + w * (b.u[k] - a.u[k]));
        return (Settlement::Found { from }, Some(u));
    }
    let at = tr.points.last().map_or(from, |p| p.lambda);
    let mut reason = match &tr.stop {
        Status::StepTooSmall(m) | Status::Start(m) => m.clone(),
        Status::MaxPoints => "the trace reached its point limit".into(),
        Status::LambdaRange | Status::Fold => {
            "the family returns without reaching the point".into()
        }
    };
    // The step map is only piecewise smooth: say where its posture sequence changed.
    for &i in &tr.posture_changes {
        let seq = |k: usize| match &tr.points[k].postures {
            Ok(v) => v.join("→"),
            Err(e) => format!("a failing step ({e})"),
        };
        reason += &format!(
            "; the step's posture sequence changes near {:.5} from {} to {}",
            tr.points[i].lambda,
            seq(i - 1),
            seq(i)
        );
    }
    (Settlement::Ends { from, at, reason }, None)
}

/// Traces the family once from the cycle `u0` at `from` towards `targets` (all on one side of
/// `from`) and says what lies at each; the trace is returned for the figures.
pub fn settle(
    family: &Family<'_>,
    u0: [f64; 3],
    from: f64,
    targets: &[f64],
) -> (Vec<Verdict>, Trace) {
    let farthest = targets
        .iter()
        .copied()
        .max_by(|a, b| (a - from).abs().total_cmp(&(b - from).abs()))
        .unwrap_or(from);
    let tr = trace(
        family,
        u0,
        from,
        farthest > from,
        &settle_settings(from, farthest),
    );
    let verdicts = targets.iter().map(|&t| verdict(&tr, from, t)).collect();
    (verdicts, tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// A trace through the parameter values `lambdas` with the given bifurcations and stop.
    fn trace_of(
        lambdas: &[f64],
        bifurcations: Vec<(BifurcationKind, usize, f64)>,
        stop: Status,
    ) -> Trace {
        Trace {
            points: lambdas
                .iter()
                .map(|&lambda| TracedPoint {
                    lambda,
                    u: [lambda, 2.0 * lambda, 0.0],
                    multipliers: Vec::new(),
                    arclength: 0.0,
                    postures: Ok(Vec::new()),
                })
                .collect(),
            bifurcations: bifurcations
                .into_iter()
                .map(|(kind, after, lambda)| Bifurcation {
                    kind,
                    after,
                    lambda,
                    u: DVector::zeros(3),
                    location: Location::Refined,
                })
                .collect(),
            posture_changes: Vec::new(),
            stop,
        }
    }

    #[test]
    fn a_family_passing_the_point_finds_it_with_an_interpolated_start() {
        let tr = trace_of(&[0.13, 0.125, 0.115], Vec::new(), Status::LambdaRange);
        let (s, u) = verdict(&tr, 0.13, 0.12);
        assert_eq!(s, Settlement::Found { from: 0.13 });
        let u = u.expect("a start");
        assert!((u[0] - 0.12).abs() < 1e-12 && (u[1] - 0.24).abs() < 1e-12);
    }

    #[test]
    fn a_fold_before_the_point_settles_it_as_absent_and_one_after_does_not() {
        let fold = |after, at| vec![(BifurcationKind::Fold, after, at)];
        let tr = trace_of(&[0.13, 0.125, 0.121, 0.123], fold(3, 0.1205), Status::Fold);
        assert_eq!(
            verdict(&tr, 0.13, 0.12).0,
            Settlement::Fold {
                from: 0.13,
                at: 0.1205
            }
        );
        // The same family passes 0.124 before it turns back.
        assert_eq!(
            verdict(&tr, 0.13, 0.124).0,
            Settlement::Found { from: 0.13 }
        );
        // A Neimark–Sacker crossing only changes stability: the point is still found.
        let ns = vec![(BifurcationKind::NeimarkSacker, 1, 0.127)];
        let tr = trace_of(&[0.13, 0.125, 0.115], ns, Status::LambdaRange);
        assert_eq!(verdict(&tr, 0.13, 0.12).0, Settlement::Found { from: 0.13 });
    }

    #[test]
    fn a_turning_point_without_a_unit_multiplier_is_not_a_fold_and_interpolation_is_said() {
        let turn = vec![(BifurcationKind::TurningPoint, 3, 0.1205)];
        let mut tr = trace_of(&[0.13, 0.125, 0.121, 0.123], turn, Status::Fold);
        tr.bifurcations[0].location = Location::Interpolated;
        let s = verdict(&tr, 0.13, 0.12).0;
        assert_eq!(
            s,
            Settlement::TurningPoint {
                from: 0.13,
                at: 0.1205,
                interpolated: true
            }
        );
        let text = s.describe("actuation.k_ft");
        assert!(
            text.starts_with("turning point of unknown type") && text.contains("interpolation"),
            "{text}"
        );
    }

    #[test]
    fn a_family_that_stops_short_ends_with_the_reason() {
        let tr = trace_of(
            &[0.29, 0.295, 0.2992],
            Vec::new(),
            Status::StepTooSmall("running at t = 0.68 s".into()),
        );
        let (s, u) = verdict(&tr, 0.29, 0.3);
        assert!(u.is_none());
        assert_eq!(
            s,
            Settlement::Ends {
                from: 0.29,
                at: 0.2992,
                reason: "running at t = 0.68 s".into()
            }
        );
        assert_eq!(
            s.describe("actuation.k_ft"),
            "the family traced from k_ft = 0.29 ends at k_ft = 0.29920 (running at t = 0.68 s)"
        );
    }
}
