//! `results/prototype/`: the kneed-walker engine validated on two published walkers, the
//! thesis's Ch. 4 arithmetic, and the figures of the prototype's gait (Figs. 4.10–4.12).

use super::figures::{
    line_plot, stick_poses, Provenance, Series, SeriesStyle, StickLeg, StickPose,
};
use super::prototype_flat_foot as flat_foot;
use super::{write_text, ReportError};
use crate::hybrid::kneed::{KneedStep, KneedWalker, NX, PSI, W_POSITIVE};
use crate::hybrid::EventKind;
use crate::mechanics::Kinematics;
use crate::models::kneed::thigh;
use crate::models::kneed::{Point, NQ};
use crate::problem::{KneedProblem, Problem};
use crate::studies::cycle::Walker;
use crate::studies::kneed::{KneedCycle, KneedMetrics, Samples};
use crate::studies::limit_cycle::{floquet, format_multipliers};
use crate::studies::thesis_ch4;
use std::fmt::Write;
use std::path::Path;
use stride_solvers::newton::Status;

/// `problems/round_foot_walker.toml`.
pub const ROUND_FOOT_WALKER: &str = include_str!("../../problems/round_foot_walker.toml");
/// `problems/kneed_walker.toml`.
pub const KNEED_WALKER: &str = include_str!("../../problems/kneed_walker.toml");
/// `problems/prototype.toml`.
pub const PROTOTYPE: &str = include_str!("../../problems/prototype.toml");

/// McGeer's round-foot walker as published by P. A. Bhounsule, `passivewalker.m` (Cornell,
/// 2009; github.com/pab47/pab47.github.io): the stable fixed point printed in its comments
/// (ode113, tolerances 1e-13), `(q1, u1, q2, u2)` = stance angle, stance rate, angle between
/// the legs, its rate, angles from the slope normal with the opposite sign to ours.
pub const BHOUNSULE_PRINTED: [f64; 4] = [
    0.189472782205104,
    -0.239124222551699,
    0.378945564410209,
    -0.053691703909393,
];

/// The same code run unchanged but for its integrator, in GNU Octave 8 (ode113 is not part of
/// Octave: ode45 with RelTol 1e-12, AbsTol 1e-13, MaxStep 1e-2; fsolve for the root), on this
/// machine, 2026-12-16. A check we ran, not a shipped peer: the harness is not in the project.
pub const BHOUNSULE_RERUN_OCTAVE: [f64; 4] = [
    0.189436255889242,
    -0.239030175515774,
    0.378872511778483,
    -0.0513711538222366,
];

fn kneed(text: &str, origin: &str) -> Result<KneedProblem, ReportError> {
    match Problem::from_toml(text, origin)? {
        Problem::Kneed(p) => Ok(*p),
        _ => Err(ReportError::NoCycle(
            "embedded",
            format!("{origin} is not a kneed walker"),
        )),
    }
}

/// A solved walker: its problem, fixed point `u`, multipliers and metrics.
pub struct Solved {
    /// The problem.
    pub problem: KneedProblem,
    /// The walker.
    pub walker: KneedWalker<f64>,
    /// Section state.
    pub u: [f64; 4],
    /// Floquet multipliers `[re, im]`.
    pub multipliers: Vec<[f64; 2]>,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// Metrics.
    pub metrics: KneedMetrics,
}

/// Solves a kneed problem's limit cycle.
pub fn solve(name: &'static str, problem: KneedProblem) -> Result<Solved, ReportError> {
    let cycle = KneedCycle::new(&problem.spec);
    let (fp, u) = cycle.fixed_point(&problem.spec.guess_state());
    if fp.status != Status::Converged {
        return Err(ReportError::NoCycle(name, fp.status.to_string()));
    }
    let (multipliers, spectral_radius) = floquet(&fp);
    let metrics = cycle
        .metrics(&u)
        .map_err(|e| ReportError::NoCycle(name, e.to_string()))?;
    let walker = cycle.walker;
    Ok(Solved {
        problem,
        walker,
        u,
        multipliers,
        spectral_radius,
        metrics,
    })
}

