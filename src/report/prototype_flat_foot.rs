//! `results/prototype/flat_foot/`: the prototype on the Ch. 3 compliant-ankle flat feet
//! (future work item 5) beside the round-foot twin and the measured robot, with its postures
//! and the ground forces under heel and toe over a stride.

use super::figures::{
    line_plot, stick_poses, Provenance, Series, SeriesStyle, StickLeg, StickPose,
};
use super::prototype::{in_a_row, scan_table, ScanPoint, Solved};
use super::ReportError;
use crate::hybrid::kneed_flat_foot::{FlatKneedWalker, Mode, Section, SectionKind, NX};
use crate::hybrid::EventKind;
use crate::mechanics::Kinematics;
use crate::models::kneed::{leg_points, shank, slope_to_world, thigh, N_H, T_H};
use crate::models::kneed_flat_foot::{Point, NQ};
use crate::problem::KneedProblem;
use crate::studies::cycle::Walker;
use crate::studies::kneed::ode_settings;
use crate::studies::kneed_flat_foot::{FlatKneedCycle, FlatKneedMetrics};
use crate::studies::limit_cycle::{floquet, format_multipliers};
use crate::studies::thesis_ch4;
use std::fmt::Write;
use std::path::Path;
use stride_solvers::newton::Status;
use stride_solvers::ode;

/// `problems/prototype_flat_foot.toml`.
pub const PROTOTYPE_FLAT_FOOT: &str = include_str!("../../problems/prototype_flat_foot.toml");

/// The solved cycle on flat feet.
pub struct SolvedFlat {
    /// The problem.
    pub problem: KneedProblem,
    /// Its walker.
    pub walker: FlatKneedWalker<f64>,
    /// Section kind.
    pub kind: SectionKind,
    /// Full section state of the fixed point.
    pub u: Section<f64>,
    /// Floquet multipliers `[re, im]`.
    pub multipliers: Vec<[f64; 2]>,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// Metrics.
    pub metrics: FlatKneedMetrics,
}

/// Solves the limit cycle of a problem on flat feet.
pub fn solve(name: &'static str, problem: KneedProblem) -> Result<SolvedFlat, ReportError> {
    let cycle = FlatKneedCycle::new(&problem.spec)
        .ok_or_else(|| ReportError::NoCycle(name, "not a walker on flat feet".into()))?;
    let (fp, u) = cycle.fixed_point(&problem.spec.flat_guess());
    if fp.status != Status::Converged {
        return Err(ReportError::NoCycle(name, fp.status.to_string()));
    }
    let (multipliers, spectral_radius) = floquet(&fp);
    let (metrics, _) = cycle
        .metrics(&u)
        .map_err(|e| ReportError::NoCycle(name, e.to_string()))?;
    let FlatKneedCycle { walker, kind, .. } = cycle;
    Ok(SolvedFlat {
        problem,
        walker,
        kind,
        u,
        multipliers,
        spectral_radius,
        metrics,
    })
}

/// The round-foot twin with the flat-foot variant's set point and motor delay, so that the two
/// differ only in the feet (and the shank mass that moved into them).
pub fn same_actuation(twin: &KneedProblem, flat: &KneedProblem) -> KneedProblem {
    let mut p = twin.clone();
    if let (Some(h), Some(f)) = (p.spec.hip.as_mut(), flat.spec.hip.as_ref()) {
        h.amplitude = f.amplitude;
        h.motor_delay = f.motor_delay;
        p.spec.guess.psi = Some(-f.amplitude);
    }
    p
}

/// The comparison of the flat-foot variant with the round-foot twin (as in its file and with
/// the variant's actuation, see [`same_actuation`]) and the measured robot.
pub fn comparison_markdown(flat: &SolvedFlat, twin: &Solved, same: &Solved) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Variant: `problems/prototype_flat_foot.toml` (its header lists the choices and what differs from the twin). Stride map of two steps; Floquet multipliers {} (spectral radius {:.4}, {}).\n", format_multipliers(&flat.multipliers), flat.spectral_radius, if flat.spectral_radius < 1.0 { "stable" } else { "unstable" });
    gait_table(&mut s, flat, twin, same);
    energy_table(&mut s, flat, twin, same);
    gait_steps(&mut s, flat);
    ankle_ratio_scan(&mut s, flat);
    s
}

