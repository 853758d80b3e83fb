//! Quick wall-clock timing of the limit-cycle hot paths (the criterion bench is the reference).
use nalgebra::DVector;
use std::time::Instant;
use stride::hybrid::step_map::{self, FlatFootMap};
use stride::hybrid::value_and_jacobian;
use stride::problem::Problem;
use stride::studies::limit_cycle;
fn main() {
    let Problem::FlatFoot(p) = Problem::load(None).unwrap() else {
        panic!()
    };
    let w = limit_cycle::walker(&p);
    let s = limit_cycle::sim_settings(&p.solver);
    let r = limit_cycle::flat_foot(&p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
    let u = [
        r.fixed_point["theta1"],
        r.fixed_point["theta2"],
        r.fixed_point["dtheta1"],
    ];
    let n = 20;
    let t = Instant::now();
    for _ in 0..n {
        step_map::step(&w, &u, &s, None).unwrap();
    }
    let f = t.elapsed().as_secs_f64() / n as f64;
    let map = FlatFootMap {
        walker: &w,
        settings: &s,
    };
    let t = Instant::now();
    for _ in 0..n {
        value_and_jacobian(&map, &DVector::from_column_slice(&u)).unwrap();
    }
    let d = t.elapsed().as_secs_f64() / n as f64;
    let g = [u[0] + 1e-2, u[1] - 1e-2, u[2] + 1e-2];
    let t = Instant::now();
    for _ in 0..5 {
        limit_cycle::solve(&map, g, &p.solver);
    }
    let nt = t.elapsed().as_secs_f64() / 5.0;
    let fp = limit_cycle::solve(&map, g, &p.solver);
    for h in &fp.history {
        println!(
            "res {:.2e} step {:.2e} damp {}",
            h.residual_norm, h.step_norm, h.damping
        );
    }
    println!(
        "f64 step {:.2} ms, dual step {:.2} ms (ratio {:.2}), newton {:.1} ms",
        f * 1e3,
        d * 1e3,
        d / f,
        nt * 1e3
    );
}