/// McGeer's 4 numbers `(stance angle, stance rate, stance − swing angle, its rate)` in
/// Bhounsule's signs (stance angle positive at the start of a step).
fn mcgeer_state(s: &Solved) -> [f64; 4] {
    let [t1, w1, w2, _] = s.u;
    // Right after heel strike the swing angle is −θ1 (equal legs), so stance − swing = 2θ1.
    [-t1, -w1, -2.0 * t1, -(w1 - w2)]
}

/// The validation section: McGeer's walker against the published fixed point and its code,
/// Chen's walker with its knee-torque check, and the energy balance of both.
pub fn validation_markdown(mcgeer: &Solved, chen: &Solved) -> String {
    let mut s = String::new();
    let ours = mcgeer_state(mcgeer);
    let _ = writeln!(
        s,
        "## McGeer's round-foot compass walker (`problems/round_foot_walker.toml`)\n"
    );
    let _ = writeln!(
        s,
        "M = 1, m = 0.5, I = 0.02, c = 0.5, l = 1 (hip to arc centre), r = 0.2, g = 1, γ = 0.01. Fixed point right after heel strike in Bhounsule's convention (stance angle from the slope normal, positive at the start of a step; rates in units of √(g/l)).\n"
    );
    let _ = writeln!(
        s,
        "| state | ours (DOP853, rtol 1e-12, events to 1e-14 s) | Bhounsule, printed | ours − printed | Bhounsule's code re-run (Octave ode45, rtol 1e-12) | ours − re-run |\n|---|---|---|---|---|---|"
    );
    for (i, name) in [
        "stance angle q1 [rad]",
        "stance rate u1",
        "angle between legs q2 [rad]",
        "its rate u2",
    ]
    .iter()
    .enumerate()
    {
        let _ = writeln!(
            s,
            "| {name} | {:.9} | {:.9} | {:+.2e} | {:.9} | {:+.2e} |",
            ours[i],
            BHOUNSULE_PRINTED[i],
            ours[i] - BHOUNSULE_PRINTED[i],
            BHOUNSULE_RERUN_OCTAVE[i],
            ours[i] - BHOUNSULE_RERUN_OCTAVE[i]
        );
    }
    let st = &mcgeer.metrics.steps[0];
    let _ = writeln!(
        s,
        "\nStep period {:.6} √(l/g), step length {:.6} l; Floquet multipliers {} (spectral radius {:.4}).\n",
        st.period_s,
        st.length_m,
        format_multipliers(&mcgeer.multipliers),
        mcgeer.spectral_radius
    );
    let printed_rate_gap =
        (BHOUNSULE_PRINTED[3] - BHOUNSULE_RERUN_OCTAVE[3]) / BHOUNSULE_RERUN_OCTAVE[3];
    let ours_rate_gap = (ours[3] - BHOUNSULE_RERUN_OCTAVE[3]) / BHOUNSULE_RERUN_OCTAVE[3];
    let _ = writeln!(
        s,
        "Why they differ: the fixed point printed in the code's comments is not what the code itself gives. Re-run with a tight integrator, its inter-leg rate u2 moves by {:.1} % (with Octave's default ode45 tolerances, 1e-3/1e-6, it moves by only 1.8e-5 more), to within {:.1e} relative of ours: the printed value must come from an earlier state of the code. The remaining {:.1e} in the stance rate between ours and the re-run we could not separate further (Octave's ode45 does not expose its event-location tolerance); our cycle meets the energy balance below to 1e-11 and conserves angular momentum through heel strike to 1e-10 (`tests/kneed_walkers.rs`).\n",
        100.0 * printed_rate_gap.abs(),
        ours_rate_gap.abs(),
        (ours[1] - BHOUNSULE_RERUN_OCTAVE[1]).abs()
    );
    let _ = writeln!(
        s,
        "## Chen's kneed walker with point feet (`problems/kneed_walker.toml`)\n"
    );
    let c = &chen.metrics.steps[0];
    let _ = writeln!(
        s,
        "| quantity | ours |\n|---|---|\n| stance angle θ1 [rad] (our sign: negative at heel strike) | {:.9} |\n| stance rate θ̇1 [rad/s] | {:.9} |\n| swing rate θ̇2 [rad/s] | {:.9} |\n| step period [s] | {:.6} |\n| knee strike [s after heel strike] | {} |\n| step length along the slope [m] | {:.6} |\n| Floquet multipliers | {} (spectral radius {:.4}) |\n| stance-knee holding torque [N·m] | {:.4} … {:.4} |",
        chen.u[0],
        chen.u[1],
        chen.u[2],
        c.period_s,
        c.knee_strike_s.map_or("—".into(), |t| format!("{t:.6}")),
        c.length_m,
        format_multipliers(&chen.multipliers),
        chen.spectral_radius,
        c.stance_knee_torque_nm[0],
        c.stance_knee_torque_nm[1]
    );
    let spans = c.buckling_spans();
    let _ = writeln!(
        s,
        "\nThe stance knee's holding torque {}: positive means the joint pushes towards flexion (what a hyperextension stop does), negative means it must hold the knee against flexing. {}\n",
        spans.as_ref().map_or("keeps one sign".to_string(), |v| format!("changes sign (negative during {v})")),
        if spans.is_none() {
            "A one-sided stop would suffice."
        } else {
            "A one-sided stop would let the stance knee buckle there; only a latch that holds both ways — the prototype's spring-loaded latch — keeps the model valid."
        }
    );
    let _ = writeln!(s, "No published fixed point of this parameter set was found among the sources available here, so the table is ours alone; the physical checks below are its validation.\n");
    let _ = writeln!(s, "## Energy balance of the passive cycles\n\n| walker | impact losses per step [J] | m g L sin γ [J] | relative difference |\n|---|---|---|---|");
    for (name, w) in [("round-foot", mcgeer), ("kneed", chen)] {
        let st = &w.metrics.steps[0];
        let lost = st.impact_loss_j[0] + st.impact_loss_j[1];
        let supplied = w.metrics.mass_kg
            * w.problem.spec.ground.gravity
            * st.length_m
            * w.problem.spec.ground.slope.sin();
        let _ = writeln!(
            s,
            "| {name} | {lost:.9} | {supplied:.9} | {:.1e} |",
            (lost - supplied) / supplied
        );
    }
    s
}

