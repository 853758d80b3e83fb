//! Newton–Poincaré limit cycles: the reference gait against Section 3.5.1 (its posture
//! sequence, Eq. 3.21, and the calibration of K_h and B_a being a least-squares optimum), the
//! simplest walker against Garcia et al. (1998), and the dual-number Jacobians of the step maps
//! against central differences.

use nalgebra::DVector;
use stride::hybrid::step_map::{section_state, FlatFootMap};
use stride::hybrid::{value_and_jacobian, ReturnMap};
use stride::models::simplest::SimplestWalker;
use stride::problem::{FlatFootProblem, Problem};
use stride::studies::calibrate::{value_of, REFERENCE_TARGETS};
use stride::studies::limit_cycle::{self, Metrics};

fn reference() -> FlatFootProblem {
    match Problem::load(None).unwrap() {
        Problem::FlatFoot(p) => *p,
        _ => panic!("embedded problem must be the flat-foot walker"),
    }
}

fn guess(p: &FlatFootProblem) -> [f64; 3] {
    [
        p.spec.guess.theta1,
        p.spec.guess.theta2,
        p.spec.guess.dtheta1,
    ]
}

/// Relative residuals of the fitted Section 3.5.1 targets (θ1, θ2, θ̇1, step length, period,
/// W_act) at `(K_h, B_a)`, the quantities `stride calibrate` fits.
fn calibration_residuals(p: &FlatFootProblem, k_h: f64, b_a: f64) -> Vec<f64> {
    let mut q = p.clone();
    q.spec.actuation.k_h = k_h;
    q.spec.actuation.b_a = b_a;
    let r = limit_cycle::flat_foot(&q.spec, guess(p));
    assert!(r.converged, "K_h {k_h}, B_a {b_a}: {}", r.status);
    let Some(Metrics::FlatFoot(m)) = r.metrics else {
        panic!("metrics missing")
    };
    let u = r.fixed_point.flat_foot_state();
    REFERENCE_TARGETS
        .iter()
        .filter(|t| t.fitted)
        .map(|t| (value_of(t.name, &u, &m) - t.thesis) / t.thesis.abs())
        .collect()
}

#[test]
fn reference_gait_converges_and_is_stable() {
    let p = reference();
    let r = limit_cycle::flat_foot(&p.spec, guess(&p));
    assert!(r.converged, "{}", r.status);
    assert!(r.residual < 1e-10);
    assert!(r.stable && r.spectral_radius < 1.0);
    // Section 3.5.1, points 1–4 of Fig. 3.3: DSP:L1F:L2HO, toe-off of leg 2 into
    // SSP:L1F:L2S, heel-strike of leg 2 into DSP:L1HO:L2TD, foot-strike into DSP:L1HO:L2F.
    // Impacts are named by the posture after them with the striking foot marked (HS, FS).
    assert_eq!(
        r.postures,
        [
            "DSP:L1F:L2HO",
            "SSP:L1F:L2S",
            "DIP:L1HO:L2HS",
            "DSP:L1HO:L2TD",
            "DIP:L1HO:L2FS",
            "DSP:L1HO:L2F"
        ]
    );
    assert!(!r.heel_off);
    let Some(Metrics::FlatFoot(m)) = r.metrics else {
        panic!("metrics missing")
    };
    // The two fitted parameters cannot meet six targets exactly; the fit leaves at most 3.6 %
    // (README, results/reference_gait.md). 4 % bounds that; the fit's optimality is checked
    // tightly in `calibrated_parameters_are_the_least_squares_optimum`.
    let u = r.fixed_point.flat_foot_state();
    for t in REFERENCE_TARGETS.iter().filter(|t| t.fitted) {
        let ours = value_of(t.name, &u, &m);
        assert!(
            ((ours - t.thesis) / t.thesis).abs() < 0.04,
            "{}: {ours} vs thesis {}",
            t.name,
            t.thesis
        );
    }
    // Conventions: thesis step length is twice the plain distance per step.
    assert!((m.step_length - 2.0 * m.plain.step_length).abs() < 1e-12);
    assert!((m.cot / m.plain.cot - 1.8 / (2.0 * 1.6)).abs() < 1e-12);
    // Newton (with Broyden-updated chord steps) converges superlinearly near the solution.
    let h = &r.history;
    let n = h.len();
    assert!(n >= 3);
    assert!(h[n - 1][0] < 0.1 * h[n - 2][0], "{h:?}");
    assert!(h[n - 2][0] < 0.3 * h[n - 3][0], "{h:?}");
}

