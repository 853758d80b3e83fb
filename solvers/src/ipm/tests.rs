use super::*;
use crate::hock_schittkowski::{subset, Problem as Hs, TestProblem};
use crate::observe::Iteration;
use crate::Real;

const INF: f64 = f64::INFINITY;

/// `‖∇f − Jᵀλ − z‖∞` of the library's Lagrangian, from the returned multipliers.
fn our_stationarity(nlp: &dyn Nlp, sol: &Solution) -> f64 {
    let n = nlp.n();
    let mut g = vec![0.0; n];
    nlp.gradient(&sol.x, &mut g);
    let jac = nlp.jacobian_structure();
    let mut jv = vec![0.0; jac.len()];
    nlp.jacobian_values(&sol.x, &mut jv);
    for (&(i, j), v) in jac.iter().zip(&jv) {
        g[j] -= v * sol.lambda[i];
    }
    (0..n).fold(0.0, |a: f64, j| a.max((g[j] - sol.z[j]).abs()))
}

fn used(sol: &Solution, f: impl Fn(&IterationLog) -> bool) -> bool {
    sol.log.iter().any(f)
}

fn check_subset(settings: &Settings) -> Vec<(&'static str, usize)> {
    let mut iterations = Vec::new();
    for e in subset() {
        let sol = solve(e.nlp.as_ref(), &e.start, settings);
        iterations.push((e.name, sol.iterations));
        if !e.has_kkt_point {
            assert!(
                !matches!(sol.status, Status::Converged | Status::Acceptable),
                "{}: {}",
                e.name,
                sol.status
            );
            continue;
        }
        assert_eq!(sol.status, Status::Converged, "{}: {}", e.name, sol.status);
        let near = |f: f64| (sol.objective - f).abs() / f.abs().max(1.0) < 1e-6;
        assert!(
            near(e.optimum) || e.other_local_minima.iter().any(|&f| near(f)),
            "{}: f = {} against {} (or {:?})",
            e.name,
            sol.objective,
            e.optimum,
            e.other_local_minima
        );
        let stat = our_stationarity(e.nlp.as_ref(), &sol);
        assert!(stat <= 1e-6, "{}: stationarity {stat}", e.name);
    }
    iterations
}

#[test]
fn monotone_reaches_the_published_optima() {
    let it = check_subset(&Settings::default());
    eprintln!("monotone iterations: {it:?}");
}

#[test]
fn adaptive_reaches_the_published_optima() {
    let settings = Settings {
        mu_strategy: MuStrategy::Adaptive,
        ..Settings::default()
    };
    let it = check_subset(&settings);
    eprintln!("adaptive iterations: {it:?}");
}

#[test]
fn hs71_multipliers_in_our_sign_convention() {
    let e = subset().into_iter().find(|e| e.name == "HS71").unwrap();
    let sol = solve(e.nlp.as_ref(), &e.start, &Settings::ipopt_peer());
    assert_eq!(sol.status, Status::Converged);
    let expected = [0.55229366, -0.16146857];
    for (l, want) in sol.lambda.iter().zip(expected) {
        assert!((l - want).abs() < 1e-6, "λ = {:?}", sol.lambda);
    }
    assert!((sol.z[0] - 1.08787121).abs() < 1e-6, "z = {:?}", sol.z);
    assert!(sol.z[1..].iter().all(|z| z.abs() < 1e-6), "z = {:?}", sol.z);
}

/// The generic functions of the small test problems, selected by an index.
fn small_functions<S: Real>(which: usize, x: &[S]) -> (S, Vec<S>) {
    let one = S::from(1.0);
    match which {
        // x² + y² ≤ 1 and x + y ≥ 3: infeasible.
        0 => (
            (x[0] - 2.0) * (x[0] - 2.0) + x[1] * x[1],
            vec![x[0] * x[0] + x[1] * x[1], x[0] + x[1]],
        ),
        // Wächter & Biegler (2000): min x₀ s.t. x₀² − x₁ − 1 = 0, x₀ − x₂ − 1/2 = 0.
        1 => (x[0], vec![x[0] * x[0] - x[1] - 1.0, x[0] - x[2] - 0.5]),
        // MPCC corner: min (x−1)² + (y−1)² s.t. x·y ≤ 0, x, y ≥ 0.
        2 => (
            (x[0] - one) * (x[0] - one) + (x[1] - one) * (x[1] - one),
            vec![x[0] * x[1]],
        ),
        // Duplicate equality rows: min (x−2)² + (y−1)² s.t. x + y = 1 twice.
        3 => (
            (x[0] - 2.0) * (x[0] - 2.0) + (x[1] - one) * (x[1] - one),
            vec![x[0] + x[1], x[0] + x[1]],
        ),
        // Nonconvex: min −x² on [−1, 2].
        4 => (-(x[0] * x[0]), Vec::new()),
        // NaN at the start: min √x on x ≤ 4.
        _ => (x[0].sqrt(), Vec::new()),
    }
}

