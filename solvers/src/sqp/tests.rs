//! Tests of the stabilised SQP: textbook problems with published optima and small problems with the degeneracies of contact-rich trajectory optimisation.

use super::*;
use crate::nlp::check_derivatives;

const INF: f64 = f64::INFINITY;

/// Hock–Schittkowski 71.
struct Hs71;

impl Nlp for Hs71 {
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![1.0; 4], vec![5.0; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![25.0, 40.0], vec![INF, 40.0])
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] * x[2] * x[3];
        c[1] = x.iter().map(|v| v * v).sum();
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..2).flat_map(|i| (0..4).map(move |j| (i, j))).collect()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = x[1] * x[2] * x[3];
        v[1] = x[0] * x[2] * x[3];
        v[2] = x[0] * x[1] * x[3];
        v[3] = x[0] * x[1] * x[2];
        for j in 0..4 {
            v[4 + j] = 2.0 * x[j];
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..4).flat_map(|i| (0..=i).map(move |j| (i, j))).collect()
    }
    fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
        // Order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
        v[0] = s * 2.0 * x[3] + w[1] * 2.0;
        v[1] = s * x[3] + w[0] * x[2] * x[3];
        v[2] = w[1] * 2.0;
        v[3] = s * x[3] + w[0] * x[1] * x[3];
        v[4] = w[0] * x[0] * x[3];
        v[5] = w[1] * 2.0;
        v[6] = s * (2.0 * x[0] + x[1] + x[2]) + w[0] * x[1] * x[2];
        v[7] = s * x[0] + w[0] * x[0] * x[2];
        v[8] = s * x[0] + w[0] * x[0] * x[1];
        v[9] = w[1] * 2.0;
    }
}

/// Hock–Schittkowski 35 (inequality only).
struct Hs35;

impl Nlp for Hs35 {
    fn n(&self) -> usize {
        3
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![INF; 3])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF], vec![3.0])
    }
    fn objective(&self, x: &[f64]) -> f64 {
        9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
            + 2.0 * x[0] * x[0]
            + 2.0 * x[1] * x[1]
            + x[2] * x[2]
            + 2.0 * x[0] * x[1]
            + 2.0 * x[0] * x[2]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
        g[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
        g[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1] + 2.0 * x[2];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (0, 2)]
    }
    fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[1.0, 1.0, 2.0]);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 0), (1, 1), (2, 0), (2, 2)]
    }
    fn hessian_values(&self, _x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[4.0 * s, 2.0 * s, 4.0 * s, 2.0 * s, 2.0 * s]);
    }
}

/// `min ½‖x‖²  s.t.  x0 + x1 + x2 = 3,  x0 − x1 = 1`: x = (1.5, 0.5, 1), λ = (1, 0.5).
struct EqQp;

impl Nlp for EqQp {
    fn n(&self) -> usize {
        3
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 3], vec![INF; 3])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![3.0, 1.0], vec![3.0, 1.0])
    }
    fn objective(&self, x: &[f64]) -> f64 {
        0.5 * x.iter().map(|v| v * v).sum::<f64>()
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g.copy_from_slice(x);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1] + x[2];
        c[1] = x[0] - x[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (0, 2), (1, 0), (1, 1)]
    }
    fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0, -1.0]);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1), (2, 2)]
    }
    fn hessian_values(&self, _x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
        v.fill(s);
    }
}

/// Rosenbrock, unconstrained (no QP rows at all), exact Hessian indefinite at (−1.2, 1).
struct Rosenbrock;

impl Nlp for Rosenbrock {
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 2], vec![INF; 2])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (Vec::new(), Vec::new())
    }
    fn objective(&self, x: &[f64]) -> f64 {
        100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]);
    }
    fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 0), (1, 1)]
    }
    fn hessian_values(&self, x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
        v[0] = s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
        v[1] = s * (-400.0 * x[0]);
        v[2] = s * 200.0;
    }
}

/// Infeasible: `x0 + x1 ≥ 3` and `x0 + x1 ≤ 1` (linear, inconsistent) when `linear`,
/// else `x0² + x1² ≤ 1` and `x0 + x1 ≥ 3`.
struct Infeasible {
    linear: bool,
}

impl Nlp for Infeasible {
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-10.0; 2], vec![10.0; 2])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![3.0, -INF], vec![INF, 1.0])
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (x[0] - 0.3).powi(2) + (x[1] + 0.2).powi(2)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 0.3);
        g[1] = 2.0 * (x[1] + 0.2);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1];
        c[1] = if self.linear {
            x[0] + x[1]
        } else {
            x[0] * x[0] + x[1] * x[1]
        };
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0), (1, 1)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        if self.linear {
            v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]);
        } else {
            v.copy_from_slice(&[1.0, 1.0, 2.0 * x[0], 2.0 * x[1]]);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1)]
    }
    fn hessian_values(&self, _x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
        let q = if self.linear { 0.0 } else { 2.0 * w[1] };
        v[0] = 2.0 * s + q;
        v[1] = 2.0 * s + q;
    }
}