#[test]
fn dual_jacobian_matches_central_differences() {
    let p = reference();
    let w = limit_cycle::walker(&p.spec);
    let s = limit_cycle::sim_settings(&p.spec.solver);
    let map = FlatFootMap {
        walker: &w,
        settings: &s,
    };
    let r = limit_cycle::flat_foot(&p.spec, guess(&p));
    let u = r.fixed_point.values();
    let (_, jac) = value_and_jacobian(&map, &DVector::from_column_slice(&u)).unwrap();
    let h = 1e-6;
    for c in 0..3 {
        let mut up = [u[0], u[1], u[2]];
        let mut um = up;
        up[c] += h;
        um[c] -= h;
        let fp = map.apply(up).unwrap();
        let fm = map.apply(um).unwrap();
        for row in 0..3 {
            let fd = (fp[row] - fm[row]) / (2.0 * h);
            assert!(
                (fd - jac[(row, c)]).abs() < 1e-6 * (1.0 + jac[(row, c)].abs()),
                "H[{row}][{c}]: dual {} vs central difference {fd}",
                jac[(row, c)]
            );
        }
    }
}

#[test]
fn simplest_walker_matches_garcia_et_al() {
    let Problem::Simplest(p) =
        Problem::load(Some("problems/simplest_walker.toml".as_ref())).unwrap()
    else {
        panic!("simplest_walker.toml must be a simplest_walker problem")
    };
    let r = limit_cycle::simplest(&p.spec);
    assert!(r.converged, "{}", r.status);
    // Garcia et al. (1998), γ = 0.009: θ* = 0.20031090049483, θ̇* = −0.19983247291764.
    assert!((r.fixed_point.get("theta").unwrap() - 0.200_310_900_494_83).abs() < 1e-9);
    assert!((r.fixed_point.get("dtheta").unwrap() + 0.199_832_472_917_64).abs() < 1e-9);
    assert!(r.stable);
    // Its dual Jacobian agrees with central differences, and so do its Floquet multipliers
    // with the eigenvalues of the central-difference Jacobian (a second method).
    let w = SimplestWalker {
        slope: p.spec.slope,
        ode: Default::default(),
        max_step_time: 20.0,
    };
    let u = r.fixed_point.values();
    let (_, jac) = value_and_jacobian(&w, &DVector::from_column_slice(&u)).unwrap();
    let mut fd = [[0.0; 2]; 2];
    for c in 0..2 {
        let mut up = [u[0], u[1]];
        let mut um = up;
        up[c] += 1e-6;
        um[c] -= 1e-6;
        let (fp, fm) = (w.apply(up).unwrap(), w.apply(um).unwrap());
        for row in 0..2 {
            fd[row][c] = (fp[row] - fm[row]) / 2e-6;
            assert!((fd[row][c] - jac[(row, c)]).abs() < 1e-6);
        }
    }
    // Eigenvalues of the 2×2 central-difference Jacobian: tr/2 ± √(tr²/4 − det).
    let (tr, det) = (
        fd[0][0] + fd[1][1],
        fd[0][0] * fd[1][1] - fd[0][1] * fd[1][0],
    );
    let disc = tr * tr / 4.0 - det;
    assert!(disc < 0.0, "Garcia et al.'s stable gait has a complex pair");
    let (re, im) = (tr / 2.0, (-disc).sqrt());
    let mut ours = r.floquet_multipliers.clone();
    ours.sort_by(|a, b| b[1].total_cmp(&a[1]));
    assert_eq!(ours.len(), 2);
    // The entries agree to 1e-6 (above) and the pair is well separated (|Im| ≫ 1e-6), so the
    // eigenvalues move by O(1e-6) too: 1e-5 leaves room for that and nothing more.
    for (m, im) in ours.iter().zip([im, -im]) {
        assert!(
            (m[0] - re).abs() < 1e-5 && (m[1] - im).abs() < 1e-5,
            "multiplier {m:?} vs central differences {re} ± {}i",
            im.abs()
        );
    }
    assert!((r.spectral_radius - (re * re + im * im).sqrt()).abs() < 1e-5);
}

