//! Hot paths of the prototype on flat feet (`problems/prototype_flat_foot.toml`): one stride
//! map on f64, the same with its 6-direction dual Jacobian, and a Newton–Poincaré solve from
//! the fixed point perturbed by 1e-3 in every state.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use stride::hybrid::{value_and_jacobian, ReturnMap};
use stride::problem::{KneedProblem, Problem};
use stride::studies::cycle::Walker;
use stride::studies::kneed_flat_foot::FlatKneedCycle;
use stride::studies::limit_cycle::solve;

fn problem() -> KneedProblem {
    let text = include_str!("../problems/prototype_flat_foot.toml");
    match Problem::from_toml(text, "problems/prototype_flat_foot.toml").expect("shipped problem") {
        Problem::Kneed(p) => *p,
        _ => unreachable!("problems/prototype_flat_foot.toml is a kneed walker"),
    }
}

fn benches(c: &mut Criterion) {
    let p = problem();
    let w = FlatKneedCycle::new(&p.spec).expect("on flat feet");
    let (fp, u) = w.fixed_point(&p.spec.flat_guess());
    assert_eq!(
        fp.status,
        stride_solvers::newton::Status::Converged,
        "the cycle must converge"
    );
    let m = w.map();
    let x = m.project(&u);
    let u6: [f64; 6] = std::array::from_fn(|i| x[i]);
    let mut g = c.benchmark_group("prototype_flat_foot");
    g.sample_size(20);
    g.bench_function("stride_map_f64", |b| {
        b.iter(|| <_ as ReturnMap<6>>::apply(&m, black_box(u6)).expect("map"))
    });
    let uv = DVector::from_column_slice(&u6);
    g.bench_function("stride_map_dual_jacobian", |b| {
        b.iter(|| value_and_jacobian::<_, 6>(&m, black_box(&uv)).expect("map"))
    });
    let guess = u6.map(|v| v + 1e-3);
    g.bench_function("newton_solve_perturbed_1e-3", |b| {
        b.iter(|| {
            let fp = solve::<_, 6>(&m, black_box(guess), &p.spec.solver);
            fp.jacobian.expect("converged")
        })
    });
    g.finish();
}

criterion_group!(flat_foot_benches, benches);
criterion_main!(flat_foot_benches);