/// Wraps a problem and hides its Hessian.
struct NoHessian<P>(P);

impl<P: Nlp> Nlp for NoHessian<P> {
    fn n(&self) -> usize {
        self.0.n()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.bounds()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.constraint_bounds()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        self.0.objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        self.0.gradient(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        self.0.constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.0.jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        self.0.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn hessian_values(&self, _x: &[f64], _s: f64, _w: &[f64], _v: &mut [f64]) {}
    fn has_exact_hessian(&self) -> bool {
        false
    }
}

const HS71_X: [f64; 4] = [1.0, 4.742_999_64, 3.821_149_98, 1.379_408_29];
const HS71_F: f64 = 17.014_017_3;

fn assert_hs71(sol: &Solution) {
    assert_eq!(sol.status, Status::Converged, "{sol:#?}");
    for (a, b) in sol.x.iter().zip(HS71_X) {
        assert!((a - b).abs() < 1e-5, "x = {:?}", sol.x);
    }
    assert!(
        (sol.objective - HS71_F).abs() < 1e-6,
        "f = {}",
        sol.objective
    );
    assert!(sol.constraint_violation <= 1e-8);
    assert!(sol.stationarity <= 1e-6);
    // Sign convention: the active `c_0 ≥ 25` has λ_0 > 0, the active `x_0 ≥ 1` has z_0 > 0.
    assert!(
        sol.lambda[0] > 0.0 && sol.z[0] > 0.0,
        "λ = {:?}, z = {:?}",
        sol.lambda,
        sol.z
    );
    assert_eq!(sol.log.len(), sol.iterations);
    for (k, e) in sol.log.iter().enumerate() {
        assert_eq!(e.iteration, k);
    }
}

fn print_log(name: &str, sol: &Solution) {
    println!(
        "{name}: {:?} after {} iterations",
        sol.status, sol.iterations
    );
    for e in &sol.log {
        println!(
            "  {:3} f {:+.10e} viol {:.2e} stat {:.2e} comp {:.2e} |λ| {:.2e} |d| {:.2e} \
             α {:.3} {:?} μ {:.1e} qp {:2} it {:.1e}s ({} solves, {} rebuilt) ν {:.2e} δ {:.1e}",
            e.iteration,
            e.objective,
            e.constraint_violation,
            e.stationarity,
            e.complementarity,
            e.multiplier_norm,
            e.step_norm,
            e.alpha,
            e.kind,
            e.stabilization,
            e.qp_iterations,
            e.qp_time_s,
            e.qp_solves,
            e.qp_rebuilds,
            e.penalty,
            e.regularization,
        );
    }
}

#[test]
fn hs71_exact_hessian() {
    let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
    print_log("HS71 exact", &sol);
    println!(
        "  x {:?} λ {:?} z {:?} stat {:.2e} viol {:.2e} comp {:.2e}",
        sol.x, sol.lambda, sol.z, sol.stationarity, sol.constraint_violation, sol.complementarity
    );
    assert_hs71(&sol);
    // Newton-like: local convergence must not be slowed by the δI fallback.
    assert!(sol.iterations <= 15, "{} iterations", sol.iterations);
}

#[test]
fn hs71_bfgs() {
    let settings = Settings {
        force_bfgs: true,
        ..Settings::default()
    };
    let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &settings);
    print_log("HS71 BFGS", &sol);
    assert_hs71(&sol);
    // Same through `has_exact_hessian() == false`.
    let sol2 = solve(
        &NoHessian(Hs71),
        &[1.0, 5.0, 5.0, 1.0],
        &Settings::default(),
    );
    assert_hs71(&sol2);
    assert_eq!(sol2.iterations, sol.iterations);
}

#[test]
fn hs71_rebuild_matches_update() {
    let rebuild = Settings {
        reuse_qp: false,
        ..Settings::default()
    };
    let a = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
    let b = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &rebuild);
    assert_hs71(&a);
    assert_hs71(&b);
    let rebuilds = |s: &Solution| s.log.iter().map(|e| e.qp_rebuilds).sum::<usize>();
    let solves = |s: &Solution| s.log.iter().map(|e| e.qp_solves).sum::<usize>();
    assert_eq!(rebuilds(&b), solves(&b));
    assert!(
        rebuilds(&a) < solves(&a),
        "in-place updates were never used"
    );
    println!(
        "HS71 QP time: update {:.3e}s ({} solves, {} rebuilds), rebuild {:.3e}s ({} solves)",
        a.qp_time_s,
        solves(&a),
        rebuilds(&a),
        b.qp_time_s,
        solves(&b)
    );
}

