//! The toe rebound after foot strike and the second foot slap, at the cell r = 10,
//! K_ft = 0.23 of the Table 3.3/3.4 study (`results/stiffness_ratio/cell_r10_kft023.md`).
//!
//! Right after the plastic foot strike that ends a step there (`DIP:L1HO:L2FS`), the new
//! stance foot is flat and at rest but its toe force is tensile, so the toe is released at
//! zero velocity (`DSP:L1HO:L2TD`): the foot rocks back onto its heel, and 6.8 ms later the
//! toe lands again, a second plastic foot strike of the same foot (`DIP:L1FS:L2HO`). The
//! touchdown guard of a point released on the ground started at (numerical) zero and so was
//! disarmed by the integrator until the point had risen 1e-14 m at the end of an integration
//! step; when the whole rebound fell within the first step, the toe's return was never seen,
//! the foot rotated on through the ground and the step ended in running after `SSP:L1TD:L2S`.
//! Separately, a two-sided hip-power-zero guard could re-fire at the same instant forever.
//!
//! With the old `simulate.rs` all five tests failed. Newton from the K_ft = 0.22 cycle stopped
//! on "running at t = 0.6365 s … after SSP:L1TD:L2S", which the four tests that need the cycle
//! hit first, and the step from the Newton trial state ran (t = 0.6367 s). The 30-step walk on
//! its own ended in step 9 ("no foot-strike within 0.44 s / 200 events": the hip-power guard
//! chattering at one instant).

use stride::hybrid::contact::{ContactPoint, ContactSet};
use stride::hybrid::dynamics::{evaluate, impact_candidates, point_index};
use stride::hybrid::simulate::{
    initial_mode, run_step, HybridState, Mode, SimSettings, Walker, NX,
};
use stride::hybrid::step_map::{section_contacts, section_state, step};
use stride::hybrid::EventKind;
use stride::models::flat_foot::{Leg, NQ, THETA};
use stride::problem::{FlatFootProblem, Problem};
use stride::solvers::ode::Segment;
use stride::studies::limit_cycle;

/// `problems/stiffness_ratio.toml` at r = 10 and `k_ft`.
fn cell(k_ft: f64) -> FlatFootProblem {
    let Problem::FlatFoot(p) =
        Problem::load(Some(std::path::Path::new("problems/stiffness_ratio.toml"))).unwrap()
    else {
        panic!("the study is a flat-foot problem")
    };
    let mut p = *p;
    p.spec.actuation.k_ft = k_ft;
    p.spec.actuation.ratio = 10.0;
    p.sweep = None;
    p
}

/// The K_ft = 0.22, r = 10 cycle (`results/stiffness_ratio/points.csv`).
const U022: [f64; 3] = [0.2216913621, -0.2285046842, -1.0322461036];

/// Newton's first iterate from [`U022`] at K_ft = 0.23: the whole toe rebound falls within the
/// first integration step of the step from it.
const TRIAL: [f64; 3] = [0.2213114681447012, -0.2283940907177018, -1.028397612829415];

fn cycle_023() -> (Walker<f64>, SimSettings, [f64; 3]) {
    let p = cell(0.23);
    let rep = limit_cycle::flat_foot(&p.spec, U022);
    assert!(rep.converged, "{}", rep.status);
    let u = std::array::from_fn(|i| rep.fixed_point.values()[i]);
    (
        limit_cycle::walker(&p.spec),
        limit_cycle::sim_settings(&p.spec.solver),
        u,
    )
}

