//! The thesis's framework planner (Sec. 2.2, `stride plan --method gcipm`) against independent
//! checks: a second method for its BVP (single shooting by RK4), grid refinement, physical
//! invariants of its joint-space motion, and the thesis's printed numbers.

use stride::models::five_link::NL;
use stride::planning::gcipm::bvp::FrameworkBvp;
use stride::planning::gcipm::joint_space::task_motion;
use stride::planning::gcipm::pendulum::Gcipm;
use stride::planning::gcipm::{self, FrameworkGait, FrameworkSpec};
use stride::planning::{GaitSpec, Scheme};
use stride::studies::thesis_ch2::{self, EQ_2_26};

fn spec(period: f64, intervals: usize) -> FrameworkSpec {
    FrameworkSpec {
        gait: GaitSpec {
            period,
            ..GaitSpec::reference(40, Scheme::Trap)
        },
        initial_velocity: gcipm::THESIS_INITIAL_VELOCITY,
        pre_impact_velocity: Some(gcipm::THESIS_PRE_IMPACT_VELOCITY),
        intervals,
    }
}

fn reference() -> FrameworkGait {
    gcipm::plan(&spec(1.5, 200)).expect("the reference framework gait")
}

/// The collocated BVP of `gait` on its own grid.
fn bvp_of(gait: &FrameworkGait) -> FrameworkBvp {
    let g = &gait.spec.gait;
    FrameworkBvp::new(
        Gcipm::of(&g.model),
        gait.paths,
        &gait.boundary,
        g.period,
        gait.spec.intervals,
    )
}

/// Single shooting: RK4 from the t = 0 conditions with the BVP's profile coefficients lands on
/// the t = T⁻ conditions, and passes through the collocation nodes.
#[test]
fn bvp_solution_agrees_with_single_shooting() {
    let gait = reference();
    let bvp = bvp_of(&gait);
    let g = &gait.spec.gait;
    let p = gait.profiles.coefficients();
    let (s, e) = (&gait.boundary.start, &gait.boundary.before_impact);
    let mut y = [
        s.position[0],
        s.position[2],
        s.velocity[0],
        s.velocity[2],
        0.0,
    ];
    let steps = 6000;
    let h = g.period / steps as f64;
    let f = |y: &[f64; 5]| bvp.rhs(y, &p).expect("M* regular along the gait");
    let add = |y: &[f64; 5], k: &[f64; 5], c: f64| -> [f64; 5] {
        std::array::from_fn(|i| y[i] + c * k[i])
    };
    let mut worst_node = 0.0f64;
    for step in 0..steps {
        let k1 = f(&y);
        let k2 = f(&add(&y, &k1, h / 2.0));
        let k3 = f(&add(&y, &k2, h / 2.0));
        let k4 = f(&add(&y, &k3, h));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        if (step + 1) % 30 == 0 {
            let n = &gait.nodes[(step + 1) / 30];
            worst_node = worst_node
                .max((n.hip[0] - y[0]).abs())
                .max((n.ankle[0] - y[1]).abs());
        }
    }
    let target = [e.position[0], e.position[2], e.velocity[0], e.velocity[2]];
    for i in 0..4 {
        assert!(
            (y[i] - target[i]).abs() < 1e-6,
            "state {i}: shot {} vs {}",
            y[i],
            target[i]
        );
    }
    assert!(
        worst_node < 1e-7,
        "nodes differ from the shot trajectory by {worst_node:e} m"
    );
}

/// An odd grid is refused (Simpson's rule on the nodes needs an even one).
#[test]
fn an_odd_grid_is_refused() {
    assert_eq!(
        gcipm::plan(&spec(1.5, 7)).unwrap_err(),
        gcipm::FrameworkError::Intervals(7)
    );
}

/// Hermite–Simpson on 100 and 200 intervals give the same profiles (fourth order).
#[test]
fn profiles_converge_under_grid_refinement() {
    let fine = reference();
    let coarse = gcipm::plan(&spec(1.5, 100)).unwrap();
    let (f, c) = (fine.profiles.coefficients(), coarse.profiles.coefficients());
    let d: [f64; 4] = std::array::from_fn(|i| f[i] - c[i]);
    assert!(d.iter().all(|x| x.abs() < 1e-7), "{d:?}");
}

