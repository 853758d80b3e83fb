//! Settling grid points by arclength continuation (`stride::studies::family`), checked by
//! independent means: at a detected fold the step-map Jacobian has a Floquet multiplier at +1
//! (the detection watched only the sign of the tangent's λ-component), Newton finds no cycle
//! just beyond it, and a point found along a family is the cycle Newton finds there from the
//! problem's own guess. Release only (each dual step map costs ~0.5 s in debug).

use nalgebra::DVector;
use stride::problem::Problem;
use stride::studies::family::{settle, Family, Settlement};
use stride::studies::limit_cycle;
use stride::studies::spec::FlatFootSpec;
use stride::studies::sweep::problem_at;
use stride_solvers::continuation::{BifurcationKind, ParametrisedMap};

/// The stiffness-ratio study's walker at `(r, K_ft)`.
fn walker_at(r: f64, k_ft: f64) -> FlatFootSpec {
    let Problem::FlatFoot(p) =
        Problem::load(Some(std::path::Path::new("problems/stiffness_ratio.toml"))).unwrap()
    else {
        unreachable!("a flat-foot problem")
    };
    problem_at(
        &p.spec,
        &["actuation.ratio".into(), "actuation.k_ft".into()],
        &[r, k_ft],
    )
    .unwrap()
}

fn cycle(p: &FlatFootSpec, guess: [f64; 3]) -> Option<[f64; 3]> {
    let r = limit_cycle::flat_foot(p, guess);
    r.converged.then(|| r.fixed_point.flat_foot_state())
}

fn guess(p: &FlatFootSpec) -> [f64; 3] {
    [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]
}

#[test]
#[ignore = "release: cargo test --release -- --ignored"]
fn the_r5_family_turns_back_at_a_fold_with_a_unit_multiplier_and_no_cycle_beyond() {
    let p = walker_at(5.0, 0.13);
    let u0 = cycle(&p, guess(&p)).expect("a cycle at r = 5, K_ft = 0.13");
    let family = Family::new(&p, "actuation.k_ft").unwrap();
    let (verdicts, trace) = settle(&family, u0, 0.13, &[0.12, 0.11]);
    let Settlement::Fold { at, .. } = verdicts[0].0 else {
        panic!("expected a fold, got {:?}", verdicts[0].0)
    };
    assert!((0.12..0.13).contains(&at), "fold at {at}");
    assert_eq!(verdicts[1].0, verdicts[0].0);
    // Independent check: det(I − ∂f/∂u) vanishes at the fold (a multiplier at +1).
    let fold = &trace.bifurcations[0];
    assert_eq!(fold.kind, BifurcationKind::Fold);
    let e = family.evaluate(&fold.u, fold.lambda).unwrap();
    let det = (nalgebra::DMatrix::identity(3, 3) - &e.jac_u).determinant();
    let e0 = family
        .evaluate(&DVector::from_row_slice(&u0), 0.13)
        .unwrap();
    let det0 = (nalgebra::DMatrix::identity(3, 3) - &e0.jac_u).determinant();
    assert!(
        det.abs() < 1e-3 * det0.abs(),
        "det(I − H) {det} at the fold, {det0} at 0.13"
    );
    // Newton finds no cycle beyond it, from the fold's own state.
    let beyond = walker_at(5.0, at - 2e-3);
    let u_fold = [fold.u[0], fold.u[1], fold.u[2]];
    assert!(cycle(&beyond, u_fold).is_none(), "a cycle beyond the fold");
}

#[test]
#[ignore = "release: cargo test --release -- --ignored"]
fn a_point_found_along_a_family_is_the_cycle_newton_finds_there() {
    let p = walker_at(1.0, 0.2);
    let u0 = cycle(&p, guess(&p)).expect("a cycle at r = 1, K_ft = 0.2");
    let family = Family::new(&p, "actuation.k_ft").unwrap();
    let (verdicts, _) = settle(&family, u0, 0.2, &[0.17]);
    let (Settlement::Found { from }, Some(start)) = &verdicts[0] else {
        panic!("expected the family to pass K_ft = 0.17: {:?}", verdicts[0])
    };
    assert_eq!(*from, 0.2);
    let target = walker_at(1.0, 0.17);
    let along = cycle(&target, *start).expect("Newton from the family's state");
    let direct = cycle(&target, guess(&target)).expect("Newton from the guess");
    for k in 0..3 {
        assert!(
            (along[k] - direct[k]).abs() < 1e-8,
            "{along:?} vs {direct:?}"
        );
        // The interpolated start is already close: the family is the cycle's curve.
        assert!(
            (start[k] - direct[k]).abs() < 1e-3,
            "{start:?} vs {direct:?}"
        );
    }
}
