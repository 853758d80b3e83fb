//! Hot paths of boundary-curve continuation: one evaluation of the fold condition (a
//! hyper-dual step map, second derivatives) and of the heel-off onset condition (a dual step
//! map and the heel-force minimum), each at a cycle of the reference gait's walker.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use std::hint::black_box;
use stride::problem::Problem;
use stride::studies::boundary_curve::fold::FoldCondition;
use stride::studies::boundary_curve::heel_off::HeelOffCondition;
use stride::studies::boundary_curve::Condition;
use stride::studies::limit_cycle;

fn benches(c: &mut Criterion) {
    let Problem::FlatFoot(p) = Problem::load(None).expect("embedded problem") else {
        unreachable!("the embedded problem is the flat-foot walker")
    };
    let fixed = limit_cycle::flat_foot(
        &p.spec,
        [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ],
    );
    assert!(fixed.converged, "reference gait: {}", fixed.status);
    let u = fixed.fixed_point.flat_foot_state();
    let (x, y) = (p.spec.actuation.k_ft, p.spec.actuation.ratio);
    let w = DVector::from_row_slice(&[u[0], u[1], u[2], x]);
    let fold = FoldCondition::new(&p.spec, "actuation.k_ft", "actuation.ratio").expect("condition");
    let heel =
        HeelOffCondition::new(&p.spec, "actuation.k_ft", "actuation.ratio").expect("condition");
    let mut g = c.benchmark_group("boundary_curve");
    g.sample_size(10);
    g.bench_function("fold_condition", |b| {
        b.iter(|| fold.residual(black_box(&w), y).expect("step"))
    });
    g.bench_function("heel_off_condition", |b| {
        b.iter(|| heel.residual(black_box(&w), y).expect("step"))
    });
    g.finish();
}

criterion_group!(boundary_curve_benches, benches);
criterion_main!(boundary_curve_benches);