/// Eq. 2.26 at the thesis's printed precision: the ZMP slope is reproduced; the offset and the
/// momentum-rate coefficients are not (results/five_link/gcipm.md gives the evidence: Table
/// 2.3's rounding does not explain b). If this starts passing for b, c or d, the report's
/// explanation must change with it.
#[test]
fn eq_2_26_slope_reproduced_and_the_documented_misses_stay_missed() {
    let gait = reference();
    let ours = gait.profiles.coefficients();
    assert!((ours[0] - EQ_2_26[0]).abs() <= 0.005, "a = {}", ours[0]);
    for i in 1..4 {
        assert!(
            (ours[i] - EQ_2_26[i]).abs() > 0.005,
            "coefficient {i}: {} now rounds to the thesis",
            ours[i]
        );
    }
    // The GCIPM itself keeps CMP and ZMP within 1 % of the foot, as Sec. 2.3.1 says.
    assert!(thesis_ch2::gcipm_cmp_zmp_ratio(&gait) < 0.01);
}

/// The joint-space motion is the task-space motion: positions by forward kinematics, velocities
/// through J*, accelerations of the forward dynamics under the inverse-dynamics torques.
#[test]
fn joint_motion_reproduces_the_task_motion_through_forward_dynamics() {
    let gait = reference();
    let model = &gait.spec.gait.model;
    for (n, p) in gait.nodes.iter().zip(&gait.points) {
        let [pos, vel, acc] = task_motion(&gait.paths, n);
        let hip = model.hip(&p.theta);
        let ankle = model.swing_ankle(&p.theta);
        for (a, b) in [hip[0], hip[1], ankle[0], ankle[1], p.theta[2]]
            .iter()
            .zip(&pos)
        {
            assert!((a - b).abs() < 1e-12, "position at t = {}", p.t);
        }
        let (_, jac, bias) = gcipm::boundary::task_kinematics(model, &p.theta, &p.omega);
        let v = jac * nalgebra::SVector::<f64, NL>::from(p.omega);
        let a = jac * nalgebra::SVector::<f64, NL>::from(p.out.accel);
        for i in 0..NL {
            assert!((v[i] - vel[i]).abs() < 1e-11, "velocity {i} at t = {}", p.t);
            assert!(
                (a[i] + bias[i] - acc[i]).abs() < 1e-8,
                "acceleration {i} at t = {}",
                p.t
            );
        }
    }
}

/// Energy balance: the joint powers Σ τ_j q̇_j equal dE/dt (central differences of the model's
/// energy between nodes).
#[test]
fn joint_powers_equal_the_rate_of_change_of_energy() {
    let gait = reference();
    let model = &gait.spec.gait.model;
    let e: Vec<f64> = gait
        .points
        .iter()
        .map(|p| model.energy(&p.theta, &p.omega))
        .collect();
    let h = gait.points[1].t - gait.points[0].t;
    let scale = gait
        .points
        .iter()
        .map(|p| p.out.power.iter().sum::<f64>().abs())
        .fold(0.0, f64::max);
    for k in 1..gait.points.len() - 1 {
        let de = (e[k + 1] - e[k - 1]) / (2.0 * h);
        let power: f64 = gait.points[k].out.power.iter().sum();
        assert!(
            (de - power).abs() < 2e-3 * scale,
            "t = {}: dE/dt {de} vs power {power}",
            gait.points[k].t
        );
    }
}

/// The thesis's checks on the full biped (Figs. 2.8, 2.10): its ZMP stays in the foot and no
/// more friction than 0.1 is needed; the Froude-0.12 case needs a larger foot.
#[test]
fn full_biped_checks_of_section_2_3_1() {
    let gait = reference();
    let model = &gait.spec.gait.model;
    for p in &gait.points {
        let zmp = p.out.zmp();
        assert!(
            zmp > -model.heel && zmp < model.toe,
            "ZMP {zmp} at t = {}",
            p.t
        );
        assert!(p.friction_ratio().abs() < thesis_ch2::FRICTION_NEEDED);
    }
    let fast = gcipm::plan(&spec(1.0, 200)).unwrap();
    let outside = fast
        .points
        .iter()
        .any(|p| p.out.zmp() < -model.heel || p.out.zmp() > model.toe);
    assert!(outside, "at T = 1 s the ZMP should leave the 0.25 m foot");
}

