use stride::hybrid::simulate::SimSettings;
use stride::hybrid::step_map;
use stride::problem::Problem;
use stride::studies::limit_cycle;
fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let Problem::FlatFoot(mut p) = Problem::load(None).unwrap() else {
        panic!()
    };
    p.actuation.k_h = args[0];
    p.actuation.b_a = args[1];
    let w = limit_cycle::walker(&p);
    let u = [p.guess.theta1, p.guess.theta2, p.guess.dtheta1];
    let (q, qd) = step_map::section_state(&w.geometry, &u).unwrap();
    println!("q {:?}\nqd {:?}", q, qd);
    let s = SimSettings::default();
    match step_map::step(&w, &u, &s, None) {
        Ok(st) => {
            for e in &st.events {
                println!("{:.4} {:?} {} {:?}", e.t, e.event, e.posture, e.impact);
            }
            println!(
                "u_next {:?} T {} W {} d {}",
                st.u_next, st.period, st.work, st.advance
            );
            println!("{:?}", limit_cycle::step_metrics(&w.geometry, &st));
        }
        Err(e) => println!("fail {e}"),
    }
}