/// One step sampled for the figures (4 points per integrator step).
fn trajectory(
    solved: &Solved,
    stance: usize,
    u: &[f64; 4],
) -> Result<(KneedStep<f64>, Samples), ReportError> {
    let cycle = KneedCycle {
        spec: &solved.problem.spec,
        walker: solved.walker.clone(),
    };
    cycle
        .sample_step(stance, u, 4)
        .map_err(|e| ReportError::NoCycle("figure trajectory", e.to_string()))
}

/// Figures of a powered walker's cycle over two steps: foot-contact signals (Fig. 4.10),
/// relative thigh angle (Fig. 4.11), motor power and its cumulative positive work (Fig. 4.12).
pub fn cycle_figures(dir: &Path, made: &Provenance, solved: &Solved) -> Result<(), ReportError> {
    let w = &solved.walker;
    let mut u = solved.u;
    let mut t0 = 0.0;
    let (mut angle, mut power, mut work, mut servo) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // Foot-contact signals (Fig. 4.10): +1 while the right foot is down, −1 for the left.
    let (mut right, mut left) = (Vec::new(), Vec::new());
    // Two steps, right leg (physical leg 0) in stance first.
    for stance in [0, 1] {
        let (step, pts) = trajectory(solved, stance, &u)?;
        let (period, next) = (step.period, step.next);
        let (down, up) = if stance == 0 {
            (&mut right, &mut left)
        } else {
            (&mut left, &mut right)
        };
        let level = if stance == 0 { 1.0 } else { -1.0 };
        down.extend([
            (t0, 0.0),
            (t0, level),
            (t0 + period, level),
            (t0 + period, 0.0),
        ]);
        up.extend([(t0, 0.0), (t0 + period, 0.0)]);
        // Relative thigh angle in the physical frame: right minus left thigh.
        let sign = if stance == 0 { 1.0 } else { -1.0 };
        for (t, phase, y) in &pts {
            angle.push((t0 + t, sign * (y[thigh(0)] - y[thigh(1)]).to_degrees()));
            servo.push((t0 + t, sign * y[PSI].to_degrees()));
            let o = w
                .observe(stance, *phase, y)
                .map_err(|e| ReportError::NoCycle("figure trajectory", e.to_string()))?;
            power.push((t0 + t, o.motor_power));
            work.push((t0 + t, y[W_POSITIVE]));
        }
        t0 += period;
        u = next;
    }
    line_plot(
        &dir.join("contact_switches.svg"),
        made,
        "Foot-contact signals over two steps (cf. Fig. 4.10)",
        "time since heel strike t [s]",
        "foot on the ground (+1 right, −1 left) [–]",
        &[
            Series::new("right foot", right, SeriesStyle::Line),
            Series::new("left foot", left, SeriesStyle::Dashed),
        ],
    )?;
    line_plot(
        &dir.join("relative_thigh_angle.svg"),
        made,
        "Relative thigh angle over two steps (cf. Fig. 4.11)",
        "time since heel strike t [s]",
        "right minus left thigh angle [deg]",
        &[
            Series::new("thigh angle difference", angle, SeriesStyle::Line),
            Series::new("spring neutral angle ψ", servo, SeriesStyle::Dashed),
        ],
    )?;
    line_plot(
        &dir.join("motor_power.svg"),
        made,
        "Hip motor mechanical power over two steps (cf. Fig. 4.12)",
        "time since heel strike t [s]",
        "motor power into the spring P [W]",
        &[Series::new("P = k (ψ − δ) ψ̇", power, SeriesStyle::Line)],
    )?;
    line_plot(
        &dir.join("motor_work.svg"),
        made,
        "Positive motor work within each step",
        "time since heel strike t [s]",
        "cumulative positive work [J]",
        &[Series::new("", work, SeriesStyle::Line)],
    )?;
    Ok(())
}

