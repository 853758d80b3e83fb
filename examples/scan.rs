use stride::problem::Problem;
use stride::studies::limit_cycle::{self, Metrics};
fn main() {
    let Problem::FlatFoot(mut p) = Problem::load(None).unwrap() else {
        panic!()
    };
    for kh in [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0] {
        for ba in [0.003, 0.01, 0.03, 0.1] {
            p.actuation.k_h = kh;
            p.actuation.b_a = ba;
            let r = limit_cycle::flat_foot(&p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
            let m = match &r.metrics {
                Some(Metrics::FlatFoot(m)) => format!(
                    "sl {:.3} T {:.3} Fr {:.3} W {:.4} cot {:.4}",
                    m.step_length, m.step_period, m.froude, m.w_act, m.cot
                ),
                _ => String::new(),
            };
            println!(
                "kh {kh} ba {ba}: {} it {} fp {:?} rho {:.3} {} {:?} {:.3}s",
                r.status.chars().take(60).collect::<String>(),
                r.newton_iterations,
                r.fixed_point
                    .values()
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>(),
                r.spectral_radius,
                m,
                r.postures.len(),
                r.wall_time_s
            );
        }
    }
}
