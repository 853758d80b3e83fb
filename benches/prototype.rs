//! Hot paths of the kneed-walker engine on the Ch. 4 prototype (`problems/prototype.toml`): one
//! return map on f64, the same with its dual Jacobian, and a Newton–Poincaré solve from the fixed
//! point perturbed by 1e-2 in every state; and one evaluation of the constrained dynamics
//! (kinematics, mass matrix, saddle-point solve, contact forces) on f64 and on the 4-direction
//! dual numbers of the Jacobian, the ratio forward-mode differentiation costs on this model.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use num_dual::DualSVec64;
use std::hint::black_box;
use stride::hybrid::kneed::{Phase, SwingKnee, NX};
use stride::hybrid::{value_and_jacobian, ReturnMap};
use stride::problem::{KneedProblem, Problem};
use stride::studies::cycle::Walker;
use stride::studies::kneed::KneedCycle;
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
    let w = KneedCycle::new(&p.spec);
    let (fp, u) = w.fixed_point(&p.spec.guess_state());
    assert_eq!(
        fp.status,
        stride_solvers::newton::Status::Converged,
        "the prototype's cycle must converge"
    );
    let m = w.map();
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
            let fp = solve::<_, 4>(&m, black_box(guess), &p.spec.solver);
            fp.jacobian.expect("converged")
        })
    });
    let y = w.walker.section_state(0, &u).expect("section state");
    let phase = Phase {
        knee: SwingKnee::Free,
        motor: true,
    };
    g.bench_function("dynamics_f64", |b| {
        b.iter(|| w.walker.observe(0, phase, black_box(&y)).expect("dynamics"))
    });
    let wd = w.walker.lift::<DualSVec64<4>>();
    let yd: [DualSVec64<4>; NX] = std::array::from_fn(|i| {
        let d = DualSVec64::<4>::from_re(y[i]);
        if i < 4 {
            d.derivative(i)
        } else {
            d
        }
    });
    g.bench_function("dynamics_dual4", |b| {
        b.iter(|| wd.observe(0, phase, black_box(&yd)).expect("dynamics"))
    });
    g.finish();
}

criterion_group!(prototype_benches, benches);
criterion_main!(prototype_benches);