/// The walker drawn at state `y` (physical leg `stance` in stance): each leg hip → knee → arc
/// centre, the round foot as the lower half of its circle, mass dots at the segments' centres.
fn pose(walker: &KneedWalker<f64>, stance: usize, y: &[f64; NX]) -> StickPose {
    let frame = walker.body.step_frame(stance);
    let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
    let p = frame.points(&q);
    let (sg, cg) = walker.body.slope.sin_cos();
    let world = |a: [f64; 2]| [a[0] * cg + a[1] * sg, a[1] * cg - a[0] * sg];
    let r = walker.body.foot_radius;
    let leg = |l: usize| {
        let arc = p[Point::ArcCentre(l).index()];
        let phi = q[crate::models::kneed::shank(l)];
        let (sp, cp) = phi.sin_cos();
        let foot: Vec<[f64; 2]> = (0..=12)
            .map(|k| {
                let a = std::f64::consts::PI * (k as f64 / 12.0 - 0.5);
                // Lower half circle about the shank axis e = (sin φ, cos φ).
                world([
                    arc[0] - r * (sp * a.cos() + cp * a.sin()),
                    arc[1] - r * (cp * a.cos() - sp * a.sin()),
                ])
            })
            .collect();
        let mut lines = vec![vec![
            p[Point::Hip.index()],
            p[Point::Knee(l).index()],
            world(arc),
        ]];
        if r > 0.0 {
            lines.push(foot);
        }
        StickLeg {
            lines,
            dots: vec![
                (p[Point::Thigh(l).index()], 4),
                (p[Point::Shank(l).index()], 3),
            ],
        }
    };
    StickPose {
        hip: p[Point::Hip.index()],
        legs: [leg(0), leg(1)],
    }
}

