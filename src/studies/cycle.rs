//! What every walker offers a limit-cycle study, and the study written once on top of it.
//!
//! A [`Walker`] is a walker of a spec with its integrator and Newton settings: a Poincaré
//! section, the return map on it (Newton–Poincaré with dual-number Jacobians finds its fixed
//! points) and what a report says about one return from a section point — postures, heel-off,
//! metrics, events. [`limit_cycle`] turns any of them into a [`LimitCycleReport`], the document
//! `stride limit-cycle` writes for every model.
//!
//! The walkers: [`super::limit_cycle::FlatFootCycle`] (Ch. 3), [`super::limit_cycle::SimplestCycle`]
//! (the simplest walker), [`super::kneed::KneedCycle`] (Ch. 4, round feet) and
//! [`super::kneed_flat_foot::FlatKneedCycle`] (Ch. 4 on Ch. 3's flat feet).

use super::limit_cycle::{FixedPointValues, LimitCycleReport, LimitCycleStatus, Metrics};
use crate::hybrid::EventRecord;
use std::collections::BTreeMap;
use std::time::Instant;
use stride_solvers::newton::{self, FixedPoint};

/// A walker whose periodic gaits stride finds and reports.
pub trait Walker {
    /// A point of the Poincaré section that a step starts from: the independent section
    /// states, or a full state that the return map projects onto them.
    type Section: Clone;
    /// Why one step from a section point could not be simulated.
    type StepError: std::fmt::Display;

    /// Model name in reports (`flat_foot`, `simplest_walker`, `kneed`, `kneed (flat feet)`).
    fn model(&self) -> &'static str;
    /// Every parameter the walker uses: a report's `parameters`.
    fn parameters(&self) -> serde_json::Value;
    /// Newton settings of the walker's problem (its solver table, library defaults else).
    fn newton_settings(&self) -> newton::Settings;
    /// Newton–Poincaré on the return map from `guess` with explicit settings: the result and
    /// its last iterate as a section point.
    fn fixed_point_with(
        &self,
        guess: &Self::Section,
        settings: &newton::Settings,
    ) -> (FixedPoint, Self::Section);
    /// The independent section states of `u`, named, in the model's order (the Newton
    /// unknowns).
    fn independent_states(&self, u: &Self::Section) -> FixedPointValues;
    /// The full state at `u` (`q`, `qdot` and model extras such as the servo phase `psi`);
    /// empty when `u` is not a state of the walker.
    fn section_state(&self, u: &Self::Section) -> BTreeMap<String, Vec<f64>>;
    /// One return of the map from `u` (one step, or two for unequal legs) and what a report
    /// says about it.
    fn step_report(&self, u: &Self::Section) -> Result<StepReport, Self::StepError>;

    /// [`fixed_point_with`](Self::fixed_point_with) with the problem's Newton settings.
    fn fixed_point(&self, guess: &Self::Section) -> (FixedPoint, Self::Section) {
        self.fixed_point_with(guess, &self.newton_settings())
    }
}

/// What a limit-cycle report says about one return of the map.
#[derive(Clone, Debug)]
pub struct StepReport {
    /// Posture sequence of the (first) step.
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
    /// Gait metrics.
    pub metrics: Metrics,
    /// Event log (models that keep one).
    pub events: Vec<EventRecord>,
}

/// The limit cycle of `walker` from `guess` with the problem's Newton settings.
pub fn limit_cycle<W: Walker>(walker: &W, guess: &W::Section) -> LimitCycleReport {
    limit_cycle_with(walker, guess, &walker.newton_settings())
}

