//! Gait-planning hot paths on the benchmark NLP (`ref_T1.5`): building the NLP and its
//! initial guess, the derivative evaluations one SQP iteration needs (staged and dense paths),
//! one SQP iteration and one interior-point iteration from the Sec. 7 guess, the whole solves
//! of the trapezoidal N = 20 and N = 40 cases from that guess (SQP today and with the settings
//! of before, and the interior-point method), and the thesis's framework planner (GCIPM BVP,
//! inverse kinematics and dynamics on 200 intervals).

use criterion::{criterion_group, criterion_main, Criterion};
use stride::planning::nlp::{DerivativePath, GaitNlp};
use stride::planning::{self, gcipm, guess, GaitSpec, Scheme};
use stride_solvers::nlp::Nlp;
use stride_solvers::{ipm, sqp};

fn benches(c: &mut Criterion) {
    for (scheme, n) in [(Scheme::Trap, 40), (Scheme::Hs, 40)] {
        let spec = GaitSpec::reference(n, scheme);
        let name = format!("{}_n{n}", scheme.name());
        c.bench_function(&format!("plan/build_{name}"), |b| {
            b.iter(|| {
                let nlp = GaitNlp::new(spec.clone()).expect("valid spec");
                guess::initial_guess(&nlp).expect("guess")
            })
        });
        let nlp = GaitNlp::new(spec.clone()).expect("valid spec");
        let w0 = guess::initial_guess(&nlp).expect("guess");
        // Gradient, constraints, Jacobian and Lagrangian Hessian once, on both derivative
        // paths (the cache is keyed on the point, so each sample moves it slightly).
        for (path, label) in [
            (DerivativePath::Staged, "derivatives"),
            (DerivativePath::Dense, "derivatives_dense"),
        ] {
            let nlp = GaitNlp::new(spec.clone())
                .expect("valid spec")
                .with_derivatives(path);
            let m = nlp.constraint_bounds().0.len();
            let lambda = vec![0.1; m];
            let mut g = vec![0.0; nlp.n()];
            let mut cv = vec![0.0; m];
            let mut jv = vec![0.0; nlp.jacobian_structure().len()];
            let mut hv = vec![0.0; nlp.hessian_structure().len()];
            let mut w = w0.clone();
            let mut k = 0u32;
            c.bench_function(&format!("plan/{label}_{name}"), |b| {
                b.iter(|| {
                    k = k.wrapping_add(1);
                    w[0] = w0[0] + 1e-9 * f64::from(k % 1000);
                    nlp.gradient(&w, &mut g);
                    nlp.constraints(&w, &mut cv);
                    nlp.jacobian_values(&w, &mut jv);
                    nlp.hessian_values(&w, 1.0, &lambda, &mut hv);
                    hv[0]
                })
            });
        }
        let one = sqp::Settings {
            max_iterations: 1,
            ..planning::default_settings()
        };
        let mut group = c.benchmark_group("plan");
        group.sample_size(10);
        group.bench_function(format!("sqp_iteration_{name}"), |b| {
            b.iter(|| sqp::solve(&nlp, &w0, &one).iterations)
        });
        // Setup (pattern, symbolic analysis, least-squares multipliers) and one step.
        let one_ipm = ipm::Settings {
            max_iter: 1,
            ..planning::ipm_settings(&planning::default_settings())
        };
        group.bench_function(format!("ipm_iteration_{name}"), |b| {
            b.iter(|| ipm::solve(&nlp, &w0, &one_ipm).iterations)
        });
        group.finish();
    }
    // Whole solves from the Sec. 7 guess: today's planner, and the state before issue 23
    // (dense derivatives, one global δI shift with LDLᵀ tests, Clarabel's default iterative
    // refinement) as far as settings reproduce it (the local phase's back-off is new in both).
    let before = sqp::Settings {
        convexification: sqp::Convexification::GlobalShift,
        qp_refinement_tolerance: 1e-13,
        ..planning::default_settings()
    };
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    for n in [20, 40] {
        let spec = GaitSpec::reference(n, Scheme::Trap);
        let today = planning::prepare(&spec).expect("plan");
        let old = GaitNlp::new(spec.clone())
            .expect("valid spec")
            .with_derivatives(DerivativePath::Dense);
        for (label, nlp, settings) in [
            ("solve", &today.nlp, planning::default_settings()),
            ("solve_before", &old, before.clone()),
        ] {
            group.bench_function(format!("{label}_trap_n{n}"), |b| {
                b.iter(|| {
                    let sol = sqp::solve(nlp, &today.initial_guess, &settings);
                    assert_eq!(sol.status, sqp::Status::Converged);
                    sol.objective
                })
            });
        }
        let settings = planning::ipm_settings(&planning::default_settings());
        group.bench_function(format!("solve_ipm_trap_n{n}"), |b| {
            b.iter(|| {
                let sol = ipm::solve(&today.nlp, &today.initial_guess, &settings);
                assert_eq!(sol.status, ipm::Status::Converged);
                sol.objective
            })
        });
    }
    group.finish();
    // The thesis's framework planner: BVP, inverse kinematics and dynamics on 200 intervals.
    let framework = gcipm::FrameworkSpec {
        gait: GaitSpec::reference(40, Scheme::Trap),
        initial_velocity: gcipm::THESIS_INITIAL_VELOCITY,
        pre_impact_velocity: Some(gcipm::THESIS_PRE_IMPACT_VELOCITY),
        intervals: gcipm::DEFAULT_INTERVALS,
    };
    c.bench_function("plan/gcipm_framework_n200", |b| {
        b.iter(|| gcipm::plan(&framework).expect("framework gait").profiles)
    });
}

criterion_group!(plan_benches, benches);
criterion_main!(plan_benches);
