//! The report of one limit cycle (`stride limit-cycle`): the readable summary and the JSON
//! document of a [`LimitCycleReport`], for every walker model.

use super::json_text;
use crate::gait::GaitMetrics;
use crate::studies::kneed::KneedMetrics;
use crate::studies::kneed_flat_foot::FlatKneedMetrics;
use crate::studies::limit_cycle::{format_multipliers, LimitCycleReport, Metrics, SimplestMetrics};
use std::fmt::Write;

/// The report as JSON (every field of [`LimitCycleReport`]).
pub fn json(r: &LimitCycleReport) -> String {
    json_text(r)
}

/// Human-readable summary of a limit-cycle report: status, fixed point, Floquet multipliers,
/// postures and the model's metrics, one line (or block) each.
pub fn text_summary(r: &LimitCycleReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model            {}", r.model);
    let _ = writeln!(
        s,
        "status           {} ({} Newton iterations, residual {:.2e}, {:.3} s)",
        r.status, r.newton_iterations, r.residual, r.wall_time_s
    );
    let fp: Vec<String> = r
        .fixed_point
        .0
        .iter()
        .map(|(k, v)| format!("{k} = {v:.6}"))
        .collect();
    let _ = writeln!(s, "fixed point      {}", fp.join(", "));
    let _ = writeln!(
        s,
        "Floquet          [{}]  spectral radius {:.4} → {}",
        format_multipliers(&r.floquet_multipliers),
        r.spectral_radius,
        if r.stable { "stable" } else { "unstable" }
    );
    if !r.postures.is_empty() {
        let _ = writeln!(s, "postures         {}", r.postures.join(" → "));
        let _ = writeln!(
            s,
            "single-support heel-off: {}",
            if r.heel_off { "yes" } else { "no" }
        );
    }
    match &r.metrics {
        Some(Metrics::FlatFoot(m)) => flat_foot_lines(&mut s, m),
        Some(Metrics::Simplest(m)) => simplest_line(&mut s, m),
        Some(Metrics::Kneed(m)) => kneed_lines(&mut s, m),
        Some(Metrics::FlatKneed(m)) => flat_kneed_lines(&mut s, m),
        None => {}
    }
    s
}

/// The flat-foot walker's metrics in the thesis's and the plain convention.
fn flat_foot_lines(s: &mut String, m: &GaitMetrics) {
    let _ = writeln!(
        s,
        "thesis convention  step length {:.4} (stride/l), step period {:.4} (T/√(l/g)), Froude {:.4}, W_act {:.4} J, CoT {:.4}",
        m.step_length, m.step_period, m.froude, m.w_act, m.cot
    );
    let p = &m.plain;
    let _ = writeln!(
        s,
        "plain convention   distance/step {:.4} m, period {:.4} s, speed {:.4} m/s, Froude {:.4}, CoT {:.4} (total weight)",
        p.step_length_m, p.step_period_s, p.speed, p.froude, p.cot
    );
}

/// The simplest walker's metrics (lengths in leg lengths, times in `√(l/g)`).
fn simplest_line(s: &mut String, m: &SimplestMetrics) {
    let _ = writeln!(
        s,
        "step length {:.4} l, step period {:.4} √(l/g), Froude {:.4}, CoT (gravity) {:.4}",
        m.step_length, m.step_period, m.froude, m.cot
    );
}

/// One block per step of a kneed walker on round feet: gait, events, energy, stance knee.
fn kneed_lines(s: &mut String, m: &KneedMetrics) {
    for st in &m.steps {
        let _ = writeln!(
            s,
            "step (stance leg {})  period {:.4} s, length {:.4} m, speed {:.4} m/s, Froude {:.4} (l = {} m)",
            st.stance_leg, st.period_s, st.length_m, st.speed_m_s, st.froude, m.leg_length_m
        );
        let _ = writeln!(s, "  events         {}", event_line(&st.events));
        let _ = writeln!(
            s,
            "  motor work     {:.4} J positive ({:.4} J signed, {:.4} J absolute), electrical {:.4} J, solenoid {:.4} J",
            st.motor_work_j[1], st.motor_work_j[0], st.motor_work_j[2], st.motor_electrical_j, st.solenoid_j
        );
        let _ = writeln!(
            s,
            "  CoT            mechanical {:.4}, total {:.4}; impact losses knee {:.4} J, heel {:.4} J",
            st.cot_mechanical, st.cot_total, st.impact_loss_j[0], st.impact_loss_j[1]
        );
        let _ = writeln!(
            s,
            "  stance knee    holding torque {:.4} … {:.4} N·m; friction needed {:.3}; min normal force {:.3} N",
            st.stance_knee_torque_nm[0], st.stance_knee_torque_nm[1], st.friction_needed, st.min_normal_force_n
        );
        if let Some(spans) = st.buckling_spans() {
            let _ = writeln!(
                s,
                "  stance knee needs a two-way latch (negative holding torque) during {spans}"
            );
        }
    }
}