/// Problem `which` of `small_functions` with its data.
struct Case {
    which: usize,
    n: usize,
    bounds: (Vec<f64>, Vec<f64>),
    rows: (Vec<f64>, Vec<f64>),
    start: Vec<f64>,
}

impl TestProblem for Case {
    fn name(&self) -> &'static str {
        "case"
    }
    fn n(&self) -> usize {
        self.n
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.bounds.clone()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.rows.clone()
    }
    fn start(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn optimum(&self) -> f64 {
        f64::NAN
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        small_functions(self.which, x)
    }
}

fn case(which: usize) -> Hs<Case> {
    let c = match which {
        0 => Case {
            which,
            n: 2,
            bounds: (vec![-INF; 2], vec![INF; 2]),
            rows: (vec![-INF, 3.0], vec![1.0, INF]),
            start: vec![0.5, 0.5],
        },
        1 => Case {
            which,
            n: 3,
            bounds: (vec![-INF, 0.0, 0.0], vec![INF; 3]),
            rows: (vec![0.0, 0.0], vec![0.0, 0.0]),
            start: vec![-2.0, 1.0, 1.0],
        },
        2 => Case {
            which,
            n: 2,
            bounds: (vec![0.0; 2], vec![INF; 2]),
            rows: (vec![-INF], vec![0.0]),
            start: vec![0.9, 0.2],
        },
        3 => Case {
            which,
            n: 2,
            bounds: (vec![-INF; 2], vec![INF; 2]),
            rows: (vec![1.0, 1.0], vec![1.0, 1.0]),
            start: vec![0.0, 0.0],
        },
        4 => Case {
            which,
            n: 1,
            bounds: (vec![-1.0], vec![2.0]),
            rows: (Vec::new(), Vec::new()),
            start: vec![0.5],
        },
        _ => Case {
            which,
            n: 1,
            bounds: (vec![-INF], vec![4.0]),
            rows: (Vec::new(), Vec::new()),
            start: vec![-1.0],
        },
    };
    Hs(c)
}

#[test]
fn an_infeasible_problem_is_reported_locally_infeasible() {
    let p = case(0);
    let sol = solve(&p, &p.0.start, &Settings::default());
    assert_eq!(sol.status, Status::Infeasible, "{}", sol.status);
    assert!(used(&sol, |l| l.kind == StepKind::Restoration));
    eprintln!("infeasible: {} iterations", sol.iterations);
}

/// The Wächter–Biegler example (min x₁ s.t. x₁² − x₂ − 1 = 0, x₁ − x₃ − 1/2 = 0, x₂, x₃ ≥ 0),
/// on which a line-search IPM without restoration fails. Ours enters restoration, but the ℓ1
/// restoration ends at x = (−1, 0, 0), a local minimiser of ‖c‖₁ on x₂, x₃ ≥ 0, and the solve
/// is reported locally infeasible (IPOPT reaches the optimum (1, 0, 1/2) from (−2, 1, 1)): a
/// known weakness of our restoration phase, pinned here so that a change shows. (With the
/// previous KKT ordering the start (−10, 0.1, 0.1) happened to converge.) Without restoration
/// the line search's failure is the status.
#[test]
fn the_waechter_biegler_example_enters_restoration_and_ends_at_the_infeasibility_minimiser() {
    let p = case(1);
    let start = [-2.0, 1.0, 1.0];
    let sol = solve(&p, &start, &Settings::default());
    assert!(used(&sol, |l| l.kind == StepKind::Restoration));
    assert_eq!(sol.status, Status::Infeasible, "{}", sol.status);
    for (x, want) in sol.x.iter().zip([-1.0, 0.0, 0.0]) {
        assert!((x - want).abs() < 1e-6, "x = {:?}", sol.x);
    }
    let without = solve(
        &p,
        &start,
        &Settings {
            restoration: false,
            ..Settings::default()
        },
    );
    assert_eq!(without.status, Status::RestorationFailed);
}

