use stride::problem::Problem;
use stride::studies::limit_cycle::{self, Metrics};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let Problem::FlatFoot(mut p) = Problem::load(None).unwrap() else {
        panic!()
    };
    p.actuation.k_h = a[0];
    p.actuation.b_a = a[1];
    let r = limit_cycle::flat_foot(&p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
    let m = match &r.metrics {
        Some(Metrics::FlatFoot(m)) => format!(
            "sl {:.4} T {:.4} Fr {:.4} W {:.4} cot {:.4}",
            m.step_length, m.step_period, m.froude, m.w_act, m.cot
        ),
        _ => String::new(),
    };
    println!(
        "{} it {} res {:e} fp {:?} mult {:?} rho {:.4} {} {:?} {:.4}s",
        r.status,
        r.newton_iterations,
        r.residual,
        r.fixed_point,
        r.floquet_multipliers,
        r.spectral_radius,
        m,
        r.postures,
        r.wall_time_s
    );
    println!("{:?}", r.history);
}
