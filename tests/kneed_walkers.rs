//! The kneed-walker engine against physical laws and independent models: energy balance of a
//! passive cycle, angular momentum through heel strike, the simplest walker as the point-foot
//! limit, dual-number Jacobians against central differences, the motor's work against the
//! change of mechanical energy.

use crate::common::{assert_jacobian_matches_central_differences, kneed_problem as load, tight};
use stride::hybrid::kneed::{KneedMap, KneedWalker, Section};
use stride::hybrid::{EventKind, Failure};

use stride::mechanics::{angle_states, point_states};
use stride::models::hip_servo::{HipActuation, KneeControl};
use stride::models::kneed::{Boom, KneedBody, LegBody, Point, Segment, NQ};
use stride::models::simplest::SimplestWalker;

use stride::studies::cycle::Walker;
use stride::studies::kneed::KneedCycle;
use stride::studies::limit_cycle::solve_with;
use stride_solvers::{newton, ode};

/// On a passive period-one cycle the walker descends `L sin γ` per step and the impacts lose
/// exactly that potential energy: `ΔE_impacts = m g L sin γ` (no other dissipation).
#[test]
fn passive_cycles_lose_in_impacts_what_gravity_supplies() {
    for name in ["round_foot_walker", "kneed_walker"] {
        let p = load(name);
        let w = KneedCycle::new(&p.spec);
        let (fp, u) = w.fixed_point(&p.spec.guess_state());
        assert_eq!(
            fp.status,
            newton::Status::Converged,
            "{name}: {:?}",
            fp.status
        );
        let m = w.metrics(&u).expect("the cycle simulates");
        let s = &m.steps[0];
        let supplied = m.mass_kg * p.spec.ground.gravity * s.length_m * p.spec.ground.slope.sin();
        let lost = s.impact_loss_j[0] + s.impact_loss_j[1];
        assert!(
            (lost - supplied).abs() < 1e-8 * supplied,
            "{name}: impacts lose {lost} J, gravity supplies {supplied} J"
        );
    }
}

/// Angular momentum about the new contact point is conserved through heel strike: the only
/// external impulse acts there (the trailing foot leaves the ground without impulse).
#[test]
fn heel_strike_conserves_angular_momentum_about_the_new_contact() {
    let p = load("kneed_walker");
    let (_, u) = KneedCycle::new(&p.spec).fixed_point(&p.spec.guess_state());
    let w = p.spec.walker();
    let u = [u[0] + 0.01, u[1] - 0.05, u[2] + 0.1, 0.0];
    let step = w.step(0, &u, &tight(), 5.0, None).expect("a step");
    let momentum = |stance: usize, y: &[f64], contact_leg: usize| -> f64 {
        let frame = w.body.step_frame(stance);
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let pts = point_states(&frame, &q, &qd);
        let angles = angle_states(&frame, &q, &qd);
        let (sg, cg) = w.body.slope.sin_cos();
        let t = pts.pos[Point::ArcCentre(contact_leg).index()][0];
        let c = [t * cg, -t * sg];
        let masses = stride::mechanics::Kinematics::masses(&frame);
        let mut h = 0.0;
        for (k, m) in masses.iter().enumerate() {
            let r = [pts.pos[k][0] - c[0], pts.pos[k][1] - c[1]];
            h += m * (r[0] * pts.vel[k][1] - r[1] * pts.vel[k][0]);
        }
        let inertias = stride::mechanics::Rotations::inertias(&frame);
        for (b, i) in inertias.iter().enumerate() {
            h -= i * angles.rate[b];
        }
        h
    };
    let before = momentum(0, &step.pre_strike, 1);
    let after_state = w.section_state(1, &step.next).expect("section state");
    let after = momentum(1, &after_state, 0);
    assert!(
        (before - after).abs() < 1e-10 * before.abs(),
        "H before {before}, after {after}"
    );
}

/// Garcia's simplest walker is the limit of a compass walker with point feet, a hip mass and
/// vanishing foot masses: the kneed engine (full rigid-body mechanics, foot masses 1e-9 of the
/// hip) must find Garcia's fixed point of `models::simplest` (his reduced equations).
#[test]
fn simplest_walker_is_the_point_foot_limit() {
    let slope = 0.009;
    let garcia = SimplestWalker {
        slope,
        ode: tight(),
        max_step_time: 20.0,
    };
    let fp = solve_with(&garcia, [0.2, -0.2], &newton::Settings::default());
    assert_eq!(fp.status, newton::Status::Converged);
    let (theta, rate) = (fp.u[0], fp.u[1]);
    let seg = |mass, along| Segment {
        length: 0.5,
        mass,
        along,
        forward: 0.0,
        inertia: 0.0,
    };
    let leg = LegBody {
        thigh: seg(0.0, 0.0),
        shank: seg(1e-9, 0.5),
    };
    let w = KneedWalker::<f64> {
        body: KneedBody {
            hip_mass: 1.0,
            legs: [leg, leg],
            foot_radius: 0.0,
            boom: Boom::default(),
            gravity: 1.0,
            slope,
        },
        hip: None,
        knees: KneeControl::Locked,
        allow_scuffing: true,
    };
    let map = KneedMap {
        walker: &w,
        ode: tight(),
        max_time: 20.0,
    };
    // Garcia's θ is positive at the start of a step; ours is measured the other way, and his
    // swing rate is θ̇ − φ̇ = cos 2θ · θ̇.
    let guess = [-theta, -rate, -(2.0 * theta).cos() * rate];
    // Foot masses of 1e-9 put the map's rounding noise near 1e-8: stop Newton there.
    let settings = newton::Settings {
        step_tol: 1e-7,
        ..newton::Settings::default()
    };
    let ours = solve_with(&map, guess, &settings);
    assert_eq!(ours.status, newton::Status::Converged);
    for (i, g) in guess.iter().enumerate() {
        assert!(
            (ours.u[i] - g).abs() < 1e-7,
            "state {i}: kneed engine {} vs Garcia {g}",
            ours.u[i]
        );
    }
    let step = garcia.step(&[theta, rate]).expect("Garcia step");
    let kneed = map
        .steps(&[ours.u[0], ours.u[1], ours.u[2], 0.0])
        .expect("kneed step");
    assert!((kneed[0].period - step.period).abs() < 1e-6);
}

