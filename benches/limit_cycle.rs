//! Hot paths of the limit-cycle engine: one step map on f64, one step map with its dual
//! Jacobian (one pass on `FlatDual<3>`), and a full Newton–Poincaré solve from a guess perturbed
//! by 1e-2; and, as measured alternatives to that pass, one pass on num-dual's `DualSVec64<3>`
//! (derivative in an `Option<SVector>`), three passes on the first-order `Dual64` and one on a
//! single-direction `DualSVec64<1>`. Last, the whole limit-cycle study of the reference gait
//! (the call the Python package's overhead is measured against).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use num_dual::{Dual64, DualSVec64};
use std::hint::black_box;
use stride::hybrid::step_map::{self, FlatFootMap};
use stride::hybrid::{value_and_jacobian, ReturnMap};
use stride::problem::Problem;
use stride::studies::limit_cycle;

fn reference() -> stride::problem::FlatFootProblem {
    match Problem::load(None).expect("embedded problem") {
        Problem::FlatFoot(p) => *p,
        Problem::Simplest(_) | Problem::Kneed(_) => {
            unreachable!("the embedded problem is the flat-foot walker")
        }
    }
}

fn benches(c: &mut Criterion) {
    let p = reference();
    let w = limit_cycle::walker(&p.spec);
    let settings = limit_cycle::sim_settings(&p.spec.solver);
    let fixed = limit_cycle::flat_foot(
        &p.spec,
        [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ],
    );
    assert!(
        fixed.converged,
        "reference gait must converge: {}",
        fixed.status
    );
    let u = fixed.fixed_point.flat_foot_state();
    let mut g = c.benchmark_group("limit_cycle");
    g.bench_function("step_map_f64", |b| {
        b.iter(|| step_map::step(&w, black_box(&u), &settings, None).expect("step"))
    });
    let map = FlatFootMap {
        walker: &w,
        settings: &settings,
    };
    let uv = DVector::from_column_slice(&u);
    g.bench_function("step_map_dual_jacobian", |b| {
        b.iter(|| value_and_jacobian(&map, black_box(&uv)).expect("step"))
    });
    g.bench_function("step_map_jacobian_dualsvec64_3", |b| {
        b.iter(|| {
            let seeded: [DualSVec64<3>; 3] =
                std::array::from_fn(|j| DualSVec64::<3>::from_re(u[j]).derivative(j));
            map.apply(black_box(seeded)).expect("step")
        })
    });
    g.bench_function("step_map_jacobian_three_dual64_passes", |b| {
        b.iter(|| {
            (0..3)
                .map(|i| {
                    let seeded: [Dual64; 3] =
                        std::array::from_fn(|j| Dual64::new(u[j], f64::from(i == j)));
                    map.apply(black_box(seeded)).expect("step")
                })
                .count()
        })
    });
    g.bench_function("step_map_one_direction_dualsvec64_1", |b| {
        b.iter(|| {
            let seeded: [DualSVec64<1>; 3] =
                std::array::from_fn(|j| DualSVec64::<1>::from_re(u[j]).derivative(0));
            map.apply(black_box(seeded)).expect("step")
        })
    });
    let guess = [u[0] + 1e-2, u[1] - 1e-2, u[2] + 1e-2];
    g.bench_function("newton_solve_perturbed_1e-2", |b| {
        b.iter(|| {
            let fp = limit_cycle::solve(&map, black_box(guess), &p.spec.solver);
            let h = fp.jacobian.expect("converged");
            stride_solvers::newton::floquet_multipliers(&h)
        })
    });
    // The whole `stride limit-cycle` study of the embedded reference gait, as the Python
    // package's `FlatFootWalker.reference().limit_cycle()` calls it (its overhead is measured
    // against this; results/bench/python.md).
    let problem = Problem::load(None).expect("embedded problem");
    g.bench_function("reference_limit_cycle_report", |b| {
        b.iter(|| black_box(&problem).limit_cycle())
    });
    g.finish();
}

criterion_group!(limit_cycle_benches, benches);
criterion_main!(limit_cycle_benches);
