//! The five-link gait NLP solved from the benchmark's Sec. 7 guess (release mode: run by
//! `.ci/run` with `cargo test --release -- --ignored`).

use stride::planning::{self, metrics, GaitSpec, Scheme};
use stride_solvers::nlp::Nlp;
use stride_solvers::sqp::{self, Status};

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn trapezoidal_n20_converges_from_the_guess_with_bounded_multipliers() {
    let spec = GaitSpec::reference(20, Scheme::Trap);
    let prepared = planning::prepare(&spec).expect("valid spec");
    let out = prepared.solve(&planning::default_settings());
    let sol = out.solution.summary();
    assert!(
        out.converged(),
        "{} after {}",
        out.solution.status(),
        sol.iterations
    );
    assert!(sol.constraint_violation <= 1e-8);
    assert!(sol.stationarity <= 1e-6);
    // The touchdown impulse is pinned to the cone's vertex: multipliers form a ray. The
    // stabilised SQP must end at its bounded end, not far out on it.
    assert!(max_abs(sol.lambda).max(max_abs(sol.z)) < 10.0);

    // Independent checks of the optimum on the model: the Section 4 limits hold with the
    // benchmark's numbers, and the touchdown is soft (the impulse must vanish, see the
    // README's finding on the benchmark).
    let points = metrics::points(&prepared.nlp, sol.x).expect("finite iterate");
    let m = metrics::metrics(&spec, &points).expect("metrics");
    assert!(
        m.zmp_min >= -0.10 - 1e-8 && m.zmp_max <= 0.15 + 1e-8,
        "{m:?}"
    );
    assert!(
        m.cmp_zmp_ratio_max <= 0.14 + 1e-7,
        "{}",
        m.cmp_zmp_ratio_max
    );
    assert!(
        m.friction_ratio_max <= 0.7 + 1e-7,
        "{}",
        m.friction_ratio_max
    );
    assert!(m.min_fz_over_weight > 0.0);
    assert!(max_abs(&m.impact_impulse) < 1e-6, "{:?}", m.impact_impulse);
    // The work slacks bound the joint powers (p + n ≥ |τ q̇|), so the objective is at least the
    // cost of transport plus its torque term ε_τ∫Στ² / (W·2S_L) (the rate term is ≥ 0).
    let torque_term = spec.eps_tau * m.int_tau2 / (spec.model.weight() * spec.distance());
    assert!(
        sol.objective >= m.cot_mech + torque_term - 1e-9,
        "J {} < CoT {} + torque term {}",
        sol.objective,
        m.cot_mech,
        torque_term
    );
}

#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn perturbed_optimum_is_recovered_quickly() {
    // Regression test of local convergence: from a deterministic 1e-4 perturbation of the
    // optimum (and zero multipliers: `sqp::solve` takes no multiplier estimate) the solver must
    // return to the same optimum with bounded multipliers. Measured: 66 iterations (the
    // multipliers are rebuilt by the stabilised QP before the Newton phase takes over); the
    // bound below catches a solver that creeps or stalls (the SQP before the stabilised one
    // never certified the optimum in 300 iterations).
    let spec = GaitSpec::reference(20, Scheme::Trap);
    let prepared = planning::prepare(&spec).expect("valid spec");
    let settings = planning::default_settings();
    let first_outcome = prepared.solve(&settings);
    assert!(first_outcome.converged());
    let first = first_outcome.solution.summary();
    let (xl, xu) = prepared.nlp.bounds();
    let x0: Vec<f64> = first
        .x
        .iter()
        .enumerate()
        .map(|(j, v)| {
            let s = ((j * 7919) % 17) as f64 / 8.0 - 1.0; // in [−1, 1]
            (v + 1e-4 * s * (1.0 + v.abs())).clamp(xl[j], xu[j])
        })
        .collect();
    let again = sqp::solve(&prepared.nlp, &x0, &settings);
    assert_eq!(again.status, Status::Converged, "{:?}", again.status);
    assert!(again.iterations <= 100, "{} iterations", again.iterations);
    let rel = (again.objective - first.objective).abs() / first.objective;
    assert!(
        rel < 1e-6,
        "objective {} vs {}",
        again.objective,
        first.objective
    );
    assert!(max_abs(&again.lambda) < 10.0);
}

/// `stride plan --solver ipm`'s path: the interior-point method with the planner's settings
/// reaches the SQP's optimum on trap N = 20 from the guess (the same objective to 1e-6
/// relative, a point within the tolerances), and its summary uses the common vocabulary.
#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn the_interior_point_method_reaches_the_sqp_optimum() {
    let spec = GaitSpec::reference(20, Scheme::Trap);
    let prepared = planning::prepare(&spec).expect("valid spec");
    let settings = planning::default_settings();
    let sqp = prepared.solve(&settings);
    let ipm = prepared.solve_ipm_from(&prepared.initial_guess, &planning::ipm_settings(&settings));
    assert!(
        sqp.converged() && ipm.converged(),
        "{}",
        ipm.solution.status()
    );
    assert_eq!(ipm.solution.solver(), planning::PlanSolver::Ipm);
    let (a, b) = (sqp.solution.summary(), ipm.solution.summary());
    let rel = (a.objective - b.objective).abs() / a.objective;
    assert!(
        rel < 1e-6,
        "objective {} (ipm) vs {} (sqp)",
        b.objective,
        a.objective
    );
    assert!(b.constraint_violation <= settings.tol_constraint);
    assert!(b.qp_time_s.is_none());
    assert_eq!(ipm.solution.log().len(), b.iterations + 1);
}
