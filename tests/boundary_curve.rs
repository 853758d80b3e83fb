//! Boundary curves of two-parameter continuation (`stride::studies::boundary_curve`) checked by
//! independent means.
//! * Fold curve: at the curve's ends, one-parameter continuation in K_ft at fixed r finds its
//!   fold (where the tangent's λ-component changes sign, no determinant involved) at the
//!   curve's K_ft, and every curve point is a cycle with a Floquet multiplier at +1.
//! * Heel-off onset: the condition's dual Jacobian agrees with central differences, and on the
//!   real step map (heel not held) the cycle just below the onset's K_ft keeps the heel down
//!   while the one just above has single-support heel-off.
//!
//! Release only (each hyper-dual step map costs seconds in debug).

use nalgebra::{DMatrix, DVector};
use stride::problem::{FlatFootProblem, Problem};
use stride::studies::boundary_curve::fold::FoldCondition;
use stride::studies::boundary_curve::heel_off::HeelOffCondition;
use stride::studies::boundary_curve::{trace_curve, Condition, Zeros};
use stride::studies::family::{trace, Family};
use stride::studies::limit_cycle;
use stride::studies::spec::FlatFootSpec;
use stride::studies::sweep::problem_at;
use stride_solvers::continuation::{BifurcationKind, ParametrisedMap, Settings};

const NAMES: [&str; 2] = ["actuation.ratio", "actuation.k_ft"];

fn walker_at(r: f64, k_ft: f64) -> FlatFootSpec {
    problem_at(&base().spec, &NAMES.map(String::from), &[r, k_ft]).unwrap()
}

fn base() -> FlatFootProblem {
    let Problem::FlatFoot(p) =
        Problem::load(Some(std::path::Path::new("problems/heel_off_onset.toml"))).unwrap()
    else {
        unreachable!("a flat-foot problem")
    };
    *p
}

/// The fold of the K_ft family at ratio `r`, reached by one-parameter continuation downwards
/// from the cycle Newton finds at `(r, k_start)` from `guess`.
fn one_parameter_fold(r: f64, k_start: f64, guess: [f64; 3]) -> (f64, [f64; 3]) {
    let p = walker_at(r, k_start);
    let c = limit_cycle::flat_foot(&p, guess);
    assert!(c.converged, "no cycle at r = {r}, K_ft = {k_start}");
    let family = Family::new(&p, NAMES[1]).unwrap();
    let settings = Settings {
        initial_step: 2e-3,
        max_step: 2e-3,
        min_step: 1e-8,
        tolerance: 1e-10,
        stop_at_fold: true,
        ..Settings::default()
    };
    let tr = trace(
        &family,
        c.fixed_point.flat_foot_state(),
        k_start,
        false,
        &settings,
    );
    let fold = tr
        .bifurcations
        .iter()
        .find(|b| b.kind == BifurcationKind::Fold)
        .unwrap_or_else(|| panic!("no fold below K_ft = {k_start} at r = {r}: {:?}", tr.stop));
    (fold.lambda, [fold.u[0], fold.u[1], fold.u[2]])
}

#[test]
#[ignore = "release: cargo test --release -- --ignored"]
fn the_fold_curve_meets_the_one_parameter_folds_at_its_ends() {
    let p = walker_at(5.0, 0.13);
    let (x0, u0) = one_parameter_fold(5.0, 0.13, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
    let condition = FoldCondition::new(&p, NAMES[1], NAMES[0]).unwrap();
    let traced = trace_curve(&condition, u0, x0, 5.0, (4.8, 5.2));
    let curve = &traced.points;
    let stops = traced.stops;
    assert!(
        curve.len() >= 3,
        "{} points, stopped {stops:?}",
        curve.len()
    );
    let (first, last) = (curve[0], curve[curve.len() - 1]);
    assert!(
        first.y <= 4.8 && last.y >= 5.2,
        "spans {}..{}",
        first.y,
        last.y
    );
    for end in [first, last] {
        let (x, u) = one_parameter_fold(end.y, end.x + 5e-3, end.u);
        let du = (0..3).map(|i| (u[i] - end.u[i]).abs()).fold(0.0, f64::max);
        eprintln!("r = {}: ΔK_ft {:.2e}, Δu {du:.2e}", end.y, x - end.x);
        assert!(
            (x - end.x).abs() < 1e-9 && du < 1e-7,
            "at r = {}: curve (K_ft {}, u {:?}) vs one-parameter fold ({x}, {u:?})",
            end.y,
            end.x,
            end.u
        );
    }
    for q in curve {
        let at = walker_at(q.y, q.x);
        let family = Family::new(&at, NAMES[1]).unwrap();
        let e = family
            .evaluate(&DVector::from_row_slice(&q.u), q.x)
            .unwrap();
        let residual = (&e.value - DVector::from_row_slice(&q.u)).norm();
        let det = (DMatrix::identity(3, 3) - &e.jac_u).determinant();
        assert!(residual < 1e-8, "r = {}: cycle residual {residual}", q.y);
        assert!(det.abs() < 1e-7, "r = {}: det(I − H) = {det}", q.y);
    }
}

#[test]
#[ignore = "release: cargo test --release -- --ignored"]
fn the_heel_off_onset_separates_flat_single_support_from_heel_off_on_the_real_map() {
    // r = 10: the heel_off_onset study has no heel-off at K_ft = 0.30 and heel-off at 0.32.
    let (r, k) = (10.0, 0.30);
    let p = walker_at(r, k);
    let below = limit_cycle::flat_foot(&p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
    assert!(below.converged && !below.heel_off);
    let base = base();
    let condition = HeelOffCondition::new(&base.spec, NAMES[1], NAMES[0]).unwrap();
    let u = below.fixed_point.flat_foot_state();
    let mut w = DVector::from_row_slice(&[u[0], u[1], u[2], k]);
    // The dual Jacobian against central differences (step 1e-6) at the cycle.
    let e = condition.residual(&w, r).unwrap();
    for j in 0..5 {
        let h = 1e-6;
        let at = |s: f64| {
            let mut v = w.clone();
            let mut y = r;
            if j < 4 {
                v[j] += s
            } else {
                y += s
            }
            condition.residual(&v, y).unwrap().value
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        let ad = if j < 4 {
            e.jac_u.column(j).into_owned()
        } else {
            e.jac_lambda.clone()
        };
        assert!(
            (&fd - &ad).amax() < 1e-5 * (1.0 + ad.amax()),
            "column {j}: AD {ad} vs FD {fd}"
        );
    }
    // Newton on R(·, r) = 0 from the cycle: the onset.
    let map = Zeros(&condition);
    for _ in 0..20 {
        let e = map.evaluate(&w, r).unwrap();
        let step = (DMatrix::identity(4, 4) - &e.jac_u)
            .lu()
            .solve(&(&e.value - &w))
            .unwrap();
        w += &step;
        if step.amax() < 1e-11 {
            break;
        }
    }
    let r_at = condition.residual(&w, r).unwrap().value;
    assert!(r_at.amax() < 1e-10, "onset residual {r_at}");
    let onset = w[3];
    assert!((0.30..0.32).contains(&onset), "onset at K_ft = {onset}");
    // The real map on either side.
    let u = [w[0], w[1], w[2]];
    for (dk, heel_off) in [(-2e-3, false), (2e-3, true)] {
        let c = limit_cycle::flat_foot(&walker_at(r, onset + dk), u);
        assert!(c.converged, "no cycle at K_ft = {}", onset + dk);
        assert_eq!(
            c.heel_off,
            heel_off,
            "K_ft = {}: {:?}",
            onset + dk,
            c.postures
        );
    }
}