/// Eq. 3.21: the five dependent section states follow from the thesis's θ1, θ2, θ̇1 by the
/// contact constraints alone (no dynamics, nothing fitted). The thesis prints inputs and
/// outputs to four decimals, so each output may differ from its printed value by half a unit
/// of the last digit plus the effect of rounding the inputs, |∂out/∂u|·½·10⁻⁴ summed over the
/// three inputs (derivatives by central differences).
#[test]
fn eq_3_21_dependent_section_states_follow_from_the_constraints() {
    let p = reference();
    let u = guess(&p);
    assert_eq!(
        u,
        [0.1942, -0.2166, -0.7119],
        "the guess is the thesis's section state"
    );
    // (name, thesis, index in q (0..6) or q̇ (6..12))
    let printed = [
        ("θf1", 0.0, 4),
        ("θf2", -0.0665, 5),
        ("θ̇2", -0.5786, 6 + 3),
        ("θ̇f1", 0.0, 6 + 4),
        ("θ̇f2", -3.8574, 6 + 5),
    ];
    let state = |u: &[f64; 3]| -> Vec<f64> {
        let (q, qd) = section_state(&p.spec.geometry, u).unwrap();
        q.iter().chain(&qd).copied().collect()
    };
    let ours = state(&u);
    let half_digit = 0.5e-4;
    for (name, thesis, k) in printed {
        let mut spread = half_digit;
        for j in 0..3 {
            let h = 1e-6;
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            spread += ((state(&up)[k] - state(&um)[k]) / (2.0 * h)).abs() * half_digit;
        }
        assert!(
            (ours[k] - thesis).abs() <= spread,
            "{name}: {} vs thesis {thesis} (allowed {spread:.2e})",
            ours[k]
        );
    }
}

/// The recorded K_h and B_a of `problems/reference_gait.toml` are where the calibration's
/// least-squares cost ½Σr² is stationary: the central-difference Newton step in each of
/// ln K_h and ln B_a is below 10⁻³ (0.1 % of the parameter). The file records them to seven
/// digits, so a change of the model that moves the fitted optimum by more than 0.1 % fails.
#[test]
fn calibrated_parameters_are_the_least_squares_optimum() {
    let p = reference();
    let (k_h, b_a) = (p.spec.actuation.k_h, p.spec.actuation.b_a);
    let cost = |lk: f64, lb: f64| {
        0.5 * calibration_residuals(&p, k_h * lk.exp(), b_a * lb.exp())
            .iter()
            .map(|r| r * r)
            .sum::<f64>()
    };
    let h = 1e-3;
    let c0 = cost(0.0, 0.0);
    for (name, dir) in [("ln K_h", [1.0, 0.0]), ("ln B_a", [0.0, 1.0])] {
        let cp = cost(h * dir[0], h * dir[1]);
        let cm = cost(-h * dir[0], -h * dir[1]);
        let slope = (cp - cm) / (2.0 * h);
        let curvature = (cp - 2.0 * c0 + cm) / (h * h);
        assert!(
            curvature > 0.0,
            "{name}: not a minimum (curvature {curvature})"
        );
        let newton_step = slope / curvature;
        assert!(
            newton_step.abs() < 1e-3,
            "{name}: the cost's minimum is {newton_step:+.2e} away (slope {slope:.2e})"
        );
    }
}