/// A per-step quantity of the round-foot walker and the same of the flat-foot walker.
type Of<'a> = (
    &'a dyn Fn(&crate::studies::kneed::StepMetrics) -> f64,
    &'a dyn Fn(&crate::studies::kneed_flat_foot::FlatStepMetrics) -> f64,
);

/// The gait of the robot, the twin, the round feet at the variant's actuation and the variant.
fn gait_table(s: &mut String, flat: &SolvedFlat, twin: &Solved, same: &Solved) {
    let (f, t, r) = (&flat.metrics, &twin.metrics, &same.metrics);
    let measured = thesis_ch4::Measured::default();
    let (mp, ml) = (measured.period_s.mid(), measured.length_m.mid());
    let hip = |p: &KneedProblem| {
        p.spec
            .hip
            .as_ref()
            .map_or((0.0, 0.0), |h| (h.amplitude, h.motor_delay))
    };
    let ((ta, td), (fa, fd)) = (hip(&twin.problem), hip(&flat.problem));
    let _ = writeln!(
        s,
        "| quantity | robot (per-step reading) | round-foot twin (A {ta} rad, motor at {td} s) | round feet, A {fa} rad, motor at {fd} s | flat-foot variant (A {fa} rad, motor at {fd} s) | flat / round at the same actuation |\n|---|---|---|---|---|---|"
    );
    let rows: [(&str, f64, Of<'_>); 7] = [
        ("step period [s]", mp, (&|x| x.period_s, &|x| x.period_s)),
        ("step length [m]", ml, (&|x| x.length_m, &|x| x.length_m)),
        ("speed [m/s]", ml / mp, (&|x| x.speed_m_s, &|x| x.speed_m_s)),
        (
            "Froude number",
            measured.froude.mid(),
            (&|x| x.froude, &|x| x.froude),
        ),
        (
            "motor electrical energy per step [J]",
            measured.motor_electrical_j.mid(),
            (&|x| x.motor_electrical_j, &|x| x.energy.motor_electrical_j),
        ),
        (
            "mechanical CoT",
            measured.cot_mechanical.mid(),
            (&|x| x.cot_mechanical, &|x| x.energy.cot_mechanical),
        ),
        (
            "total CoT",
            measured.cot_total.mid(),
            (&|x| x.cot_total, &|x| x.energy.cot_total),
        ),
    ];
    for (name, robot, (round, flat_of)) in rows {
        let (a, b, c) = (t.mean(round), r.mean(round), f.mean(flat_of));
        let _ = writeln!(
            s,
            "| {name} | {robot:.4} | {a:.4} | {b:.4} | {c:.4} | {:.2} |",
            c / b
        );
    }
    let _ = writeln!(
        s,
        "| spectral radius | — | {:.4} | {:.4} | {:.4} | {:.2} |",
        twin.spectral_radius,
        same.spectral_radius,
        flat.spectral_radius,
        flat.spectral_radius / same.spectral_radius
    );
    let verdict = |rho: f64| if rho < 1.0 { "stable" } else { "unstable" };
    let _ = writeln!(s, "\nWith the same actuation the round-foot cycle is {} (spectral radius {:.3}) and the flat-foot one {} ({:.3}); on flat feet the steps are {:.2} × as long and the walker {:.2} × as fast, at {:.2} × the total cost of transport. The flat-foot file also moves 0.1 kg of each shank into its foot. The robot's numbers are the thesis's (Sec. 4.4.5) under the per-step reading (`../comparison.md` gives the per-stride reading too); no model here is fitted to them.\n",
        verdict(same.spectral_radius), same.spectral_radius, verdict(flat.spectral_radius), flat.spectral_radius,
        f.mean(|x| x.length_m) / r.mean(|x| x.length_m), f.mean(|x| x.speed_m_s) / r.mean(|x| x.speed_m_s),
        f.mean(|x| x.energy.cot_total) / r.mean(|x| x.cot_total));
}

/// Where the energy goes per step, round feet against flat.
fn energy_table(s: &mut String, flat: &SolvedFlat, twin: &Solved, same: &Solved) {
    let (f, t, r) = (&flat.metrics, &twin.metrics, &same.metrics);
    let _ = writeln!(
        s,
        "## Where the energy goes, per step (mean of the two steps)\n"
    );
    let _ = writeln!(s, "| | round-foot twin [J] | round feet, same actuation [J] | flat-foot variant [J] |\n|---|---|---|---|");
    let fm = |g: &dyn Fn(&crate::studies::kneed_flat_foot::FlatStepMetrics) -> f64| f.mean(g);
    let rows: [(&str, Of<'_>); 7] = [
        (
            "motor positive work",
            (&|x| x.motor_work_j[1], &|x| x.motor_work_j[1]),
        ),
        (
            "motor electrical input",
            (&|x| x.motor_electrical_j, &|x| x.energy.motor_electrical_j),
        ),
        ("solenoid", (&|x| x.solenoid_j, &|x| x.energy.solenoid_j)),
        (
            "lost at heel strike",
            (&|x| x.impact_loss_j[1], &|x| x.impact_loss_j[0]),
        ),
        (
            "lost at knee strike",
            (&|x| x.impact_loss_j[0], &|x| x.impact_loss_j[1]),
        ),
        (
            "lost at foot flat and other impacts",
            (&|_| 0.0, &|x| x.impact_loss_j[2]),
        ),
        (
            "dissipated by the ankle dampers",
            (&|_| 0.0, &|x| x.damping_loss_j),
        ),
    ];
    for (name, (round, flat_of)) in rows {
        let _ = writeln!(
            s,
            "| {name} | {:.4} | {:.4} | {:.4} |",
            t.mean(round),
            r.mean(round),
            fm(flat_of)
        );
    }
    let _ = writeln!(s, "\nOn level ground the motor's signed work equals what the impacts and dampers take over a cycle (checked by `tests/prototype_flat_foot.rs` for one step: ΔE = W − losses to 1e-8).\n");
}

/// The variant's steps: periods, lengths, postures, heel-off and scuffing.
fn gait_steps(s: &mut String, flat: &SolvedFlat) {
    let f = &flat.metrics;
    let _ = writeln!(s, "## The gait\n");
    for st in &f.steps {
        let _ = writeln!(
            s,
            "* stance leg {}: period {:.4} s, length {:.4} m, knee strike {} s; postures {}",
            st.stance_leg,
            st.period_s,
            st.length_m,
            st.knee_strike_s.map_or("—".into(), |t| format!("{t:.3}")),
            st.postures.join(" → ")
        );
    }
    let depth = f.steps.iter().map(|x| x.scuff_depth_m).fold(0.0, f64::max);
    let time = f.steps.iter().map(|x| x.scuff_time_s).fold(0.0, f64::max);
    let heel_off = f.steps.iter().any(|x| x.heel_off);
    let _ = writeln!(s, "\nSingle-support heel-off: {}. Section: right before heel strike, stance foot {}. Scuffing: the swinging foot dips at most {:.3} mm below the ground, for {:.3} s per step (permitted in this file, Ch. 3's assumption (b)).\n", if heel_off { "yes" } else { "no" }, match flat.kind { SectionKind::Flat => "flat", SectionKind::HeelOff => "on its toe" }, depth * 1e3, time);
    let _ = writeln!(s, "Figures: `postures.svg` (the stance leg's step at its contact events), `ground_forces.svg` (normal force under each heel and toe over the stride).\n");
}

/// Continuation of the variant's cycle in the ankle stiffness ratio, both ways from the file's.
fn ankle_ratio_scan(s: &mut String, flat: &SolvedFlat) {
    let f = &flat.metrics;
    let _ = writeln!(s, "## Two-sided ankle stiffness\n\nNatural-parameter continuation of the cycle in the ratio r = K_bk / K_ft of Eq. 3.1 (the file's r = 1 is uniform), from the file's cycle upwards and downwards in steps of 0.025, each solve warm-started at the last cycle; every other parameter as in the file.\n");
    let base = flat.problem.spec.ankle.as_ref().map_or(1.0, |a| a.ratio);
    let up: Vec<f64> = (1..=40).map(|i| base + 0.025 * i as f64).collect();
    let down: Vec<f64> = (1..=40)
        .map(|i| base - 0.025 * i as f64)
        .filter(|r| *r > 0.0)
        .collect();
    let (mut below, stop_below) = scan_ratio(flat, &down);
    let (above, stop_above) = scan_ratio(flat, &up);
    below.reverse();
    below.push(ScanPoint {
        value: base,
        period_s: f.mean(|x| x.period_s),
        length_m: f.mean(|x| x.length_m),
        spectral_radius: flat.spectral_radius,
        cot_total: f.mean(|x| x.energy.cot_total),
    });
    below.extend(above);
    *s += &scan_table("r", "", &below, &None);
    for (side, stop) in [("Downwards", stop_below), ("Upwards", stop_above)] {
        if let Some(why) = stop {
            let _ = writeln!(s, "\n{side} the continuation stops {why}.");
        }
    }
    let best = below
        .iter()
        .filter(|p| p.spectral_radius < 1.0)
        .min_by(|a, b| a.cot_total.total_cmp(&b.cot_total));
    if let Some(b) = best {
        let _ = writeln!(s, "\nLowest total CoT among the stable cycles: {:.4} at r = {:.3} (the file's r = {base}: {:.4}).", b.cot_total, b.value, f.mean(|x| x.energy.cot_total));
    }
}

/// Continuation of the cycle in the ankle stiffness ratio over `values` (in order), warm
/// started at the last cycle; stops at the first value without a cycle, saying why.
fn scan_ratio(flat: &SolvedFlat, values: &[f64]) -> (Vec<ScanPoint>, Option<String>) {
    let mut u = flat.u;
    let mut out = Vec::new();
    for &r in values {
        let mut p = flat.problem.clone();
        if let Some(a) = p.spec.ankle.as_mut() {
            a.ratio = r;
        }
        let Some(cycle) = FlatKneedCycle::new(&p.spec) else {
            return (out, Some("without flat feet".into()));
        };
        let (fp, next) = cycle.fixed_point(&u);
        if fp.status != Status::Converged {
            let why = crate::studies::limit_cycle::LimitCycleStatus::of_newton(&fp.status);
            return (out, Some(format!("at r = {r:.3}: {why}")));
        }
        let (_, rho) = floquet(&fp);
        match cycle.metrics(&next) {
            Ok((m, _)) => out.push(ScanPoint {
                value: r,
                period_s: m.mean(|x| x.period_s),
                length_m: m.mean(|x| x.length_m),
                spectral_radius: rho,
                cot_total: m.mean(|x| x.energy.cot_total),
            }),
            Err(e) => return (out, Some(format!("at r = {r:.3}: {e}"))),
        }
        u = next;
    }
    (out, None)
}

/// The walker on flat feet drawn at state `y` (physical leg `stance` in stance).
fn pose(walker: &FlatKneedWalker<f64>, stance: usize, y: &[f64; NX]) -> StickPose {
    let frame = walker.frame(stance);
    let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
    let p = frame.points(&q);
    let world = |a: [f64; 2]| slope_to_world(walker.kneed.body.slope, a);
    let leg = |l: usize| {
        let lp = leg_points(
            frame.legs.leg(l),
            [q[T_H], q[N_H]],
            q[thigh(l)],
            q[shank(l)],
        );
        let (ankle, heel, toe) = (
            p[Point::Ankle(l).index()],
            p[Point::Heel(l).index()],
            p[Point::Toe(l).index()],
        );
        StickLeg {
            lines: vec![
                vec![p[Point::Hip.index()], world(lp.knee), world(ankle)],
                vec![world(ankle), world(heel), world(toe), world(ankle)],
            ],
            dots: vec![
                (p[Point::Thigh(l).index()], 4),
                (p[Point::Shank(l).index()], 3),
                (p[Point::Foot(l).index()], 2),
            ],
        }
    };
    StickPose {
        hip: p[Point::Hip.index()],
        legs: [leg(0), leg(1)],
    }
}

/// States of one step sampled at `per_segment` points of every integrator step, with modes.
type Trace = Vec<(f64, Mode, [f64; NX])>;

fn trace(
    flat: &SolvedFlat,
    landing: usize,
    u: &Section<f64>,
    per_segment: usize,
) -> Result<(crate::hybrid::kneed_flat_foot::FlatKneedStep<f64>, Trace), ReportError> {
    let mut out = Vec::new();
    let mut obs = |seg: &ode::Segment<f64, NX>, m: &Mode| {
        for k in 0..per_segment {
            let t = seg.t0() + (seg.t1() - seg.t0()) * k as f64 / per_segment as f64;
            out.push((t, *m, seg.eval(t)));
        }
    };
    let step = flat
        .walker
        .step(
            landing,
            flat.kind,
            u,
            &ode_settings(&flat.problem.spec),
            flat.problem.spec.solver.max_step_time,
            Some(&mut obs),
        )
        .map_err(|e| ReportError::NoCycle("flat-foot trajectory", e.to_string()))?;
    Ok((step, out))
}

/// The postures of the first step at its contact and knee events, 0.3 m apart.
pub fn postures_figure(
    path: &Path,
    made: &Provenance,
    flat: &SolvedFlat,
) -> Result<(), ReportError> {
    let (step, pts) = trace(flat, 1, &flat.u, 4)?;
    let kinds = [
        EventKind::LiftOff("toe2"),
        EventKind::Touchdown("toe1"),
        EventKind::KneeStrike,
    ];
    let mut times: Vec<(f64, String)> = vec![(0.0, "heel strike".into())];
    for e in step.events.iter().filter(|e| kinds.contains(&e.event)) {
        if times.iter().any(|(_, k)| *k == e.event.to_string()) {
            continue;
        }
        let name = match e.event {
            EventKind::LiftOff("toe2") => "toe-off".to_string(),
            EventKind::Touchdown("toe1") => "foot flat".to_string(),
            other => other.to_string(),
        };
        times.push((e.t, name));
    }
    times.push((step.period, "next heel strike".into()));
    let (poses, labels) = in_a_row(&times, |t| {
        pts.iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|(_, _, y)| pose(&flat.walker, 1, y))
    });
    stick_poses(
        path,
        made,
        &poses,
        &labels,
        &[],
        "Flat-foot prototype: postures of one step, 0.3 m apart",
    )?;
    Ok(())
}

/// Normal force under each heel and toe over the stride (physical feet).
pub fn forces_figure(path: &Path, made: &Provenance, flat: &SolvedFlat) -> Result<(), ReportError> {
    let names = ["right heel", "right toe", "left heel", "left toe"];
    let mut series: [Vec<(f64, f64)>; 4] = Default::default();
    let mut u = flat.u;
    let mut t0 = 0.0;
    for landing in [1, 0] {
        let (step, pts) = trace(flat, landing, &u, 4)?;
        for (t, mode, y) in &pts {
            let o = flat
                .walker
                .observe(landing, mode, y)
                .map_err(|e| ReportError::NoCycle("flat-foot forces", e.to_string()))?;
            for (k, force) in o.normal.iter().enumerate() {
                // Step-frame point k: heel/toe of leg k / 2, leg 0 being the landing leg.
                let physical = if k / 2 == 0 { landing } else { 1 - landing };
                series[2 * physical + k % 2].push((t0 + t, *force));
            }
        }
        t0 += step.period;
        u = step.next;
    }
    let styles = [
        SeriesStyle::Line,
        SeriesStyle::Dashed,
        SeriesStyle::Line,
        SeriesStyle::Dashed,
    ];
    let list: Vec<Series> = series
        .into_iter()
        .zip(names)
        .zip(styles)
        .map(|((pts, name), style)| Series::new(name, pts, style))
        .collect();
    line_plot(
        path,
        made,
        "Flat-foot prototype: normal ground force under heel and toe over a stride",
        "time since the left heel strike t [s]",
        "normal force [N]",
        &list,
    )?;
    Ok(())
}