#[test]
fn the_cell_has_a_stable_period_one_cycle_with_a_second_foot_slap() {
    let p = cell(0.23);
    let rep = limit_cycle::flat_foot(&p.spec, U022);
    assert!(rep.converged, "{}", rep.status);
    assert!(
        rep.newton_iterations <= 6,
        "{} iterations",
        rep.newton_iterations
    );
    assert!(rep.spectral_radius < 0.6, "ρ = {}", rep.spectral_radius);
    assert_eq!(
        rep.postures.join(" → "),
        "DSP:L1TD:L2HO → DIP:L1FS:L2HO → DSP:L1F:L2HO → SSP:L1F:L2S → DIP:L1HO:L2HS → \
         DSP:L1HO:L2TD → DIP:L1HO:L2FS → DSP:L1HO:L2TD"
    );
    let u = rep.fixed_point.values();
    for (a, b) in u.iter().zip([0.221311, -0.228394, -1.028399]) {
        assert!((a - b).abs() < 2e-6, "{u:?}");
    }
}

#[test]
fn a_toe_rebound_inside_the_first_integration_step_still_lands() {
    let p = cell(0.23);
    let w = limit_cycle::walker(&p.spec);
    let s = limit_cycle::sim_settings(&p.spec.solver);
    let st = step(&w, &TRIAL, &s, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(st.postures[0].0, "DSP:L1TD:L2HO");
    assert_eq!(st.postures[1].0, "DIP:L1FS:L2HO");
    let slap = &st.events[0];
    assert_eq!(slap.event, EventKind::Touchdown("toe1"));
    assert!(
        (slap.t - 0.0068).abs() < 2e-4,
        "second slap at {} s",
        slap.t
    );
    // The step's residual is small: TRIAL is one Newton step from the cycle.
    for (next, start) in st.u_next.iter().zip(TRIAL) {
        assert!((next - start).abs() < 1e-5, "{:?}", st.u_next);
    }
}

/// Independent states `(θ_landing, θ_other, θ̇_landing)` right after each foot strike that
/// ends a step, walking `steps` steps from `u` in physical leg numbers.
fn walk_sections(w: &Walker<f64>, s: &SimSettings, u: &[f64; 3], steps: usize) -> Vec<[f64; 3]> {
    let (q, qd) = section_state(&w.geometry, u).unwrap();
    let mut x = [0.0; NX];
    x[..NQ].copy_from_slice(&q);
    x[NQ..2 * NQ].copy_from_slice(&qd);
    let mut state = HybridState {
        t: 0.0,
        x,
        mode: initial_mode(&w.geometry, section_contacts(), &q, &qd),
    };
    let mut stance = Leg::One;
    let mut out = Vec::new();
    for k in 0..steps {
        let run = run_step(w, state, stance, s, None)
            .unwrap_or_else(|e| panic!("step {} failed: {e}", k + 1));
        state = run.end;
        let (land, other) = (stance.other().index(), stance.index());
        out.push([
            state.x[THETA + land],
            state.x[THETA + other],
            state.x[NQ + THETA + land],
        ]);
        stance = stance.other();
    }
    out
}

#[test]
fn passive_walking_from_the_022_cycle_settles_on_the_cycle() {
    let (w, s, u_star) = cycle_023();
    let sections = walk_sections(&w, &s, &U022, 30);
    let dist = |u: &[f64; 3]| (0..3).map(|i| (u[i] - u_star[i]).abs()).fold(0.0, f64::max);
    assert!(dist(&sections[0]) > 1e-4, "the walk starts off the cycle");
    let last = dist(&sections[29]);
    assert!(
        last < 1e-7,
        "after 30 steps still {last:.2e} from the cycle"
    );
}

#[test]
fn the_cycle_is_a_fixed_point_on_the_section_after_the_second_slap() {
    // The other implementation's section: right after the second foot slap, foot 1 flat and
    // at rest, toe 2 on the ground, so it has stride's section form. One step from there
    // ends at the next (first) foot strike, and the following step's second slap returns to
    // the same state with the legs relabelled.
    let (w, s, u_star) = cycle_023();
    let u_b = after_second_slap(&w, &s, &u_star);
    let first = step(&w, &u_b, &s, None).unwrap_or_else(|e| panic!("{e}"));
    let back = after_second_slap(&w, &s, &first.u_next);
    for i in 0..3 {
        assert!((back[i] - u_b[i]).abs() < 1e-8, "{back:?} vs {u_b:?}");
        assert!((first.u_next[i] - u_star[i]).abs() < 1e-8);
    }
}

/// Independent states right after the second foot slap (`DIP:L1FS:L2HO`) of the step from
/// `u`: the first instant of `DSP:L1F:L2HO` after the step's start.
fn after_second_slap(w: &Walker<f64>, s: &SimSettings, u: &[f64; 3]) -> [f64; 3] {
    let mut found: Option<[f64; NX]> = None;
    let mut left_section = false;
    let mut obs = |seg: &Segment<f64, NX>, m: &Mode| {
        if m.contacts == section_contacts() {
            if left_section && found.is_none() {
                found = Some(seg.eval(seg.t0()));
            }
        } else {
            left_section = true;
        }
    };
    step(w, u, s, Some(&mut obs)).unwrap_or_else(|e| panic!("{e}"));
    let y = found.expect("the step has a second foot slap");
    [y[THETA], y[THETA + 1], y[NQ + THETA]]
}

/// Normal acceleration \[m/s²\] of `p` in an evaluation.
fn normal_acceleration(ev: &stride::hybrid::dynamics::Evaluation<f64>, p: ContactPoint) -> f64 {
    let k = point_index(p);
    ev.points.jdot_qdot[k][1]
        + (0..NQ)
            .map(|i| ev.points.jac[k][1][i] * ev.qddot[i])
            .sum::<f64>()
}

/// The postures among the subsets of `candidates` with compressive forces and released points
/// accelerating away from the ground.
fn consistent_postures(
    w: &Walker<f64>,
    q: &[f64; NQ],
    qd: &[f64; NQ],
    candidates: ContactSet,
    mode: &Mode,
) -> Vec<ContactSet> {
    candidates
        .subsets_containing(ContactSet::default())
        .into_iter()
        .filter(|&set| {
            let ev = evaluate(&w.geometry, &w.actuation, q, qd, set, mode.branches).unwrap();
            candidates.points().all(|p| {
                if set.contains(p) {
                    ev.normal[p.index()] >= 0.0
                } else {
                    normal_acceleration(&ev, p) >= 0.0
                }
            })
        })
        .collect()
}

#[test]
fn every_impact_and_release_of_the_cycle_has_exactly_one_consistent_contact_set() {
    let (w, s, u) = cycle_023();
    let mut segs: Vec<(f64, [f64; NX], Mode)> = Vec::new();
    let mut obs = |seg: &Segment<f64, NX>, m: &Mode| segs.push((seg.t1(), seg.eval(seg.t1()), *m));
    let st = step(&w, &u, &s, Some(&mut obs)).unwrap();
    let mut strikes = Vec::new();
    for e in &st.events {
        let EventKind::Touchdown(name) = e.event else {
            continue;
        };
        let (_, y, mode) = segs.iter().find(|x| (x.0 - e.t).abs() < 1e-12).unwrap();
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let striker = ContactPoint::all()
            .into_iter()
            .find(|p| p.name() == name)
            .unwrap();
        let candidates =
            impact_candidates(&w.geometry, &q, &qd, mode.contacts, Some(striker)).unwrap();
        let ok: Vec<_> = candidates.iter().filter(|c| c.consistent).collect();
        assert_eq!(
            ok.len(),
            1,
            "impact at {} s: {} consistent sets",
            e.t,
            ok.len()
        );
        let imp = ok[0];
        assert_eq!(
            Some(imp.contacts.impact_name(striker.leg(), Leg::One)),
            e.impact
        );
        assert!(imp.energy_loss >= 0.0);
        // The posture after the impact: the unique consistent subset at the post-impact state.
        let after = consistent_postures(&w, &q, &imp.qdot, imp.contacts, mode);
        assert_eq!(after.len(), 1, "after the impact at {} s: {after:?}", e.t);
        assert_eq!(Some(after[0].posture_name(Leg::One)), e.posture);
        strikes.push((
            e.impact.clone().unwrap().0,
            e.posture.clone().unwrap().0,
            imp.energy_loss,
        ));
    }
    let names: Vec<_> = strikes
        .iter()
        .map(|s| (s.0.as_str(), s.1.as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("DIP:L1FS:L2HO", "DSP:L1F:L2HO"),
            ("DIP:L1HO:L2HS", "DSP:L1HO:L2TD"),
            ("DIP:L1HO:L2FS", "DSP:L1HO:L2TD"),
        ]
    );
    // The second slap is a real, if tiny, plastic impact; the first one is not small.
    assert!(
        strikes[0].2 > 1e-8 && strikes[0].2 < 1e-5,
        "{}",
        strikes[0].2
    );
    assert!(strikes[2].2 > 0.1, "{}", strikes[2].2);
    // At the section (right after the first slap, reconstructed) the toe of the new stance
    // foot pulls in the flat posture and is released: DSP:L1TD:L2HO is the only consistent set.
    let (q, qd) = section_state(&w.geometry, &u).unwrap();
    let mode = initial_mode(&w.geometry, section_contacts(), &q, &qd);
    let at_section = consistent_postures(&w, &q, &qd, section_contacts(), &mode);
    assert_eq!(at_section.len(), 1);
    assert_eq!(at_section[0].posture_name(Leg::One).0, "DSP:L1TD:L2HO");
}

/// Prints the tables of `results/stiffness_ratio/cell_r10_kft023.md` (K_ft from `KFT`, default
/// 0.23): `cargo test --release --test second_foot_slap -- --ignored --nocapture`.
#[test]
#[ignore]
fn print_report_tables() {
    use stride::mechanics::Kinematics;
    let k: f64 = std::env::var("KFT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.23);
    let p = cell(k);
    let w = limit_cycle::walker(&p.spec);
    let s = limit_cycle::sim_settings(&p.spec.solver);
    let rep = limit_cycle::flat_foot(&p.spec, U022);
    let u: [f64; 3] = std::array::from_fn(|i| rep.fixed_point.values()[i]);
    println!(
        "K_ft = {k}: {} ({} iterations), u* = {u:?}, multipliers {:?}, postures {}",
        rep.status,
        rep.newton_iterations,
        rep.floquet_multipliers,
        rep.postures.join(" → ")
    );
    let mut segs: Vec<(f64, [f64; NX], Mode)> = Vec::new();
    let mut obs = |seg: &Segment<f64, NX>, m: &Mode| segs.push((seg.t1(), seg.eval(seg.t1()), *m));
    let st = step(&w, &u, &s, Some(&mut obs)).unwrap();
    // The rebound: toe 1's height while it is off the ground before the second slap.
    let mut peak = 0.0f64;
    let mut obs2 = |seg: &Segment<f64, NX>, m: &Mode| {
        if m.contacts.posture_name(Leg::One).0 == "DSP:L1TD:L2HO" && seg.t0() < 0.05 {
            for j in 0..=200 {
                let t = seg.t0() + (seg.t1() - seg.t0()) * j as f64 / 200.0;
                let y = seg.eval(t);
                let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
                let h = w.geometry.points(&q)[point_index(ContactPoint::toe(Leg::One))][1];
                peak = peak.max(h);
            }
        }
    };
    step(&w, &u, &s, Some(&mut obs2)).unwrap();
    println!(
        "toe rebound: duration {:.6} s, peak height {peak:.3e} m",
        st.events[0].t
    );
    let ke = |y: &[f64; NX]| {
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let v: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let pts = stride::mechanics::point_states(&w.geometry, &q, &v);
        let m = w.geometry.masses();
        (0..9)
            .map(|k| 0.5 * m[k] * (pts.vel[k][0].powi(2) + pts.vel[k][1].powi(2)))
            .sum::<f64>()
    };
    for e in &st.events {
        let EventKind::Touchdown(name) = e.event else {
            continue;
        };
        let (_, y, mode) = segs.iter().find(|x| (x.0 - e.t).abs() < 1e-12).unwrap();
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let striker = ContactPoint::all()
            .into_iter()
            .find(|p| p.name() == name)
            .unwrap();
        let ev = evaluate(
            &w.geometry,
            &w.actuation,
            &q,
            &qd,
            mode.contacts,
            mode.branches,
        )
        .unwrap();
        let vn: Vec<String> = ContactPoint::all()
            .iter()
            .map(|&p| {
                let v: f64 = (0..NQ)
                    .map(|i| ev.points.jac[point_index(p)][1][i] * qd[i])
                    .sum();
                format!("{} {v:+.4e}", p.name())
            })
            .collect();
        println!(
            "\n### t = {:.6} s: {name} lands in {}; KE before {:.6} J; normal velocities before: {}",
            e.t,
            mode.contacts.posture_name(Leg::One),
            ke(y),
            vn.join(", ")
        );
        println!("| post-impact set | impact | P heel1 | P toe1 | P heel2 | P toe2 | tangential P | released: normal velocity after [m/s] | KE lost [J] | consistent |");
        println!("|---|---|---|---|---|---|---|---|---|---|");
        let cand = mode.contacts.with(striker);
        for c in impact_candidates(&w.geometry, &q, &qd, mode.contacts, Some(striker)).unwrap() {
            let cellp = |p: ContactPoint| {
                if c.contacts.contains(p) {
                    format!("{:+.4e}", c.normal_impulse[p.index()])
                } else {
                    "–".into()
                }
            };
            let tang: Vec<String> = (0..4)
                .filter(|&i| c.tangential_impulse[i] != 0.0)
                .map(|i| format!("{:+.4e}", c.tangential_impulse[i]))
                .collect();
            let rel: Vec<String> = cand
                .points()
                .filter(|p| !c.contacts.contains(*p))
                .map(|p| format!("{} {:+.4e}", p.name(), c.normal_velocity[p.index()]))
                .collect();
            let [h1, t1, h2, t2] = ContactPoint::all();
            println!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:.4e} | {} |",
                c.contacts.posture_name(Leg::One),
                c.contacts.impact_name(striker.leg(), Leg::One),
                cellp(h1),
                cellp(t1),
                cellp(h2),
                cellp(t2),
                tang.join(", "),
                rel.join(", "),
                c.energy_loss,
                if c.consistent { "yes" } else { "no" }
            );
            if c.consistent {
                println!("\nright after it (forces N [N] on held points, normal accelerations a [m/s²] on released ones):");
                println!("| posture | heel1 | toe1 | heel2 | toe2 | consistent |\n|---|---|---|---|---|---|");
                force_rows(&w, &q, &c.qdot, c.contacts, mode);
                println!();
            }
        }
        println!("stride: {:?} → {}", e.impact, e.posture.as_ref().unwrap());
    }
}

fn force_rows(w: &Walker<f64>, q: &[f64; NQ], qd: &[f64; NQ], c: ContactSet, mode: &Mode) {
    for set in c.subsets_containing(ContactSet::default()) {
        let ev = evaluate(&w.geometry, &w.actuation, q, qd, set, mode.branches).unwrap();
        let mut ok = true;
        let mut line = format!("| {} |", set.posture_name(Leg::One).0);
        for p in ContactPoint::all() {
            if !c.contains(p) {
                line += " |";
            } else if set.contains(p) {
                ok &= ev.normal[p.index()] >= 0.0;
                line += &format!(" N = {:+.4} |", ev.normal[p.index()]);
            } else {
                let a = normal_acceleration(&ev, p);
                ok &= a >= 0.0;
                line += &format!(" a = {a:+.4} |");
            }
        }
        println!("{line} {} |", if ok { "yes" } else { "no" });
    }
}
