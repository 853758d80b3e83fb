use stride::hybrid::step_map;
use stride::problem::Problem;
use stride::studies::limit_cycle;
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let Problem::FlatFoot(mut p) = Problem::load(None).unwrap() else {
        panic!()
    };
    let s = limit_cycle::sim_settings(&p.solver);
    let khs = [0.5, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0];
    let bas = [0.001, 0.01, 0.04];
    if a.len() > 0 {
        p.actuation.tau_hip = a[0];
    }
    let scale = if a.len() > 1 { a[1] } else { 1.0 };
    for kh in khs {
        for ba in bas {
            p.actuation.k_h = kh;
            p.actuation.b_a = ba;
            let w = limit_cycle::walker(&p);
            let mut u = [p.guess.theta1, p.guess.theta2, p.guess.dtheta1 * scale];
            let mut last = String::new();
            let mut n = 0;
            for k in 0..30 {
                match step_map::step(&w, &u, &s, None) {
                    Ok(st) => {
                        let m = limit_cycle::step_metrics(&w.geometry, &st);
                        last = format!(
                            "u {:.4} {:.4} {:.4} sl {:.3} T {:.3}s W {:.3} {}",
                            st.u_next[0],
                            st.u_next[1],
                            st.u_next[2],
                            m.step_length,
                            st.period,
                            m.w_act,
                            st.postures
                                .iter()
                                .map(|p| p.0.as_str())
                                .collect::<Vec<_>>()
                                .join(",")
                        );
                        u = st.u_next;
                        n = k + 1;
                    }
                    Err(e) => {
                        last = format!(
                            "{last} | fail {}",
                            e.to_string().chars().take(60).collect::<String>()
                        );
                        break;
                    }
                }
            }
            println!("kh {kh} ba {ba}: steps {n} {last}");
        }
    }
}
