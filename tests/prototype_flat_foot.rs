//! The prototype on flat feet (problems/prototype_flat_foot.toml) against physical laws and a
//! second method: the energy balance of a step (motor work in, impact losses out), contact
//! points that stay on the ground, the dual-number Jacobian of the stride map against central
//! differences, and the shipped cycle's energy budget recomputed from its raw numbers.

use crate::common::{assert_jacobian_matches_central_differences, kneed_problem, tight};
use stride::hybrid::kneed_flat_foot::{FlatKneedMap, FlatKneedWalker, SectionKind};
use stride::mechanics::Kinematics;
use stride::models::kneed_flat_foot::{Point, NQ};
use stride::problem::KneedProblem;
use stride::studies::cycle::Walker;
use stride::studies::kneed::ode_settings;
use stride::studies::kneed_flat_foot::FlatKneedCycle;
use stride::studies::limit_cycle::{self, Metrics};
use stride_solvers::newton;

fn shipped() -> (KneedProblem, FlatKneedWalker<f64>, SectionKind) {
    let p = kneed_problem("prototype_flat_foot");
    let (w, kind) = p.spec.flat_walker().expect("on flat feet");
    (p, w, kind)
}

/// The mechanical energy changes over a step by the motor's signed work minus what the impacts
/// (heel strike, foot flat, knee strike) and the dampers dissipate; the stance foot's points
/// stay on the ground (constraint drift) and the step ends with the swing heel on it.
#[test]
fn a_step_balances_motor_work_against_impacts_and_dampers() {
    let (p, w, kind) = shipped();
    let u = p.spec.flat_guess();
    let step = w.step(1, kind, &u, &tight(), 3.0, None).expect("a step");
    let start = w.section_state(0, &u).expect("section");
    let e0 = w.energy(w.frame(0), &start);
    let e1 = w.energy(w.frame(1), &step.pre_strike);
    let losses: f64 = step.impact_losses.iter().sum();
    let expected = step.motor_work[0] - losses - step.damping_loss;
    assert!(step.motor_work[1] > 0.1, "the motor did work");
    assert!(losses > 0.0 && step.impact_losses.iter().all(|l| *l >= 0.0));
    assert!(step.damping_loss > 0.0);
    assert!(
        ((e1 - e0) - expected).abs() < 1e-8 * (1.0 + step.motor_work[2]),
        "ΔE {} vs W − losses {expected}",
        e1 - e0
    );
    let q: [f64; NQ] = std::array::from_fn(|i| step.pre_strike[i]);
    let pts = w.frame(1).points(&q);
    for point in [Point::Heel(0), Point::Toe(0), Point::Heel(1)] {
        let h = pts[point.index()][1];
        assert!(h.abs() < 1e-9, "{point:?} at height {h}");
    }
}

/// Dual-number Jacobian of the stride map (two different legs, contact sets, servo, timers,
/// knee strikes) against central differences at the shipped guess.
#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn dual_jacobian_matches_central_differences() {
    let (p, w, kind) = shipped();
    let map = FlatKneedMap {
        walker: &w,
        kind,
        ode: tight(),
        max_time: 3.0,
    };
    let g = map.project(&p.spec.flat_guess());
    let u0: [f64; 6] = std::array::from_fn(|i| g[i]);
    assert_jacobian_matches_central_differences(&map, u0, 1e-6, 1e-5);
}

/// The shipped cycle converges and is stable; each step's cost of transport equals the one
/// recomputed here from the step's positive motor work, the thesis's efficiencies (0.88 ×
/// 0.60) and solenoid rating (12 V × 1.4 A × 0.15 s), and weight × step length; each step
/// starts with a heel strike and contains the foot-flat impact of Ch. 3.
#[test]
fn shipped_cycle_is_stable_and_its_energy_budget_adds_up() {
    let p = kneed_problem("prototype_flat_foot");
    let c = FlatKneedCycle::new(&p.spec).expect("on flat feet");
    let (fp, u) = c.fixed_point(&p.spec.flat_guess());
    assert_eq!(fp.status, newton::Status::Converged);
    let report = limit_cycle::LimitCycleReport::from_newton("x", &fp, Default::default());
    assert!(report.stable, "spectral radius {}", report.spectral_radius);
    let (m, steps) = c.metrics(&u).expect("the cycle simulates");
    assert_eq!(steps.len(), 2, "the housing makes the legs differ");
    for (s, step) in m.steps.iter().zip(&steps) {
        let weight_distance = m.mass_kg * 9.81 * s.length_m;
        let electrical = step.motor_work[1] / (0.88 * 0.60);
        let total = (electrical + 12.0 * 1.4 * 0.15) / weight_distance;
        assert!((s.energy.cot_total - total).abs() < 1e-12, "{s:?}");
        assert!((s.energy.cot_mechanical - step.motor_work[1] / weight_distance).abs() < 1e-12);
        assert!(s.postures[0].contains("HS"), "{:?}", s.postures);
        assert!(
            s.postures.iter().any(|n| n.contains("FS")),
            "{:?}",
            s.postures
        );
        assert!((s.speed_m_s - s.length_m / s.period_s).abs() < 1e-12);
    }
    assert!((m.mass_kg - 5.0).abs() < 1e-12, "total mass {}", m.mass_kg);
    let settings = ode_settings(&p.spec);
    assert_eq!(settings.rtol, p.spec.solver.rtol);
    let full = stride::studies::kneed::limit_cycle(&p.spec);
    assert!(full.converged);
    assert!(matches!(full.metrics, Some(Metrics::FlatKneed(_))));
}
