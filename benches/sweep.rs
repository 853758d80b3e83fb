//! Sweep hot path: one 5-point continuation branch of the stiffness-ratio study
//! (r = 1, K_ft = 0.18 … 0.22), seeded from the reference gait.

use criterion::{criterion_group, criterion_main, Criterion};
use std::sync::Mutex;
use stride::problem::Problem;
use stride::studies::sweep::{run_branch, AxisSpec, Grid, PointResult, SweepSpec};

fn benches(c: &mut Criterion) {
    let Problem::FlatFoot(p) =
        Problem::load(Some("problems/stiffness_ratio.toml".as_ref())).expect("study problem")
    else {
        unreachable!("the study is a flat-foot problem")
    };
    let spec = SweepSpec {
        continuation: "actuation.k_ft".into(),
        axes: vec![
            AxisSpec {
                parameter: "actuation.k_ft".into(),
                from: Some(0.18),
                to: Some(0.22),
                step: Some(0.01),
                values: None,
            },
            AxisSpec {
                parameter: "actuation.ratio".into(),
                from: None,
                to: None,
                step: None,
                values: Some(vec![1.0]),
            },
        ],
        min_step_fraction: 0.25,
        compare: None,
        curves: Vec::new(),
    };
    let grid = Grid::new(&spec).expect("valid grid");
    c.bench_function("sweep/branch_5_points", |b| {
        b.iter(|| {
            let out = Mutex::new(Vec::<PointResult>::new());
            run_branch(&p.spec, &grid, 0, &[1.0], &|_| None, &|r| {
                out.lock().expect("lock").push(r)
            });
            let n = out.into_inner().expect("lock").len();
            assert_eq!(n, 5);
        })
    });
}

criterion_group!(sweep_benches, benches);
criterion_main!(sweep_benches);
