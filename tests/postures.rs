//! Every posture of Table 3.1 is reachable by the hybrid simulation.
//!
//! Each scenario is a walker (parameters) and a section state; together they visit all twelve
//! postures within four steps. The scenarios were found by a census of this code over
//! stiffness, hip torque and initial speed; they are walks, not limit cycles (several end in a
//! fall). The thesis gives no walk that visits every posture, so this is a regression test.

use std::collections::BTreeSet;
use stride::hybrid::contact::TABLE_3_1;
use stride::hybrid::step_map::walk;
use stride::problem::{FlatFootProblem, Problem};
use stride::studies::limit_cycle;

fn reference() -> FlatFootProblem {
    match Problem::load(None).unwrap() {
        Problem::FlatFoot(p) => *p,
        _ => panic!("embedded problem must be the flat-foot walker"),
    }
}

// Regression test: guards that no posture of Table 3.1 becomes unreachable (a contact-set
// transition, a posture name or the scuffing rule broken) against scenarios that this code's
// own census found to visit all twelve; a change of the dynamics may legitimately move them.
#[test]
fn regression_all_twelve_postures_of_table_3_1_are_reachable() {
    // (K_h, K_ft, r, τ_hip, θ1, θ̇1 scale)
    let scenarios = [
        (2.0, 0.1, 1.0, 1.5, 0.1942, 1.4),
        (2.0, 1.0, 1.0, 1.5, 0.1942, 1.0),
        (2.0, 0.1, 60.0, 0.3, 0.1942, 1.0),
        (2.0, 0.1, 1.0, 1.5, 0.1942, 1.8),
        (15.9, 1.0, 100.0, 0.0, 0.08, 1.0),
    ];
    let mut seen = BTreeSet::new();
    for (k_h, k_ft, ratio, tau, th1, scale) in scenarios {
        let mut p = reference();
        p.spec.actuation.k_h = k_h;
        p.spec.actuation.k_ft = k_ft;
        p.spec.actuation.ratio = ratio;
        p.spec.actuation.tau_hip = tau;
        let w = limit_cycle::walker(&p.spec);
        let s = limit_cycle::sim_settings(&p.spec.solver);
        let u = [th1, p.spec.guess.theta2, p.spec.guess.dtheta1 * scale];
        for step in walk(&w, &u, 4, &s, None).steps {
            seen.extend(step.postures.into_iter().map(|n| n.0));
        }
    }
    let missing: Vec<&str> = TABLE_3_1
        .iter()
        .copied()
        .filter(|n| !seen.contains(*n))
        .collect();
    assert!(
        missing.is_empty(),
        "not reached: {missing:?}; seen {seen:?}"
    );
}
