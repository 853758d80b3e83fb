use nalgebra::DVector;
use stride::hybrid::step_map::FlatFootMap;
use stride::hybrid::value_and_jacobian;
use stride::problem::Problem;
use stride::studies::limit_cycle;
fn main() {
    let Problem::FlatFoot(p) = Problem::load(None).unwrap() else {
        panic!()
    };
    let w = limit_cycle::walker(&p);
    let s = limit_cycle::sim_settings(&p.solver);
    let u = [0.196344, -0.208832, -0.733745];
    let map = FlatFootMap {
        walker: &w,
        settings: &s,
    };
    for _ in 0..100 {
        value_and_jacobian(&map, &DVector::from_column_slice(&u)).unwrap();
    }
}