/// The postures of one step at its events (Fig. 4.7: heel strike, latch released, motor start,
/// knee strike, next heel strike), labelled, at their true positions.
pub fn postures_figure(path: &Path, made: &Provenance, solved: &Solved) -> Result<(), ReportError> {
    let w = &solved.walker;
    let (step, pts) = trajectory(solved, 0, &solved.u)?;
    // Heel strike, the postures at the controller's and the knee's events, the next heel strike;
    // events closer than 5 % of the step to the last one drawn are folded into its label.
    let mut times: Vec<(f64, String)> = vec![(0.0, "heel strike".to_string())];
    let kinds = [
        EventKind::LatchReleased,
        EventKind::MotorStart,
        EventKind::SolenoidOff,
        EventKind::KneeStrike,
    ];
    for e in step.events.iter().filter(|e| kinds.contains(&e.event)) {
        match times.last_mut() {
            Some(last) if e.t - last.0 < 0.05 * step.period => {
                last.1 = format!("{}, {}", last.1, e.event);
            }
            _ => times.push((e.t, e.event.to_string())),
        }
    }
    times.push((step.period, "heel strike".to_string()));
    let (poses, labels) = in_a_row(&times, |t| {
        pts.iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|(_, _, y)| pose(w, 0, y))
    });
    stick_poses(
        path,
        made,
        &poses,
        &labels,
        &[],
        "Postures at the events of one step, 0.3 m apart (cf. Fig. 4.7)",
    )?;
    Ok(())
}

/// Text labels of a figure: position \[m\] and text.
pub(crate) type Labels = Vec<([f64; 2], String)>;

/// Postures side by side as in Fig. 4.7: the pose `pose_at(t)` of each labelled time, each
/// shifted 0.3 m further than its true place, with its label `name (t s)` above the hip at
/// alternating heights so that neighbouring labels do not overlap.
pub(crate) fn in_a_row(
    times: &[(f64, String)],
    pose_at: impl Fn(f64) -> Option<StickPose>,
) -> (Vec<StickPose>, Labels) {
    let mut poses = Vec::new();
    let mut labels = Vec::new();
    for (t, name) in times {
        let Some(mut pose) = pose_at(*t) else {
            continue;
        };
        let dx = 0.3 * poses.len() as f64;
        let shift = |p: &mut [f64; 2]| p[0] += dx;
        shift(&mut pose.hip);
        for leg in pose.legs.iter_mut() {
            leg.lines.iter_mut().flatten().for_each(shift);
            leg.dots.iter_mut().for_each(|d| shift(&mut d.0));
        }
        let lift = 0.02 + 0.04 * (labels.len() % 2) as f64;
        labels.push((
            [pose.hip[0], pose.hip[1] + lift],
            format!("{name} ({t:.2} s)"),
        ));
        poses.push(pose);
    }
    (poses, labels)
}

/// One point of a continuation scan of the prototype's cycle in one parameter.
pub struct ScanPoint {
    /// Parameter value.
    pub value: f64,
    /// Mean step period over the stride \[s\].
    pub period_s: f64,
    /// Mean step length \[m\].
    pub length_m: f64,
    /// Spectral radius of the stride map.
    pub spectral_radius: f64,
    /// Mean total cost of transport.
    pub cot_total: f64,
}

/// Natural-parameter continuation of the cycle in `set(problem, value)` over `values` (in
/// order), warm-starting each Newton solve at the last cycle; stops at the first value without
/// a cycle and returns the points found and why it stopped.
pub fn scan(
    base: &KneedProblem,
    u0: [f64; 4],
    values: &[f64],
    set: impl Fn(&mut KneedProblem, f64),
) -> (Vec<ScanPoint>, Option<String>) {
    let mut u = u0;
    let mut out = Vec::new();
    for &v in values {
        let mut p = base.clone();
        set(&mut p, v);
        let w = KneedCycle::new(&p.spec);
        let (fp, next) = w.fixed_point(&u);
        if fp.status != Status::Converged {
            return (
                out,
                Some(format!(
                    "at {v}: {}",
                    crate::studies::limit_cycle::LimitCycleStatus::of_newton(&fp.status)
                )),
            );
        }
        let (_, rho) = floquet(&fp);
        match w.metrics(&next) {
            Ok(m) => out.push(ScanPoint {
                value: v,
                period_s: m.mean(|s| s.period_s),
                length_m: m.mean(|s| s.length_m),
                spectral_radius: rho,
                cot_total: m.mean(|s| s.cot_total),
            }),
            Err(e) => return (out, Some(format!("at {v}: {e}"))),
        }
        u = next;
    }
    (out, None)
}

