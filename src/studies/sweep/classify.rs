//! Why a grid point has no period-one cycle: the search for a period-two cycle where a
//! Floquet multiplier heads for −1, and the name of a failure (fold, flip, posture-sequence
//! change) from the last converged point.

use super::continuation::{Anchor, Solved};
use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map::{self, FlatFootMap};
use crate::hybrid::{Failure, ReturnMap};
use crate::studies::limit_cycle::{self, sim_settings, walker};
use crate::studies::spec::FlatFootSpec;
use stride_solvers::newton::Status;
use stride_solvers::Real;

/// Posture sequence of one step of `p` from `u`, or why the step fails.
pub(super) fn postures_at(p: &FlatFootSpec, u: &[f64; 3]) -> Result<Vec<String>, Failure> {
    let w = walker(p);
    step_map::step(&w, u, &sim_settings(&p.solver), None)
        .map(|s| s.postures.into_iter().map(|n| n.0).collect())
}

/// The two-step map, for period-two gaits.
struct TwoStep<'a> {
    walker: &'a Walker<f64>,
    settings: &'a SimSettings,
}

impl ReturnMap<3> for TwoStep<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 3]) -> Result<[S; 3], Self::Failure> {
        let one = FlatFootMap {
            walker: self.walker,
            settings: self.settings,
        };
        let v = one.apply(u)?;
        one.apply(v)
    }
}

/// A period-two cycle of `p` near the section state `u` (the last converged period-one point
/// before a flip): a fixed point of the two-step map that is not one of the one-step map.
pub(super) fn period_two(p: &FlatFootSpec, u: [f64; 3]) -> Option<Solved> {
    let w = walker(p);
    let s = sim_settings(&p.solver);
    let two = TwoStep {
        walker: &w,
        settings: &s,
    };
    let fp = limit_cycle::solve(&two, u, &p.solver);
    if fp.status != Status::Converged {
        return None;
    }
    let u = [fp.u[0], fp.u[1], fp.u[2]];
    let period_one = FlatFootMap {
        walker: &w,
        settings: &s,
    }
    .apply(u)
    .map(|v| (0..3).all(|k| (v[k] - u[k]).abs() < 1e-6))
    .unwrap_or(false);
    if period_one {
        return None;
    }
    let (multipliers, rho) = limit_cycle::floquet(&fp);
    Some(Solved {
        u,
        rho,
        multipliers,
        iterations: fp.iterations,
    })
}

/// Largest imaginary part of a Floquet multiplier `[re, im]` still counted as real.
const REAL_MULTIPLIER_TOL: f64 = 1e-6;
/// A real multiplier of the last converged point within this distance of +1 signals a fold.
const FOLD_WINDOW: f64 = 0.15;
/// A real multiplier of the last converged point below this value signals a flip (period
/// doubling): the multiplier is heading for −1, which a grid step may overshoot by a lot.
const FLIP_BELOW: f64 = -0.7;

/// Whether the multipliers `[re, im]` of the last converged point signal a flip: the one test
/// used both to look for a period-two cycle and to name a failure.
pub(super) fn flip_signalled(multipliers: &[[f64; 2]]) -> bool {
    multipliers
        .iter()
        .any(|[a, b]| b.abs() < REAL_MULTIPLIER_TOL && *a < FLIP_BELOW)
}

/// Explains a continuation failure from the last converged point; `target_postures` is the
/// posture sequence of one step at the target parameters from the last converged state, or
/// why that step fails.
pub(super) fn classify(
    last: &Anchor,
    target_postures: &Result<Vec<String>, Failure>,
    message: &str,
) -> String {
    let fold = last
        .multipliers
        .iter()
        .any(|[a, b]| b.abs() < REAL_MULTIPLIER_TOL && (a - 1.0).abs() < FOLD_WINDOW);
    let why = if fold {
        format!(
            "fold: a Floquet multiplier of the last converged point is near +1 (ρ = {:.3})",
            last.rho
        )
    } else if flip_signalled(&last.multipliers) {
        "flip: a Floquet multiplier near −1 (period doubling)".to_string()
    } else {
        match target_postures {
            Ok(t) if t != &last.postures => format!(
                "posture sequence changed from {} to {}",
                last.postures.join("→"),
                t.join("→")
            ),
            Ok(_) => "no limit cycle".to_string(),
            Err(e) => format!(
                "no limit cycle (a step from the last converged state fails at these parameters: {e})"
            ),
        }
    };
    format!("{why}; Newton: {message}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A converged point with the given multipliers `[re, im]`.
    fn anchor(multipliers: Vec<[f64; 2]>) -> Anchor {
        Anchor {
            params: vec![0.2],
            u: [0.19, -0.22, -0.71],
            secant: None,
            rho: 0.5,
            multipliers,
            postures: vec!["SSP:L1F".into()],
        }
    }

    /// A converged point with multipliers far from ±1 (neither fold nor flip).
    fn ordinary() -> Anchor {
        anchor(vec![[0.5, 0.0], [0.1, 0.0]])
    }

    /// The period-two search and the failure's name use one flip test: a real multiplier at
    /// −0.75 (which starts the period-two search) is named a flip, and a complex pair or a
    /// multiplier above the threshold is not.
    #[test]
    fn a_flip_is_named_where_the_period_two_search_starts() {
        let same = |a: &Anchor| Ok(a.postures.clone());
        let flip = anchor(vec![[-0.75, 0.0], [0.2, 0.0]]);
        assert!(flip_signalled(&flip.multipliers));
        assert!(classify(&flip, &same(&flip), "x").starts_with("flip"));
        for m in [vec![[-0.65, 0.0]], vec![[-0.75, 0.3], [-0.75, -0.3]]] {
            let other = anchor(m);
            assert!(!flip_signalled(&other.multipliers));
            assert!(classify(&other, &same(&other), "x").starts_with("no limit cycle"));
        }
        let fold = anchor(vec![[0.9, 0.0]]);
        assert!(classify(&fold, &same(&fold), "x").starts_with("fold"));
    }

    #[test]
    fn a_failing_step_at_the_target_is_reported_with_its_cause() {
        let fall = Failure::Fall {
            t: 0.25,
            leg: 2,
            posture: "SSP:L1F".into(),
        };
        let why = classify(&ordinary(), &Err(fall), "max_iterations");
        assert!(why.contains("fall at t = 0.2500 s (leg 2"), "{why}");
        assert!(why.ends_with("Newton: max_iterations"), "{why}");
        let changed = classify(&ordinary(), &Ok(vec!["SSP:L1TD".into()]), "m");
        assert!(changed.starts_with("posture sequence changed from SSP:L1F to SSP:L1TD"));
    }
}