fn asymmetric_servo_walker() -> KneedWalker<f64> {
    let p = load("kneed_walker");
    let mut w = p.spec.walker();
    w.body.legs[0].thigh.mass *= 1.4;
    w.body.legs[0].thigh.inertia = 2e-3;
    w.body.legs[1].shank.inertia = 1e-3;
    w.body.foot_radius = 0.05;
    w.hip = Some(HipActuation {
        stiffness: 2.0,
        amplitude: 0.3,
        damping: 0.0,
        time_constant: 0.05,
        power_limit: 5.0,
        motor_delay: 0.1,
    });
    w.knees = KneeControl::Latched {
        release_delay: 0.0,
        solenoid_time: 0.08,
    };
    w
}

/// Dual-number Jacobian of the stride map (two different legs, servo, timers, knee strike)
/// against central differences.
#[test]
fn dual_jacobian_matches_central_differences() {
    let w = asymmetric_servo_walker();
    let map = KneedMap {
        walker: &w,
        ode: tight(),
        max_time: 5.0,
    };
    assert_jacobian_matches_central_differences(&map, [-0.24, 1.1, 0.06, -0.3], 1e-6, 1e-6);
}

/// With the servo running, the mechanical energy changes by the motor's work, minus what the
/// knee strike dissipates: `E(heel strike⁻) − E(0) = W_motor − ΔE_knee`.
#[test]
fn motor_work_is_the_change_of_mechanical_energy() {
    let w = asymmetric_servo_walker();
    let u: Section<f64> = [-0.24, 1.1, 0.06, -0.3];
    let step = w.step(0, &u, &tight(), 5.0, None).expect("a step");
    let frame = w.body.step_frame(0);
    let start = w.section_state(0, &u).expect("section");
    let de = w.energy(&frame, &step.pre_strike) - w.energy(&frame, &start);
    let expected = step.motor_work[0] - step.impact_losses[0];
    assert!(step.motor_work[1] > 1e-3, "the motor did work");
    assert!(
        (de - expected).abs() < 1e-9 * step.motor_work[2].max(1.0),
        "ΔE {de} vs W − loss {expected}"
    );
    assert!(step.events.iter().any(|e| e.event == EventKind::KneeStrike));
    assert!(step.events.iter().any(|e| e.event == EventKind::MotorStart));
}

/// The prototype's shipped cycle: converged, stable, the controller's events in the order the
/// thesis describes (latch pulled at heel strike, motor after it, solenoid off, knee strike,
/// heel strike), and the motor's work equal to the energy the impacts take over the stride
/// (level ground: nothing else supplies or removes energy). Regression on the shipped file, plus
/// that energy balance.
#[test]
fn prototype_cycle_has_the_thesis_event_order_and_balances_energy() {
    let p = load("prototype");
    let w = KneedCycle::new(&p.spec);
    let (fp, u) = w.fixed_point(&p.spec.guess_state());
    assert_eq!(fp.status, newton::Status::Converged);
    let m = w.metrics(&u).expect("the cycle simulates");
    assert_eq!(
        m.steps.len(),
        2,
        "the housing makes the legs differ: a stride map"
    );
    let mut supplied = 0.0;
    let mut lost = 0.0;
    for s in &m.steps {
        let order: Vec<&str> = s.events.iter().map(|(_, k)| k.as_str()).collect();
        let at = |k: &str| order.iter().position(|e| *e == k).unwrap_or(usize::MAX);
        assert!(at("latch released") < at("motor start"), "{order:?}");
        assert!(at("motor start") < at("knee strike"), "{order:?}");
        assert!(at("solenoid off") < at("knee strike"), "{order:?}");
        assert_eq!(order.last(), Some(&"heel strike"));
        supplied += s.motor_work_j[0];
        lost += s.impact_loss_j[0] + s.impact_loss_j[1];
    }
    assert!(
        (supplied - lost).abs() < 1e-7 * supplied,
        "motor work {supplied} J vs impact losses {lost} J per stride"
    );
}

/// A swing foot that dips below the ground and comes back inside one integrator step has no
/// sign change of its height at step ends; the height is checked at its minima, so the scuff is
/// still found (a case found by a parameter search: straight swing leg grazing at t ≈ 0.33 s).
#[test]
fn a_graze_inside_one_integrator_step_is_a_scuff() {
    let mut p = load("prototype");
    p.spec.motor_housing = None;
    p.spec.hip_mass = 3.0;
    let hip = p.spec.hip.as_mut().expect("servo");
    hip.stiffness = 4.0;
    hip.amplitude = 0.7822167969;
    hip.motor_delay = 0.1498784637;
    let w = p.spec.walker();
    let u = [
        -0.16266539834847996,
        0.8657236212205975,
        0.3214437655172072,
        -0.7818516026938928,
    ];
    let ode = ode::Settings {
        rtol: p.spec.solver.rtol,
        atol: p.spec.solver.atol,
        ..ode::Settings::default()
    };
    match w.step(0, &u, &ode, 3.0, None) {
        Err(Failure::Scuff { t, .. }) => assert!((0.3..0.34).contains(&t), "t = {t}"),
        other => panic!("expected a scuff, got {:?}", other.map(|s| s.events)),
    }
}