#[test]
fn hs71_derivatives() {
    let chk = check_derivatives(&Hs71, &[1.3, 4.1, 3.7, 1.9], 1e-6);
    assert!(chk.structure_error.is_none());
    assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
    assert!(chk.max_jacobian_error < 1e-7, "{chk:?}");
    assert!(chk.max_hessian_error < 1e-6, "{chk:?}");
}

#[test]
fn derivative_check_detects_errors() {
    /// HS71 with a wrong Hessian entry for the second constraint.
    struct Broken;
    impl Nlp for Broken {
        fn n(&self) -> usize {
            4
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            Hs71.bounds()
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            Hs71.constraint_bounds()
        }
        fn objective(&self, x: &[f64]) -> f64 {
            Hs71.objective(x)
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            Hs71.gradient(x, g)
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            Hs71.constraints(x, c)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            Hs71.jacobian_structure()
        }
        fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
            Hs71.jacobian_values(x, v);
            v[5] *= 1.01;
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Hs71.hessian_structure()
        }
        fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
            Hs71.hessian_values(x, s, w, v);
            v[9] += w[1];
        }
    }
    let chk = check_derivatives(&Broken, &[1.3, 4.1, 3.7, 1.9], 1e-6);
    assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
    assert!(chk.max_jacobian_error > 1e-3, "{chk:?}");
    assert!(chk.max_hessian_error > 0.1, "{chk:?}");
    let bad = check_derivatives(&Hs71, &[1.0, 2.0], 1e-6);
    assert!(bad.structure_error.is_some());
}

#[test]
fn hs35_inequality_only() {
    let x_star = [4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0];
    for bfgs in [false, true] {
        let settings = Settings {
            force_bfgs: bfgs,
            ..Settings::default()
        };
        let sol = solve(&Hs35, &[0.5, 0.5, 0.5], &settings);
        print_log(if bfgs { "HS35 BFGS" } else { "HS35 exact" }, &sol);
        assert_eq!(sol.status, Status::Converged);
        assert!(
            (sol.objective - 1.0 / 9.0).abs() < 1e-8,
            "{}",
            sol.objective
        );
        for (a, b) in sol.x.iter().zip(x_star) {
            assert!((a - b).abs() < 1e-6, "{:?}", sol.x);
        }
        // Upper-side active constraint: λ ≤ 0 by convention; here λ = −2/9.
        assert!(
            (sol.lambda[0] + 2.0 / 9.0).abs() < 1e-6,
            "λ = {:?}",
            sol.lambda
        );
        assert!(sol.z.iter().all(|z| z.abs() < 1e-6), "z = {:?}", sol.z);
    }
    let chk = check_derivatives(&Hs35, &[0.3, 0.7, 1.1], 1e-6);
    assert!(chk.max_gradient_error.max(chk.max_jacobian_error) < 1e-7);
    assert!(chk.max_hessian_error < 1e-6);
}

#[test]
fn equality_quadratic_known_solution() {
    let sol = solve(&EqQp, &[10.0, -3.0, 7.0], &Settings::default());
    print_log("EqQp", &sol);
    assert_eq!(sol.status, Status::Converged);
    for (a, b) in sol.x.iter().zip([1.5, 0.5, 1.0]) {
        assert!((a - b).abs() < 1e-8, "{:?}", sol.x);
    }
    for (a, b) in sol.lambda.iter().zip([1.0, 0.5]) {
        assert!((a - b).abs() < 1e-7, "λ = {:?}", sol.lambda);
    }
    // The stabilised first step is inexact (μ > 0); the Newton–KKT phase then converges
    // quadratically: each Newton step squares the violation (up to a constant).
    assert!(sol.iterations <= 6, "{} iterations", sol.iterations);
    let newton: Vec<&IterationLog> = sol
        .log
        .iter()
        .filter(|e| e.kind == StepKind::Newton)
        .collect();
    assert!(newton.len() >= 2);
    for w in newton.windows(2) {
        let (a, b) = (w[0].constraint_violation, w[1].constraint_violation);
        assert!(
            b <= 10.0 * a * a,
            "violation {a:.2e} -> {b:.2e} is not quadratic"
        );
    }
}