/// One block per step of a kneed walker on flat feet: gait, postures, events, energy, scuffing.
fn flat_kneed_lines(s: &mut String, m: &FlatKneedMetrics) {
    for st in &m.steps {
        let _ = writeln!(
            s,
            "step (stance leg {})  period {:.4} s, length {:.4} m, speed {:.4} m/s, Froude {:.4} (l = {} m)",
            st.stance_leg, st.period_s, st.length_m, st.speed_m_s, st.froude, m.leg_length_m
        );
        let _ = writeln!(s, "  postures       {}", st.postures.join(" → "));
        let _ = writeln!(s, "  events         {}", event_line(&st.events));
        let e = &st.energy;
        let _ = writeln!(
            s,
            "  motor work     {:.4} J positive ({:.4} J signed), electrical {:.4} J, solenoid {:.4} J",
            st.motor_work_j[1], st.motor_work_j[0], e.motor_electrical_j, e.solenoid_j
        );
        let _ = writeln!(
            s,
            "  CoT            mechanical {:.4}, total {:.4}; impact losses heel strike {:.4} J, knee {:.4} J, other {:.4} J; dampers {:.4} J",
            e.cot_mechanical, e.cot_total, st.impact_loss_j[0], st.impact_loss_j[1], st.impact_loss_j[2], st.damping_loss_j
        );
        if st.scuff_depth_m > 0.0 {
            let _ = writeln!(
                s,
                "  scuffing       the swinging foot dips {:.2} mm below the ground for {:.3} s (permitted by allow_scuffing)",
                st.scuff_depth_m * 1e3, st.scuff_time_s
            );
        }
    }
}

/// Events `(t [s], what)` as `what t, …`.
fn event_line(events: &[(f64, String)]) -> String {
    let ev: Vec<String> = events.iter().map(|(t, k)| format!("{k} {t:.3}")).collect();
    ev.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::limit_cycle::{FixedPointValues, LimitCycleStatus};
    use std::collections::BTreeMap;

    /// A converged, stable cycle of the simplest walker with a complex pair of multipliers.
    fn simplest_report() -> LimitCycleReport {
        LimitCycleReport {
            model: "simplest".into(),
            converged: true,
            status: LimitCycleStatus::Converged,
            newton_iterations: 4,
            residual: 1.5e-12,
            history: Vec::new(),
            fixed_point: FixedPointValues(vec![
                ("theta".into(), 0.200_311_1),
                ("dtheta".into(), -0.199_87),
            ]),
            state: BTreeMap::new(),
            floquet_multipliers: vec![[0.25, 0.5], [0.25, -0.5], [-0.1, 0.0]],
            spectral_radius: 0.559_017,
            stable: true,
            postures: vec!["SSP".into(), "DSP".into()],
            heel_off: false,
            metrics: Some(Metrics::Simplest(SimplestMetrics {
                step_length: 0.3983,
                step_period: 3.8121,
                froude: 0.104_48,
                cot: 0.004,
            })),
            parameters: serde_json::Value::Null,
            wall_time_s: 0.012_34,
            events: Vec::new(),
        }
    }

    #[test]
    fn the_summary_of_a_simplest_walker_cycle_names_every_result() {
        assert_eq!(
            text_summary(&simplest_report()),
            "model            simplest\n\
             status           converged (4 Newton iterations, residual 1.50e-12, 0.012 s)\n\
             fixed point      theta = 0.200311, dtheta = -0.199870\n\
             Floquet          [0.2500+0.5000i, 0.2500-0.5000i, -0.1000]  spectral radius 0.5590 → stable\n\
             postures         SSP → DSP\n\
             single-support heel-off: no\n\
             step length 0.3983 l, step period 3.8121 √(l/g), Froude 0.1045, CoT (gravity) 0.0040\n"
        );
    }

    #[test]
    fn an_unstable_cycle_without_postures_or_metrics_says_so_and_stops() {
        let mut r = simplest_report();
        r.stable = false;
        r.postures.clear();
        r.metrics = None;
        let s = text_summary(&r);
        assert!(s.contains("→ unstable\n"), "{s}");
        assert!(!s.contains("postures"), "{s}");
        assert_eq!(s.lines().count(), 4, "{s}");
    }

    #[test]
    fn events_are_listed_with_their_times() {
        let events = [
            (0.1234, "knee strike".to_string()),
            (0.5, "heel strike".into()),
        ];
        assert_eq!(event_line(&events), "knee strike 0.123, heel strike 0.500");
    }
}
