//! Forward-iterates the step map at given (r, K_ft) from a section state, printing each step.
use stride::hybrid::step_map;
use stride::problem::Problem;
use stride::studies::limit_cycle;
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let Problem::FlatFoot(p) = Problem::load(None).unwrap() else {
        panic!()
    };
    let mut p = *p;
    p.actuation.ratio = a[0];
    p.actuation.k_ft = a[1];
    let w = limit_cycle::walker(&p);
    let s = limit_cycle::sim_settings(&p.solver);
    let mut u = [a[2], a[3], a[4]];
    for k in 0..(a[5] as usize) {
        match step_map::step(&w, &u, &s, None) {
            Ok(st) => {
                println!(
                    "{k}: u {:.6} {:.6} {:.6} post {}",
                    st.u_next[0],
                    st.u_next[1],
                    st.u_next[2],
                    st.postures
                        .iter()
                        .map(|p| p.0.as_str())
                        .collect::<Vec<_>>()
                        .join(">")
                );
                u = st.u_next;
            }
            Err(e) => {
                println!("{k}: fail {e}");
                break;
            }
        }
    }
}