#[test]
fn a_degenerate_complementarity_corner_is_reached() {
    // `x·y − s = 0, s ≤ 0, x, y > 0` has no interior, so no barrier problem has a solution:
    // `y, s → 0` with diverging multipliers until Σ overflows. The monotone rule never sees a
    // solved barrier problem and stalls at μ ≈ 3e-3 near (0.9987, 0) (search direction failed);
    // Mehrotra probing drives μ down and the last acceptable iterate, (1, 6e-16), is returned.
    // The symmetric start (0.5, 0.5) stays on the diagonal and goes to the corner (0, 0).
    let p = case(2);
    let settings = Settings {
        mu_strategy: MuStrategy::Adaptive,
        ..Settings::default()
    };
    let sol = solve(&p, &p.0.start, &settings);
    assert!(
        matches!(sol.status, Status::Converged | Status::Acceptable),
        "{}",
        sol.status
    );
    let at = |a: [f64; 2]| (sol.x[0] - a[0]).abs() < 1e-4 && (sol.x[1] - a[1]).abs() < 1e-4;
    assert!(at([1.0, 0.0]) || at([0.0, 1.0]), "x = {:?}", sol.x);
    eprintln!(
        "mpcc: {} in {} iterations, x = {:?}",
        sol.status, sol.iterations, sol.x
    );
}

/// A rank-deficient Jacobian (two identical equality rows): the static regularisation of the
/// rows (`kkt.rs`) keeps the augmented system nonsingular, so the solve converges with a
/// stationary multiplier split between the two rows.
#[test]
fn duplicate_equality_rows_are_solved_through_the_row_regularisation() {
    let p = case(3);
    let sol = solve(&p, &p.0.start, &Settings::default());
    assert_eq!(sol.status, Status::Converged, "{}", sol.status);
    assert!(
        sol.log.iter().all(|l| l.factorizations <= 2),
        "no correction loop"
    );
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-6 && sol.x[1].abs() < 1e-6,
        "{:?}",
        sol.x
    );
    assert!(our_stationarity(&p, &sol) < 1e-6);
}

#[test]
fn a_nonconvex_objective_needs_the_hessian_perturbation() {
    let p = case(4);
    let sol = solve(&p, &p.0.start, &Settings::default());
    assert_eq!(sol.status, Status::Converged, "{}", sol.status);
    assert!(used(&sol, |l| l.delta_w > 0.0 && l.factorizations > 1));
    assert!((sol.x[0] - 2.0).abs() < 1e-6, "{:?}", sol.x);
    assert!(sol.z[0] < 0.0, "upper bound active: z = {:?}", sol.z);
    assert!(our_stationarity(&p, &sol) < 1e-6);
}

#[test]
fn invalid_input_is_reported_without_panicking() {
    let hs71 = subset().into_iter().find(|e| e.name == "HS71").unwrap();
    let sol = solve(hs71.nlp.as_ref(), &[1.0, 2.0], &Settings::default());
    assert!(matches!(&sol.status, Status::InvalidInput(w) if w.contains("length")));

    let mut crossed = case(4);
    crossed.0.bounds = (vec![3.0], vec![2.0]);
    let sol = solve(&crossed, &[0.5], &Settings::default());
    assert!(matches!(&sol.status, Status::InvalidInput(w) if w.contains("bounds")));

    let p = case(5);
    let sol = solve(&p, &p.0.start, &Settings::default());
    assert_eq!(sol.status, Status::NonFinite);

    let bad = Settings {
        tau_min: 1.5,
        ..Settings::default()
    };
    let err = bad.validate().unwrap_err();
    assert_eq!(err.field, "tau_min");
    assert!(err.to_string().contains("tau_min"));
    let sol = solve(&p, &p.0.start, &bad);
    assert!(matches!(&sol.status, Status::InvalidInput(w) if w.contains("tau_min")));
}

#[test]
fn the_log_printer_has_ipopt_columns() {
    let e = subset().into_iter().find(|e| e.name == "HS71").unwrap();
    let sol = solve(e.nlp.as_ref(), &e.start, &Settings::default());
    assert!(log_header().contains("inf_pr") && log_header().contains("alpha_pr"));
    let line = log_line(&sol.log[0]);
    assert!(line.trim_start().starts_with('0'), "{line}");
    assert_eq!(sol.iterations + 1, sol.log.len());
}

/// The observer sees every logged iterate (start included), with the log's numbers.
#[test]
fn observer_sees_every_logged_iterate() {
    let e = subset().into_iter().find(|e| e.name == "HS71").unwrap();
    let mut seen: Vec<(usize, f64, f64)> = Vec::new();
    let sol = solve_observed(
        e.nlp.as_ref(),
        &e.start,
        &Settings::default(),
        &mut |it: &Iteration<'_>| seen.push((it.iteration, it.objective, it.residual)),
    );
    assert!(sol.status.is_converged(), "{}", sol.status);
    assert!(Status::Acceptable.is_converged() && !Status::Infeasible.is_converged());
    assert_eq!(seen.len(), sol.log.len());
    for (s, l) in seen.iter().zip(&sol.log) {
        assert_eq!(*s, (l.iteration, l.objective, l.constraint_violation));
    }
}