#[test]
fn rosenbrock_unconstrained() {
    let sol = solve(&Rosenbrock, &[-1.2, 1.0], &Settings::default());
    print_log("Rosenbrock exact", &sol);
    assert_eq!(sol.status, Status::Converged);
    assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
    // From (0.5, 1) the Hessian is indefinite (∂²f/∂x0² = −98): δI must kick in.
    let sol = solve(&Rosenbrock, &[0.5, 1.0], &Settings::default());
    print_log("Rosenbrock exact from (0.5, 1)", &sol);
    assert_eq!(sol.status, Status::Converged);
    assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
    assert!(sol.log[0].regularization > 0.0, "expected a δI fallback");
    let bfgs = solve(
        &Rosenbrock,
        &[-1.2, 1.0],
        &Settings {
            force_bfgs: true,
            ..Settings::default()
        },
    );
    assert_eq!(bfgs.status, Status::Converged, "{:?}", bfgs.status);
    assert!((bfgs.x[0] - 1.0).abs() < 1e-5 && (bfgs.x[1] - 1.0).abs() < 1e-5);
}

#[test]
fn infeasible_problems_do_not_converge() {
    let sol = solve(
        &Infeasible { linear: true },
        &[0.0, 0.0],
        &Settings::default(),
    );
    print_log("Infeasible linear", &sol);
    assert_eq!(sol.status, Status::Infeasible);
    // The violation was minimised: x0 + x1 ∈ [1, 3] gives total violation 2 (max 2 or 1).
    let s = sol.x[0] + sol.x[1];
    assert!((1.0 - 1e-6..=3.0 + 1e-6).contains(&s), "x = {:?}", sol.x);
    assert_eq!(sol.log.len(), sol.iterations);

    for bfgs in [false, true] {
        let settings = Settings {
            force_bfgs: bfgs,
            max_iterations: 60,
            ..Settings::default()
        };
        let sol = solve(&Infeasible { linear: false }, &[0.1, -0.4], &settings);
        print_log("Infeasible nonlinear", &sol);
        assert_ne!(sol.status, Status::Converged);
        assert!(sol.constraint_violation > 0.1);
        assert_eq!(sol.log.len(), sol.iterations);
    }
}

#[test]
fn bad_input_is_reported() {
    let s = Settings::default();
    let sol = solve(&Hs71, &[1.0, 2.0], &s);
    assert!(
        matches!(sol.status, Status::InvalidInput(_)),
        "{:?}",
        sol.status
    );
    let sol = solve(&Hs71, &[1.0, f64::NAN, 1.0, 1.0], &s);
    assert!(matches!(sol.status, Status::InvalidInput(_)));
    let bad = Settings {
        qp_direct_solve_method: "nonsense".into(),
        ..Settings::default()
    };
    let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &bad);
    assert!(
        matches!(sol.status, Status::InvalidInput(_)),
        "{:?}",
        sol.status
    );

    /// Crossed bounds and an out-of-range Jacobian entry.
    struct Crossed(bool);
    impl Nlp for Crossed {
        fn n(&self) -> usize {
            1
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            if self.0 {
                (vec![1.0], vec![0.0])
            } else {
                (vec![0.0], vec![1.0])
            }
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![0.0], vec![1.0])
        }
        fn objective(&self, x: &[f64]) -> f64 {
            x[0]
        }
        fn gradient(&self, _x: &[f64], g: &mut [f64]) {
            g[0] = 1.0;
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            c[0] = x[0];
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, if self.0 { 0 } else { 3 })]
        }
        fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
            v[0] = 1.0;
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn hessian_values(&self, _x: &[f64], _s: f64, _w: &[f64], _v: &mut [f64]) {}
    }
    for crossed in [true, false] {
        let sol = solve(&Crossed(crossed), &[0.5], &s);
        assert!(
            matches!(sol.status, Status::InvalidInput(_)),
            "{:?}",
            sol.status
        );
        assert_eq!(sol.iterations, 0);
    }
}

#[test]
fn non_finite_start_is_reported() {
    /// `f = ln x`, evaluated at a point outside its domain.
    struct Log;
    impl Nlp for Log {
        fn n(&self) -> usize {
            1
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![-INF], vec![INF])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (Vec::new(), Vec::new())
        }
        fn objective(&self, x: &[f64]) -> f64 {
            x[0].ln()
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g[0] = 1.0 / x[0];
        }
        fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0)]
        }
        fn hessian_values(&self, x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
            v[0] = -s / (x[0] * x[0]);
        }
    }
    let sol = solve(&Log, &[-1.0], &Settings::default());
    assert_eq!(sol.status, Status::NonFinite);
    // Unbounded below from a valid start: must stop without panicking.
    let sol = solve(
        &Log,
        &[2.0],
        &Settings {
            max_iterations: 30,
            ..Settings::default()
        },
    );
    assert_ne!(sol.status, Status::Converged);
    assert_eq!(sol.log.len(), sol.iterations);
}

