//! `stride limit-cycle [PROBLEM.toml] [--format text|json] [--out FILE]`.

use super::{write_file, CommandError, Format};
use std::fmt::Write;
use std::path::Path;
use stride::problem::Problem;
use stride::studies::limit_cycle::{self, LimitCycleReport, Metrics};

/// Finds the limit cycle of the problem (embedded reference gait when `problem` is `None`).
pub fn run(
    problem: Option<&Path>,
    format: Format,
    out: Option<&Path>,
) -> Result<String, CommandError> {
    let report = match Problem::load(problem)? {
        Problem::FlatFoot(p) => {
            let guess = [
                p.spec.guess.theta1,
                p.spec.guess.theta2,
                p.spec.guess.dtheta1,
            ];
            limit_cycle::flat_foot(&p.spec, guess)
        }
        Problem::Simplest(p) => limit_cycle::simplest(&p.spec),
        Problem::Kneed(p) => p.limit_cycle(),
    };
    let text = match format {
        Format::Json => serde_json::to_string_pretty(&report).expect("report serializes") + "\n",
        Format::Text => text_summary(&report),
    };
    if let Some(path) = out {
        write_file(path, &text)?;
    }
    if report.converged {
        Ok(text)
    } else {
        if out.is_none() {
            print!("{text}");
        }
        Err(CommandError::Failed(format!(
            "no limit cycle: {} after {} Newton iterations (last iterate {:?}, residual {:.3e})",
            report.status, report.newton_iterations, report.fixed_point, report.residual
        )))
    }
}

/// Human-readable summary of a limit-cycle report.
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
    let mult = limit_cycle::format_multipliers(&r.floquet_multipliers);
    let _ = writeln!(
        s,
        "Floquet          [{}]  spectral radius {:.4} → {}",
        mult,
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
        Some(Metrics::FlatFoot(m)) => {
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
        Some(Metrics::Simplest(m)) => {
            let _ = writeln!(
                s,
                "step length {:.4} l, step period {:.4} √(l/g), Froude {:.4}, CoT (gravity) {:.4}",
                m.step_length, m.step_period, m.froude, m.cot
            );
        }
        Some(Metrics::Kneed(m)) => {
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
        Some(Metrics::FlatKneed(m)) => {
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
        None => {}
    }
    s
}

/// Events `(t [s], what)` as `what t, …`.
fn event_line(events: &[(f64, String)]) -> String {
    let ev: Vec<String> = events.iter().map(|(t, k)| format!("{k} {t:.3}")).collect();
    ev.join(", ")
}