/// The limit cycle of `walker` from `guess` with explicit Newton settings: Newton–Poincaré,
/// Floquet multipliers, then one return from the fixed point for postures and metrics. A
/// converged fixed point whose step then fails is reported as not converged
/// ([`LimitCycleStatus::StepFailed`]).
pub fn limit_cycle_with<W: Walker>(
    walker: &W,
    guess: &W::Section,
    settings: &newton::Settings,
) -> LimitCycleReport {
    let start = Instant::now();
    let (fp, u) = walker.fixed_point_with(guess, settings);
    let mut report = LimitCycleReport {
        state: walker.section_state(&u),
        parameters: walker.parameters(),
        ..LimitCycleReport::from_newton(walker.model(), &fp, walker.independent_states(&u))
    };
    match walker.step_report(&u) {
        Ok(step) => {
            report.postures = step.postures;
            report.heel_off = step.heel_off;
            report.metrics = Some(step.metrics);
            report.events = step.events;
        }
        Err(e) => {
            if report.converged {
                report.converged = false;
                report.status = LimitCycleStatus::StepFailed(e.to_string());
            }
        }
    }
    report.wall_time_s = start.elapsed().as_secs_f64();
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::limit_cycle::SimplestMetrics;
    use nalgebra::{DMatrix, DVector};

    /// The map `u ↦ a u + b` on a one-dimensional section (fixed point `b / (1 − a)`, Floquet
    /// multiplier `a`), whose step fails when `fails` is set.
    struct Affine {
        a: f64,
        b: f64,
        fails: bool,
    }

    impl Walker for Affine {
        type Section = f64;
        type StepError = String;
        fn model(&self) -> &'static str {
            "affine"
        }
        fn parameters(&self) -> serde_json::Value {
            serde_json::json!({ "a": self.a, "b": self.b })
        }
        fn newton_settings(&self) -> newton::Settings {
            newton::Settings::default()
        }
        fn fixed_point_with(&self, guess: &f64, s: &newton::Settings) -> (FixedPoint, f64) {
            let (a, b) = (self.a, self.b);
            let fp = newton::solve_fixed_point(
                |u: &DVector<f64>, _| {
                    Ok::<_, String>((
                        DVector::from_element(1, a * u[0] + b),
                        Some(DMatrix::from_element(1, 1, a)),
                    ))
                },
                DVector::from_element(1, *guess),
                s,
            );
            let u = fp.u[0];
            (fp, u)
        }
        fn independent_states(&self, u: &f64) -> FixedPointValues {
            FixedPointValues(vec![("x".into(), *u)])
        }
        fn section_state(&self, u: &f64) -> BTreeMap<String, Vec<f64>> {
            BTreeMap::from([("q".to_string(), vec![*u])])
        }
        fn step_report(&self, u: &f64) -> Result<StepReport, String> {
            if self.fails {
                return Err(format!("fell at x = {u}"));
            }
            Ok(StepReport {
                postures: vec!["SSP".into()],
                heel_off: true,
                metrics: Metrics::Simplest(SimplestMetrics {
                    step_length: *u,
                    step_period: 1.0,
                    froude: *u,
                    cot: 0.0,
                }),
                events: Vec::new(),
            })
        }
    }

    #[test]
    fn a_report_holds_the_fixed_point_its_multiplier_and_the_step() {
        let w = Affine {
            a: 0.5,
            b: 1.0,
            fails: false,
        };
        let r = limit_cycle(&w, &0.0);
        assert!(r.converged, "{}", r.status);
        assert_eq!(r.model, "affine");
        assert!((r.fixed_point.get("x").unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(r.floquet_multipliers, vec![[0.5, 0.0]]);
        assert!(r.stable);
        assert_eq!(r.state["q"], vec![r.fixed_point.values()[0]]);
        assert_eq!(r.postures, vec!["SSP".to_string()]);
        assert!(r.heel_off);
        assert!(matches!(r.metrics, Some(Metrics::Simplest(_))));
        assert_eq!(r.parameters["b"], 1.0);
    }

    #[test]
    fn a_fixed_point_whose_step_fails_is_not_a_limit_cycle() {
        let w = Affine {
            a: 0.5,
            b: 1.0,
            fails: true,
        };
        let r = limit_cycle(&w, &0.0);
        assert!(!r.converged);
        assert_eq!(r.status.to_string(), "model_failure: fell at x = 2");
        assert!(r.metrics.is_none() && r.postures.is_empty());
    }

    #[test]
    fn an_unstable_cycle_is_found_and_reported_unstable() {
        let w = Affine {
            a: 3.0,
            b: 1.0,
            fails: false,
        };
        let r = limit_cycle(&w, &0.0);
        assert!(r.converged);
        assert!((r.fixed_point.values()[0] + 0.5).abs() < 1e-12);
        assert!(!r.stable && (r.spectral_radius - 3.0).abs() < 1e-12);
    }
}
