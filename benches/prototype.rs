//! Hot paths of the kneed-walker engine on the Ch. 4 prototype (`problems/prototype.toml`): one
//! return map on f64, the same with its dual Jacobian, and a Newton–Poincaré solve from the fixed
//! point perturbed by 1e-2 in every state.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use stride::hybrid::{value_and_jacobian, ReturnMap};
use stride::problem::{KneedProblem, Problem};
use stride::studies::kneed::{fixed_point, map};
use stride::studies::limit_cycle::solve;

fn prototype() -> KneedProblem {
    let text = include_str!("../problems/prototype.toml");
    match Problem::from_toml(text, "problems/prototype.toml").expect("shipped problem") {
        Problem::Kneed(p) => *p,
        _ => unreachable!("problems/prototype.toml is a kneed walker"),
    }
}

fn benches(c: &mut Criterion) {
    let p = prototype();
    let w = p.walker();
    let (fp, u) = fixed_point(&p, &w, p.guess_state());
    assert_eq!(
        fp.status,
        stride_solvers::newton::Status::Converged,
        "the prototype's cycle must converge"
    );
    let m = map(&p, &w);
    let mut g = c.benchmark_group("prototype");
    g.bench_function("return_map_f64", |b| {
        b.iter(|| <_ as ReturnMap<4>>::apply(&m, black_box(u)).expect("map"))
    });
    let uv = DVector::from_column_slice(&u);
    g.bench_function("return_map_dual_jacobian", |b| {
        b.iter(|| value_and_jacobian::<_, 4>(&m, black_box(&uv)).expect("map"))
    });
    let guess = u.map(|x| x + 1e-2);
    g.bench_function("newton_solve_perturbed_1e-2", |b| {
        b.iter(|| {
            let fp = solve::<_, 4>(&m, black_box(guess), &p.solver);
            fp.jacobian.expect("converged")
        })
    });
    g.finish();
}

criterion_group!(prototype_benches, benches);
criterion_main!(prototype_benches);
