//! Optimisation hot paths: the warm limit cycle of a design near a solved one, the exact
//! sensitivities of cost of transport and Froude number (dual step map + IFT), the exact
//! spectral-radius gradient (hyper-dual step map), one gradient evaluation (all three), and a
//! whole one-parameter SQP optimisation with an active radius constraint.

use criterion::{criterion_group, criterion_main, Criterion};
use stride::problem::Problem;
use stride::studies::limit_cycle;
use stride::studies::optimise::{optimise, Objective, OptimiseSpec, Variable};
use stride::studies::sensitivity::Sensitivity;

fn benches(c: &mut Criterion) {
    let Problem::FlatFoot(p) = Problem::load(None).expect("embedded problem") else {
        unreachable!("the embedded problem is the flat-foot walker")
    };
    let r = limit_cycle::flat_foot(
        &p.spec,
        [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ],
    );
    let u = r.fixed_point.flat_foot_state();
    let names: Vec<String> = ["actuation.k_ft", "actuation.ratio", "actuation.k_h"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut q = (*p).clone();
    q.spec.actuation.k_h += 0.05;
    c.bench_function("optimise/gradient_evaluation", |b| {
        b.iter(|| {
            let r = limit_cycle::flat_foot(&q.spec, u);
            assert!(r.converged);
            let v = r.fixed_point.flat_foot_state();
            let s = Sensitivity::at(&q.spec, &v, &names).expect("sensitivities");
            s.radius(&q.spec, &v).expect("radius gradient")
        })
    });
    c.bench_function("optimise/sensitivities_only", |b| {
        b.iter(|| Sensitivity::at(&p.spec, &u, &names).expect("sensitivities"))
    });
    let s = Sensitivity::at(&p.spec, &u, &names).expect("sensitivities");
    c.bench_function("optimise/radius_gradient", |b| {
        b.iter(|| s.radius(&p.spec, &u).expect("radius gradient"))
    });
    c.bench_function("optimise/warm_limit_cycle", |b| {
        b.iter(|| {
            let r = limit_cycle::flat_foot(&q.spec, u);
            assert!(r.converged);
            r.spectral_radius
        })
    });
    let mut one = (*p).clone();
    one.spec.actuation.k_ft = 0.1;
    let spec = OptimiseSpec {
        variables: vec![Variable {
            parameter: "actuation.k_h".into(),
            lower: 14.0,
            upper: 16.5,
        }],
        max_spectral_radius: 0.75,
        grid_points: 3,
        starts: 1,
        ..OptimiseSpec::default()
    };
    let mut group = c.benchmark_group("optimise");
    group.sample_size(10);
    group.bench_function("sqp_one_parameter", |b| {
        b.iter(|| {
            optimise(&one.spec, &spec, Objective::Cot, &|_| {})
                .expect("optimum")
                .best
                .objective
        })
    });
    group.finish();
}

criterion_group!(optimise_benches, benches);
criterion_main!(optimise_benches);