/// A small NLP given by closures over dense derivatives (tests only).
struct Dense {
    n: usize,
    bounds: (Vec<f64>, Vec<f64>),
    rows: (Vec<f64>, Vec<f64>),
    f: fn(&[f64]) -> f64,
    g: fn(&[f64], &mut [f64]),
    c: fn(&[f64], &mut [f64]),
    /// Dense row-major Jacobian.
    j: fn(&[f64], &mut [f64]),
    /// Dense lower-triangular Lagrangian Hessian `σ∇²f + Σ w_i ∇²c_i`, row-major over
    /// `(r, c)` with `c ≤ r`.
    h: fn(&[f64], f64, &[f64], &mut [f64]),
}

impl Nlp for Dense {
    fn n(&self) -> usize {
        self.n
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.bounds.clone()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.rows.clone()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (self.f)(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        (self.g)(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        (self.c)(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let m = self.rows.0.len();
        (0..m)
            .flat_map(|i| (0..self.n).map(move |j| (i, j)))
            .collect()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        (self.j)(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.n)
            .flat_map(|r| (0..=r).map(move |c| (r, c)))
            .collect()
    }
    fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
        (self.h)(x, s, w, v)
    }
}

fn max_multiplier(sol: &Solution) -> f64 {
    sol.lambda
        .iter()
        .chain(&sol.z)
        .fold(0.0f64, |a, b| a.max(b.abs()))
}

/// The touchdown-impulse block of the five-link benchmark in miniature: an equality row pins
/// `Λ` to a line that meets the friction cone `|Λx| ≤ 0.7Λz` only at its vertex, so the feasible
/// set in `Λ` is one point, the linearised constraints have no interior anywhere, and the
/// multipliers form a ray. `f* = 5` at `Λ = 0`, `θ = 0`.
fn impact_block() -> Dense {
    Dense {
        n: 3, // (Λx, Λz, θ)
        bounds: (vec![-INF; 3], vec![INF; 3]),
        rows: (vec![0.0, 0.0, 0.0, 0.0], vec![0.0, 0.0, INF, INF]),
        f: |x| (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2) + x[2] * x[2],
        g: |x, g| {
            g[0] = 2.0 * (x[0] - 1.0);
            g[1] = 2.0 * (x[1] - 2.0);
            g[2] = 2.0 * x[2];
        },
        c: |x, c| {
            c[0] = x[2];
            c[1] = (1.8 + x[2].sin()) * x[0] + 1.92 * x[1];
            c[2] = 0.7 * x[1] - x[0];
            c[3] = 0.7 * x[1] + x[0];
        },
        j: |x, v| {
            v.fill(0.0);
            v[2] = 1.0;
            v[3] = 1.8 + x[2].sin();
            v[4] = 1.92;
            v[5] = x[0] * x[2].cos();
            v[6] = -1.0;
            v[7] = 0.7;
            v[9] = 1.0;
            v[10] = 0.7;
        },
        h: |x, s, w, v| {
            // Lower triangle (0,0) (1,0) (1,1) (2,0) (2,1) (2,2).
            v.fill(0.0);
            v[0] = 2.0 * s;
            v[2] = 2.0 * s;
            v[3] = w[1] * x[2].cos();
            v[5] = 2.0 * s - w[1] * x[0] * x[2].sin();
        },
    }
}

#[test]
fn impact_block_converges_with_bounded_multipliers() {
    let nlp = impact_block();
    let chk = check_derivatives(&nlp, &[0.3, 0.8, 0.2], 1e-6);
    assert!(
        chk.max_jacobian_error.max(chk.max_hessian_error) < 1e-6,
        "{chk:?}"
    );
    for x0 in [[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-0.4, 1.5, -0.3]] {
        let sol = solve(&nlp, &x0, &Settings::default());
        print_log("impact block", &sol);
        assert_eq!(sol.status, Status::Converged, "from {x0:?}");
        // |f − f*| ≤ |λ|·violation + O(violation²) with violation ≤ 1e-8.
        assert!((sol.objective - 5.0).abs() < 1e-7, "f = {}", sol.objective);
        assert!(sol.x.iter().all(|v| v.abs() < 1e-6), "x = {:?}", sol.x);
        assert!(sol.stationarity <= 1e-6 && sol.constraint_violation <= 1e-8);
        // The multipliers lie on a ray; the stabilised QP must pick a bounded point of it.
        assert!(max_multiplier(&sol) < 20.0, "λ = {:?}", sol.lambda);
    }
}

#[test]
fn complementarity_corner_converges() {
    // min (x−1)² + (y−1)² s.t. x, y ≥ 0, x·y ≤ 0: at (1, 0) the active bound y ≥ 0 and the
    // row x·y ≤ 0 have parallel gradients (MFCQ fails); f* = 1.
    let nlp = Dense {
        n: 2,
        bounds: (vec![0.0, 0.0], vec![INF, INF]),
        rows: (vec![-INF], vec![0.0]),
        f: |x| (x[0] - 1.0).powi(2) + (x[1] - 1.0).powi(2),
        g: |x, g| {
            g[0] = 2.0 * (x[0] - 1.0);
            g[1] = 2.0 * (x[1] - 1.0);
        },
        c: |x, c| c[0] = x[0] * x[1],
        j: |x, v| {
            v[0] = x[1];
            v[1] = x[0];
        },
        h: |_x, s, w, v| {
            v[0] = 2.0 * s;
            v[1] = w[0];
            v[2] = 2.0 * s;
        },
    };
    let sol = solve(&nlp, &[0.8, 0.3], &Settings::default());
    print_log("complementarity corner", &sol);
    assert_eq!(sol.status, Status::Converged);
    assert!((sol.objective - 1.0).abs() < 1e-7, "f = {}", sol.objective);
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-6 && sol.x[1].abs() < 1e-6,
        "x = {:?}",
        sol.x
    );
    assert!(
        max_multiplier(&sol) < 100.0,
        "λ = {:?} z = {:?}",
        sol.lambda,
        sol.z
    );
}

#[test]
fn repeated_and_redundant_rows_converge() {
    // min x² + y² s.t. x + y ≥ 1 (twice) and 2x + 2y ≥ 2: three active rows of rank one;
    // x* = (½, ½), f* = ½, λ₁ + λ₂ + 2λ₃ = 1.
    let nlp = Dense {
        n: 2,
        bounds: (vec![-INF; 2], vec![INF; 2]),
        rows: (vec![1.0, 1.0, 2.0], vec![INF, INF, INF]),
        f: |x| x[0] * x[0] + x[1] * x[1],
        g: |x, g| {
            g[0] = 2.0 * x[0];
            g[1] = 2.0 * x[1];
        },
        c: |x, c| {
            c[0] = x[0] + x[1];
            c[1] = x[0] + x[1];
            c[2] = 2.0 * (x[0] + x[1]);
        },
        j: |_x, v| v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0, 2.0, 2.0]),
        h: |_x, s, _w, v| {
            v[0] = 2.0 * s;
            v[1] = 0.0;
            v[2] = 2.0 * s;
        },
    };
    let sol = solve(&nlp, &[3.0, -1.0], &Settings::default());
    print_log("redundant rows", &sol);
    assert_eq!(sol.status, Status::Converged);
    assert!((sol.x[0] - 0.5).abs() < 1e-7 && (sol.x[1] - 0.5).abs() < 1e-7);
    let l = &sol.lambda;
    assert!((l[0] + l[1] + 2.0 * l[2] - 1.0).abs() < 1e-6, "λ = {l:?}");
    assert!(l.iter().all(|&v| v >= -1e-8), "λ = {l:?}");
}