/// A continuation scan as a Markdown table, with why it stopped.
pub(crate) fn scan_table(
    name: &str,
    unit: &str,
    points: &[ScanPoint],
    stop: &Option<String>,
) -> String {
    let mut s = format!("| {name} {unit} | step period [s] | step length [m] | speed [m/s] | total CoT | spectral radius |\n|---|---|---|---|---|---|\n");
    for p in points {
        let _ = writeln!(
            s,
            "| {:.3} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3}{} |",
            p.value,
            p.period_s,
            p.length_m,
            p.length_m / p.period_s,
            p.cot_total,
            p.spectral_radius,
            if p.spectral_radius < 1.0 {
                ""
            } else {
                " (unstable)"
            }
        );
    }
    if let Some(why) = stop {
        let _ = writeln!(s, "\nThe continuation stops {why}.");
    }
    s
}

/// The prototype's twin beside the measured robot, both readings of "step", the energy budget
/// and the reach of the model in the two unknown actuation parameters.
pub fn comparison_markdown(twin: &Solved) -> String {
    let m = &twin.metrics;
    let period = m.mean(|s| s.period_s);
    let length = m.mean(|s| s.length_m);
    let electrical = m.mean(|s| s.motor_electrical_j);
    let mech = m.mean(|s| s.motor_work_j[1]);
    let solenoid = m.mean(|s| s.solenoid_j);
    let cot_mech = m.mean(|s| s.cot_mechanical);
    let cot_total = m.mean(|s| s.cot_total);
    let froude = m.mean(|s| s.froude);
    let done = m.mean(|s| s.motor_work_done_at.unwrap_or(f64::NAN));
    let spread = m
        .steps
        .iter()
        .map(|s| s.period_s)
        .fold(f64::NEG_INFINITY, f64::max)
        - m.steps
            .iter()
            .map(|s| s.period_s)
            .fold(f64::INFINITY, f64::min);
    let measured = thesis_ch4::Measured::default();
    let (tp, tl) = (measured.period_s.mid(), measured.length_m.mid());
    let mut s = String::new();
    let _ = writeln!(s, "Twin: `problems/prototype.toml` (its header lists what the thesis gives and what was chosen). Stride map of two steps (the motor housing makes the legs differ); Floquet multipliers {} (spectral radius {:.4}, {}).\n", format_multipliers(&twin.multipliers), twin.spectral_radius, if twin.spectral_radius < 1.0 { "stable" } else { "unstable" });
    let _ = writeln!(s, "| quantity | thesis (per-step reading) | thesis (per-stride reading) | twin (mean of its two steps) | twin / thesis (per step) | met? |\n|---|---|---|---|---|---|");
    // (quantity, per-step reading, per-stride reading, twin, relative tolerance of "met")
    let rows = [
        ("step period [s]", tp, tp / 2.0, period, 0.05),
        ("step length [m]", tl, tl / 2.0, length, 0.05),
        ("speed [m/s]", tl / tp, tl / tp, length / period, 0.05),
        (
            "Froude number",
            measured.froude.mid(),
            measured.froude.mid(),
            froude,
            0.05,
        ),
        (
            "motor electrical energy per step [J]",
            measured.motor_electrical_j.mid(),
            measured.motor_electrical_j.mid() * 2.0,
            electrical,
            0.10,
        ),
        (
            "mechanical CoT",
            measured.cot_mechanical.mid(),
            measured.cot_mechanical.mid(),
            cot_mech,
            0.10,
        ),
        (
            "total CoT",
            measured.cot_total.mid(),
            measured.cot_total.mid(),
            cot_total,
            0.10,
        ),
    ];
    for (name, a, b, twin, tol) in rows {
        let met = ((twin - a) / a).abs() <= tol || ((twin - b) / b).abs() <= tol;
        let _ = writeln!(
            s,
            "| {name} | {a:.4} | {b:.4} | {twin:.4} | {:.2} | {} |",
            twin / a,
            if met { "yes" } else { "**missed**" }
        );
    }
    let _ = writeln!(s, "\n\"met?\": within 5 % (gait) or 10 % (energy) of either reading. Per-stride reading of the energy: the thesis's 2.35 J would then be per stride, {:.3} J per step.\n", measured.motor_electrical_j.mid() / 2.0);
    let _ = writeln!(s, "Energy per step of the twin: motor mechanical {mech:.4} J positive work, electrical {electrical:.4} J (÷ 0.528), solenoid {solenoid:.4} J; the motor has done 98 % of its positive work {:.0} % into the step (Fig. 4.12: the first ≈ 40 %). Heel-strike timing of the two legs differs by {spread:.4} s (the robot: < 0.01 s between steps).\n", 100.0 * done);
    for st in &m.steps {
        let _ = writeln!(s, "* stance leg {}: period {:.4} s, length {:.4} m, knee strike {} s, impact losses knee {:.4} J / heel {:.4} J, stance knee holding torque {:.3} … {:.3} N·m{}", st.stance_leg, st.period_s, st.length_m, st.knee_strike_s.map_or("—".into(), |t| format!("{t:.3}")), st.impact_loss_j[0], st.impact_loss_j[1], st.stance_knee_torque_nm[0], st.stance_knee_torque_nm[1], if st.stance_knee_buckling_s.is_empty() { String::new() } else { " (needs the two-way latch)".into() });
    }
    let amplitudes: Vec<f64> = (0..=24).map(|i| 0.35 + 0.025 * i as f64).collect();
    let (pa, sa) = scan(&twin.problem, twin.u, &amplitudes, |p, v| {
        if let Some(h) = p.spec.hip.as_mut() {
            h.amplitude = v;
        }
        p.spec.guess.psi = Some(-v);
    });
    let stiffness: Vec<f64> = (0..=12).map(|i| 3.0 + 0.5 * i as f64).collect();
    let (pk, sk) = scan(&twin.problem, twin.u, &stiffness, |p, v| {
        if let Some(h) = p.spec.hip.as_mut() {
            h.stiffness = v;
        }
    });
    let _ = writeln!(s, "\n## What the twin can reach\n\nContinuation of the cycle from the default in the set point A and in the stiffness k (the two actuation parameters the thesis does not give), every other parameter as in the file.\n");
    s += &scan_table("A", "[rad]", &pa, &sa);
    s += "\n";
    s += &scan_table("k", "[N·m/rad]", &pk, &sk);
    let all: Vec<&ScanPoint> = pa
        .iter()
        .chain(&pk)
        .filter(|p| p.spectral_radius < 1.0)
        .collect();
    let longest = all.iter().map(|p| p.length_m).fold(0.0, f64::max);
    let fastest = all
        .iter()
        .map(|p| p.length_m / p.period_s)
        .fold(0.0, f64::max);
    let _ = writeln!(s, "\nLongest stable step in these scans {longest:.3} m, fastest stable speed {fastest:.3} m/s, against 0.44 m per step (per-step reading), 0.22 m (per-stride reading) and 0.49 m/s (both readings).\n");
    s
}