/// Eq. 2.23 through the model's plastic impact: the pre-impact state is unique and periodic by
/// construction, but its torso turns (against Eq. 2.10), and Table 2.3's velocities at T⁻ are
/// not mapped back to the initial ones.
#[test]
fn eq_2_23_through_the_impact_map_contradicts_the_upright_torso() {
    let model = stride::models::five_link::FiveLink::default();
    let derived = gcipm::boundary::boundary_conditions(
        &model,
        0.15,
        0.65,
        &gcipm::THESIS_INITIAL_VELOCITY,
        None,
    )
    .unwrap();
    assert!(
        derived.before_impact.velocity[4].abs() > 0.5,
        "{:?}",
        derived.before_impact.velocity
    );
    let given = reference().boundary;
    let gap = given
        .after_switch
        .velocity
        .iter()
        .zip(&gcipm::THESIS_INITIAL_VELOCITY)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        gap > 0.01,
        "Table 2.3's T⁻ velocities would be periodic (gap {gap})"
    );
    // Impact laws at that touchdown: the landing foot stops, the impulse pushes.
    assert!(given.impulse[1] > 0.0 && given.old_stance_velocity[1] >= 0.0);
}

/// Tables 2.3 and 2.4. Every Table 2.3 entry is an input of the reference framework gait
/// (positions from Table 2.1, velocities at t = 0 from Eq. 2.25, at T⁻ imposed from the table):
/// the rows are labelled imposed, and (a check of the data entry only) they hold the printed
/// values. What is computed is Table 2.4: its angles at A and B within 0.01 rad (θ2, θ5 at A
/// print 0.007 and 0.006 off the knee-forward posture of Table 2.1), its rates at A to the
/// printed digit, and at B within what the two-decimal rounding of Table 2.3's T⁻ velocities
/// allows.
#[test]
fn tables_2_3_imposed_and_2_4_within_their_printed_digits() {
    let gait = reference();
    for r in thesis_ch2::table_2_3(&gait) {
        assert!(r.imposed, "{} is computed, not imposed: {r:?}", r.quantity);
        assert!(r.reproduced, "input entered wrongly: {r:?}");
    }
    let rows = thesis_ch2::table_2_4(&gait);
    let allowance = thesis_ch2::rate_rounding_halfwidths(&gait);
    for (i, r) in rows.iter().enumerate() {
        let tolerance = match i {
            0..=3 | 8..=11 => 0.01,
            4..=7 => 0.005,
            _ => allowance[i - 12],
        };
        assert!(
            r.difference.abs() <= tolerance,
            "{} off by {}",
            r.quantity,
            r.difference
        );
    }
    // The allowance is a real bound: the rates at B miss their printed digit.
    assert!(rows[12..].iter().any(|r| !r.reproduced));
}

/// The same collocated BVP handed to the SQP as a feasibility problem (zero objective, BFGS)
/// lands on the profiles Newton finds: two solvers, one transcription.
#[test]
fn the_sqp_solves_the_framework_bvp_as_a_feasibility_problem() {
    let gait = gcipm::plan(&spec(1.5, 20)).unwrap();
    let bvp = bvp_of(&gait);
    let sol = stride_solvers::sqp::solve(
        &bvp,
        &bvp.initial_guess(),
        &stride_solvers::sqp::Settings::default(),
    );
    assert!(
        sol.constraint_violation < 1e-8,
        "{:?}: {}",
        sol.status,
        sol.constraint_violation
    );
    let newton = gait.profiles.coefficients();
    for (i, v) in newton.iter().enumerate() {
        let s = sol.x[bvp.parameter(i)];
        assert!((s - v).abs() < 1e-6, "coefficient {i}: SQP {s}, Newton {v}");
    }
}