#[test]
fn hs13_without_kkt_point_is_not_reported_converged() {
    // Hock–Schittkowski 13: min (x1 − 2)² + x2² s.t. (1 − x1)³ − x2 ≥ 0, x ≥ 0. The minimiser
    // (1, 0) is a cusp where no multipliers exist.
    let nlp = Dense {
        n: 2,
        bounds: (vec![0.0, 0.0], vec![INF, INF]),
        rows: (vec![0.0], vec![INF]),
        f: |x| (x[0] - 2.0).powi(2) + x[1] * x[1],
        g: |x, g| {
            g[0] = 2.0 * (x[0] - 2.0);
            g[1] = 2.0 * x[1];
        },
        c: |x, c| c[0] = (1.0 - x[0]).powi(3) - x[1],
        j: |x, v| {
            v[0] = -3.0 * (1.0 - x[0]).powi(2);
            v[1] = -1.0;
        },
        h: |x, s, w, v| {
            v[0] = 2.0 * s + w[0] * 6.0 * (1.0 - x[0]);
            v[1] = 0.0;
            v[2] = 2.0 * s;
        },
    };
    let sol = solve(&nlp, &[-2.0, -2.0], &Settings::default());
    print_log("HS13", &sol);
    assert_ne!(sol.status, Status::Converged);
    // It still ends near the minimiser, nearly feasible.
    assert!(
        sol.constraint_violation <= 1e-2,
        "{}",
        sol.constraint_violation
    );
    assert!(
        (sol.x[0] - 1.0).abs() < 0.1 && sol.x[1] < 0.05,
        "x = {:?}",
        sol.x
    );
}