/// Least-squares fits of the hip stiffness, set point and hip mass to the measured step period
/// and length under both readings.
pub fn calibration_markdown(p: &KneedProblem) -> String {
    use crate::studies::kneed_calibrate::{fit, FITTED};
    let m = thesis_ch4::Measured::default();
    let (t, l) = (m.period_s.mid(), m.length_m.mid());
    let mut s = format!(
        "Levenberg–Marquardt on the relative errors of the mean step period and step length of the twin's cycle (`src/studies/kneed_calibrate.rs`), fitting {} within their bounds (`BOUNDS` there) and among stable cycles only, from the values in `problems/prototype.toml` (the thighs take up the hip-mass change, so the total stays {:.2} kg). Three parameters from two numbers: at least one direction of the parameters is not identifiable (a family of fits); the singular values of the scaled residual Jacobian say how well the other two are.\n\n",
        FITTED.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", "),
        p.spec.walker().body.walker_mass()
    );
    s += "| reading | target period [s] | target length [m] | fitted k [N·m/rad] | fitted A [rad] | fitted hip mass [kg] | reached period [s] | reached length [m] | residuals (relative) | spectral radius | singular values | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (name, target) in [
        ("per step", [t, l]),
        ("per stride (two steps)", [t / 2.0, l / 2.0]),
    ] {
        let f = fit(&p.spec, name, target);
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.4} | {:.4} | {:+.3}, {:+.3} | {:.3} | {} | {} ({} iterations{}) |",
            f.reading,
            f.target[0],
            f.target[1],
            f.fitted[0],
            f.fitted[1],
            f.fitted[2],
            f.reached[0],
            f.reached[1],
            f.residuals[0],
            f.residuals[1],
            f.spectral_radius,
            f.singular_values.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", "),
            f.status,
            f.iterations,
            if f.jacobian_failures > 0 { format!("; {} Jacobian columns without a cycle", f.jacobian_failures) } else { String::new() }
        );
    }
    s += "\nA residual of 0 in both columns would be a fit; the table reports how far the closest cycle reachable from the documented defaults stays from each reading.\n";
    s
}