#[test]
fn hs6_equality_constrained() {
    // Hock–Schittkowski 6: min (1 − x1)² s.t. 10(x2 − x1²) = 0 from (−1.2, 1); x* = (1, 1).
    let nlp = Dense {
        n: 2,
        bounds: (vec![-INF; 2], vec![INF; 2]),
        rows: (vec![0.0], vec![0.0]),
        f: |x| (1.0 - x[0]).powi(2),
        g: |x, g| {
            g[0] = -2.0 * (1.0 - x[0]);
            g[1] = 0.0;
        },
        c: |x, c| c[0] = 10.0 * (x[1] - x[0] * x[0]),
        j: |x, v| {
            v[0] = -20.0 * x[0];
            v[1] = 10.0;
        },
        h: |_x, s, w, v| {
            v[0] = 2.0 * s - 20.0 * w[0];
            v[1] = 0.0;
            v[2] = 0.0;
        },
    };
    let sol = solve(&nlp, &[-1.2, 1.0], &Settings::default());
    print_log("HS6", &sol);
    assert_eq!(sol.status, Status::Converged);
    assert!(sol.objective.abs() < 1e-10);
    assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
}

/// HS71 declaring its whole Lagrangian Hessian as one nonconvex block (remainder zero), or a
/// block with a repeated variable.
struct Hs71Blocked {
    blocks: Vec<Vec<usize>>,
}

impl Nlp for Hs71Blocked {
    fn n(&self) -> usize {
        Hs71.n()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        Hs71.bounds()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        Hs71.constraint_bounds()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        Hs71.objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        Hs71.gradient(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        Hs71.constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        Hs71.jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        Hs71.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        Hs71.hessian_structure()
    }
    fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
        Hs71.hessian_values(x, s, w, v)
    }
    fn hessian_blocks(&self) -> Vec<Vec<usize>> {
        self.blocks.clone()
    }
    fn hessian_block_values(&self, x: &[f64], s: f64, w: &[f64], blocks: &mut [Vec<f64>]) {
        let mut v = vec![0.0; 10];
        Hs71.hessian_values(x, s, w, &mut v);
        let full = &mut blocks[0];
        for (&(i, j), &h) in Hs71.hessian_structure().iter().zip(&v) {
            full[i * 4 + j] = h;
            full[j * 4 + i] = h;
        }
    }
}

#[test]
fn block_convexification_converges_like_the_global_shift() {
    let nlp = Hs71Blocked {
        blocks: vec![vec![0, 1, 2, 3]],
    };
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let blocks = solve(&nlp, &x0, &Settings::default());
    print_log("HS71 blocks", &blocks);
    assert_hs71(&blocks);
    let global = solve(
        &nlp,
        &x0,
        &Settings {
            convexification: Convexification::GlobalShift,
            ..Settings::default()
        },
    );
    assert_hs71(&global);
    assert!(blocks.iterations <= 15, "{} iterations", blocks.iterations);
}

#[test]
fn invalid_blocks_and_qp_tolerances_are_refused() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let repeated = Hs71Blocked {
        blocks: vec![vec![0, 1, 1]],
    };
    let sol = solve(&repeated, &x0, &Settings::default());
    assert!(
        matches!(&sol.status, Status::InvalidInput(m) if m.contains("block 0 repeats")),
        "{:?}",
        sol.status
    );
    let outside = Hs71Blocked {
        blocks: vec![vec![0, 7]],
    };
    let sol = solve(&outside, &x0, &Settings::default());
    assert!(
        matches!(&sol.status, Status::InvalidInput(m) if m.contains("variable 7")),
        "{:?}",
        sol.status
    );
    let crossed = Settings {
        qp_tolerance_loose: 1e-12,
        ..Settings::default()
    };
    let sol = solve(&Hs71, &x0, &crossed);
    assert!(
        matches!(&sol.status, Status::InvalidInput(m) if m.contains("qp_tolerance_loose")),
        "{:?}",
        sol.status
    );
}