/// Writes `validation.md`, `thesis_arithmetic.md`, `comparison.md` and the prototype's
/// figures into `dir`; returns the files written.
pub fn write_validation(dir: &Path, made: &Provenance) -> Result<Vec<String>, ReportError> {
    let mcgeer = solve(
        "round_foot_walker",
        kneed(ROUND_FOOT_WALKER, "problems/round_foot_walker.toml")?,
    )?;
    let chen = solve(
        "kneed_walker",
        kneed(KNEED_WALKER, "problems/kneed_walker.toml")?,
    )?;
    let write = |name: &str, text: String| -> Result<String, ReportError> {
        let path = dir.join(name);
        write_text(&path, &text)?;
        Ok(path.display().to_string())
    };
    let header = "<!-- generated by `stride prototype-report`; do not edit -->\n";
    let mut files = Vec::new();
    files.push(write(
        "validation.md",
        format!(
            "{header}# The kneed-walker engine on two published passive walkers\n\n{}",
            validation_markdown(&mcgeer, &chen)
        ),
    )?);
    files.push(write(
        "thesis_arithmetic.md",
        format!(
            "{header}# The thesis's Ch. 4 numbers checked against each other\n\nEach printed number is the interval its digits allow (\"about 5 kg\" is [4.5, 5.5]); each derived number is recomputed from the others by interval arithmetic and called consistent when the two intervals meet.\n\n{}",
            thesis_ch4::markdown(&thesis_ch4::Measured::default())
        ),
    )?);
    let twin = solve("prototype", kneed(PROTOTYPE, "problems/prototype.toml")?)?;
    files.push(write(
        "comparison.md",
        format!(
            "{header}# The Ch. 4 prototype's digital twin against the measured robot\n\n{}",
            comparison_markdown(&twin)
        ),
    )?);
    files.push(write(
        "calibration.md",
        format!(
            "{header}# Identifying the prototype's unknown parameters from the measured gait\n\n{}",
            calibration_markdown(&twin.problem)
        ),
    )?);
    postures_figure(&dir.join("postures.svg"), made, &twin)?;
    cycle_figures(dir, made, &twin)?;
    for f in [
        "postures.svg",
        "contact_switches.svg",
        "relative_thigh_angle.svg",
        "motor_power.svg",
        "motor_work.svg",
    ] {
        files.push(dir.join(f).display().to_string());
    }
    let flat = flat_foot::solve(
        "prototype_flat_foot",
        kneed(
            flat_foot::PROTOTYPE_FLAT_FOOT,
            "problems/prototype_flat_foot.toml",
        )?,
    )?;
    let same = solve(
        "prototype with the flat-foot variant's actuation",
        flat_foot::same_actuation(&twin.problem, &flat.problem),
    )?;
    let flat_dir = dir.join("flat_foot");
    files.push(write(
        "flat_foot/comparison.md",
        format!(
            "{header}# The prototype on the Ch. 3 compliant-ankle flat feet (future work item 5)\n\n{}",
            flat_foot::comparison_markdown(&flat, &twin, &same)
        ),
    )?);
    let cycle = flat.problem.limit_cycle();
    files.push(write(
        "flat_foot/limit_cycle.json",
        super::limit_cycle::json(&cycle),
    )?);
    flat_foot::postures_figure(&flat_dir.join("postures.svg"), made, &flat)?;
    flat_foot::forces_figure(&flat_dir.join("ground_forces.svg"), made, &flat)?;
    for f in ["postures.svg", "ground_forces.svg"] {
        files.push(flat_dir.join(f).display().to_string());
    }
    Ok(files)
}