#[test]
fn projection_correction_is_the_least_norm_step_onto_the_linearised_active_set() {
    // HS71 with both rows active (the inequality on its lower side, λ > 0) and x_1 held at
    // its lower bound (z > 0): the correction must meet J_A s = −(c_A(x̂) − side_A) with
    // s_1 = 0, and be the least-norm such step, i.e. orthogonal to the null space of J_AF.
    let settings = Settings::default();
    let x = [1.2, 4.6, 3.9, 1.5];
    let prob = validate(&Hs71, &x, &settings).expect("valid problem");
    let mut jv = vec![0.0; prob.jac.len()];
    Hs71.jacobian_values(&x, &mut jv);
    let x_trial = [1.0, 4.7, 3.8, 1.4];
    let mut c_trial = [0.0; 2];
    Hs71.constraints(&x_trial, &mut c_trial);
    let (lambda, z) = ([0.7, -0.2], [0.3, 0.0, 0.0, 0.0]);
    let s = eqp::projection_correction(&prob, &x_trial, &c_trial, &jv, &lambda, &z, &settings)
        .expect("a correction");
    assert_eq!(s[0], 0.0, "the held bound moved");
    let js = prob.jac_times(&jv, &s);
    for (i, side) in [(0, 25.0), (1, 40.0)] {
        let target = -(c_trial[i] - side);
        assert!(
            (js[i] - target).abs() <= 1e-8 * (1.0 + target.abs()),
            "row {i}: J s = {} against {target}",
            js[i]
        );
    }
    // Null direction of the free columns (x_2, x_3, x_4) of the two rows: their cross product.
    let r0 = [jv[1], jv[2], jv[3]];
    let r1 = [jv[5], jv[6], jv[7]];
    let null = [
        r0[1] * r1[2] - r0[2] * r1[1],
        r0[2] * r1[0] - r0[0] * r1[2],
        r0[0] * r1[1] - r0[1] * r1[0],
    ];
    let along: f64 = (0..3).map(|k| s[k + 1] * null[k]).sum();
    let scale = norm_inf(&s) * norm_inf(&null);
    assert!(
        along.abs() <= 1e-9 * scale,
        "not least-norm: sᵀn = {along:e}"
    );
}

/// The observer sees the start and every accepted step's end, as numbered by the log.
#[test]
fn observer_sees_every_iterate() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut seen: Vec<(usize, Vec<f64>, f64)> = Vec::new();
    let sol = solve_observed(&Hs71, &x0, &Settings::default(), &mut |it: &Iteration<
        '_,
    >| {
        seen.push((it.iteration, it.x.to_vec(), it.objective))
    });
    assert_hs71(&sol);
    // Converged at the last logged iteration, whose iterate is the last one observed.
    assert_eq!(seen.len(), sol.iterations);
    for (k, (s, log)) in seen.iter().zip(&sol.log).enumerate() {
        assert_eq!(s.0, k);
        assert_eq!(s.2, log.objective);
    }
    assert_eq!(seen.last().unwrap().1, sol.x);
    assert_eq!(seen[0].1, x0);
}

/// Clarabel cannot meet a QP tolerance of 1e-16; its solutions are then used at the reduced
/// tolerance, and counted.
#[test]
fn qps_short_of_their_tolerance_are_counted() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let sol = solve(&Hs71, &x0, &Settings::default());
    assert_eq!(sol.qp_acceptable, 0);
    let strict = Settings {
        qp_tolerance: 1e-16,
        qp_tolerance_loose: 1e-16,
        ..Settings::default()
    };
    let sol = solve(&Hs71, &x0, &strict);
    assert_hs71(&sol);
    assert!(sol.qp_acceptable > 0, "{:?}", sol.status);
    let per_iteration: usize = sol.log.iter().map(|l| l.qp_acceptable).sum();
    assert_eq!(per_iteration, sol.qp_acceptable);
}

#[test]
fn settings_are_validated_by_field() {
    assert_eq!(Settings::default().validate(), Ok(()));
    let field = |s: Settings| s.validate().unwrap_err().field;
    let d = Settings::default;
    let s = Settings {
        backtrack: 1.0,
        ..d()
    };
    assert_eq!(field(s), "backtrack");
    let s = Settings {
        qp_direct_solve_method: "magic".into(),
        ..d()
    };
    assert_eq!(field(s), "qp_direct_solve_method");
    let s = Settings {
        stabilization_min: 1.0,
        stabilization_max: 0.1,
        ..d()
    };
    assert_eq!(field(s), "stabilization_max");
    let s = Settings {
        min_step: f64::NAN,
        ..d()
    };
    assert_eq!(field(s), "min_step");
    assert_eq!(Status::QpFailed("x".into()).to_string(), "QpFailed(\"x\")");
    assert_eq!(Status::MaxIterations.to_string(), "MaxIterations");
    assert!(Status::Converged.is_converged() && !Status::Infeasible.is_converged());
}
