//! The outputs of `stride optimise` on the Chapter 3 walker: `optimum.json`, the summary, the
//! figures (objective per SQP iteration, slices through the optimiser's result, the optimum's
//! phase portrait and stick figure) and the Markdown report beside the thesis's gaits.

use super::figures::{
    line_plot, phase_portrait, stick_figures, FigureError, Provenance, Series, SeriesStyle,
};
use super::simulation::sampled_walk;
use super::{json_text, ReportError};
use crate::gait::GaitMetrics;
use crate::problem::parameters::{self, axis_label};
use crate::problem::{FlatFootProblem, Problem};
use crate::studies::limit_cycle::{sim_settings, walker, Metrics};
use crate::studies::optimise::baseline::{self, Baselines};
use crate::studies::optimise::{
    Design, Objective, OptimiseSpec, Optimum, Slice, SliceImprovement, BETTER, SLICE_STEPS,
};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{get_parameter, Grid};
use std::fmt::Write;
use std::path::Path;

/// The stiffness-ratio study of Section 3.5.2 (Tables 3.3/3.4), embedded at build time: its
/// `[sweep]` grid (r × K_ft) is what the report's grid column is computed on.
const STIFFNESS_RATIO: &str = include_str!("../../problems/stiffness_ratio.toml");

/// Origin named in errors about [`STIFFNESS_RATIO`].
const STIFFNESS_RATIO_ORIGIN: &str = "problems/stiffness_ratio.toml (embedded)";

/// `optimum.json`: the result, the constraints and bounds of `spec`, the history and slices,
/// `command` as its generator and the wall time `wall` \[s\].
pub fn optimum_json(
    opt: &Optimum,
    objective: Objective,
    spec: &OptimiseSpec,
    command: &str,
    wall: f64,
) -> String {
    let design: serde_json::Map<String, serde_json::Value> = opt
        .names
        .iter()
        .zip(&opt.best.values)
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    let iterations: usize = opt.starts.iter().map(|s| s.iterations).sum();
    json_text(&serde_json::json!({
        "status": opt.status,
        "objective_kind": objective,
        "objective": opt.best.objective,
        "design": design,
        "fixed_point": { "theta1": opt.best.fixed_point[0], "theta2": opt.best.fixed_point[1], "dtheta1": opt.best.fixed_point[2] },
        "metrics": opt.best.metrics,
        "spectral_radius": opt.best.spectral_radius,
        "floquet_multipliers": opt.best.floquet_multipliers,
        "postures": opt.best.postures,
        "heel_off": opt.best.heel_off,
        "iterations": iterations,
        "evaluations": opt.evaluations,
        "starts": opt.starts,
        "starts_agree": opt.starts_agree,
        "starts_best": opt.starts_best,
        "slice_better": opt.slice_better,
        "restart": opt.restart,
        "constraints": { "max_spectral_radius": spec.max_spectral_radius, "min_froude": spec.min_froude, "heel_off": spec.heel_off },
        "bounds": spec.variables,
        "history": opt.history,
        "slices": opt.slices,
        "generated_by": command,
        "wall_time_s": wall,
    }))
}

/// The readable summary: the optimum, its gait, the search and the slices' verdict, and the
/// files written to `out`.
pub fn summary(opt: &Optimum, objective: Objective, wall: f64, out: &Path) -> String {
    let mut s = String::new();
    let b = &opt.best;
    let _ = writeln!(
        s,
        "objective        {objective:?} → {:.6} ({})",
        b.objective, opt.status
    );
    for (n, v) in opt.names.iter().zip(&b.values) {
        let _ = writeln!(s, "  {n:<20} {v:.6}");
    }
    let m = &b.metrics;
    let _ = writeln!(
        s,
        "gait             CoT {:.5}, Froude {:.4}, step length {:.4}, period {:.4}, W_act {:.4} J (thesis convention)",
        m.cot, m.froude, m.step_length, m.step_period, m.w_act
    );
    let _ = writeln!(
        s,
        "stability        spectral radius {:.4}",
        b.spectral_radius
    );
    let _ = writeln!(s, "postures         {}", b.postures.join(" → "));
    let _ = writeln!(
        s,
        "heel-off         {}",
        if b.heel_off { "yes" } else { "no" }
    );
    let _ = writeln!(
        s,
        "search           {} starts ({}), {} limit-cycle evaluations, {:.2} s",
        opt.starts.len(),
        if opt.starts_agree {
            "all reach the same optimum"
        } else {
            "starts end at different designs"
        },
        opt.evaluations,
        wall
    );
    let _ = writeln!(s, "slices           {}", verdict(&opt.slice_better));
    if let Some(r) = &opt.restart {
        let _ = writeln!(
            s,
            "restart          from the better slice point: objective {:.6} ({})",
            r.result.end.objective, r.result.status
        );
    }
    let _ = writeln!(
        s,
        "outputs          {}/optimum.json, objective.svg, slices.svg, phase_portrait.svg, stick_figure.svg",
        out.display()
    );
    s
}

/// Writes the figures into `out`: `objective.svg` (objective per SQP iteration, a line per
/// start), `slices.svg`, and the phase portrait and stick figure of `best`'s gait over two
/// steps (when it walks).
pub fn write_figures(
    out: &Path,
    made: &Provenance,
    opt: &Optimum,
    spec: &OptimiseSpec,
    best: &FlatFootProblem,
) -> Result<(), ReportError> {
    let err = |e: FigureError| ReportError::output(out, e);
    let series: Vec<Series> = (0..opt.starts.len())
        .map(|s| {
            let pts = opt
                .history
                .iter()
                .filter(|h| h.start == s)
                .map(|h| (h.iteration as f64, h.objective))
                .collect();
            Series::new(format!("start {}", s + 1), pts, SeriesStyle::LineAndMarkers)
        })
        .collect();
    line_plot(
        &out.join("objective.svg"),
        made,
        "Objective versus SQP iteration",
        "SQP iteration [–]",
        &objective_label(opt.objective),
        &series,
    )
    .map_err(err)?;
    line_plot(
        &out.join("slices.svg"),
        made,
        "Slices through the optimiser's result (other variables held there)",
        "position within the bounds (0 = lower, 1 = upper) [–]",
        &objective_label(opt.objective),
        &slice_series(opt, spec),
    )
    .map_err(err)?;
    let w = walker(&best.spec);
    let (samples, _) = sampled_walk(
        &w,
        &opt.best.fixed_point,
        2,
        &sim_settings(&best.spec.solver),
    );
    if samples.is_empty() {
        return Ok(());
    }
    phase_portrait(
        &out.join("phase_portrait.svg"),
        made,
        &samples,
        "Optimum: phase portrait θ1–θ̇1",
    )
    .map_err(err)?;
    stick_figures(
        &out.join("stick_figure.svg"),
        made,
        &samples,
        &w.geometry,
        12,
        "Optimum: stick figure",
    )
    .map_err(err)
}

/// The axis label of an objective as minimised.
fn objective_label(objective: Objective) -> String {
    match objective {
        Objective::Cot => axis_label("cot"),
        Objective::Speed => "−v (Froude number, negated) [–]".to_string(),
        Objective::Stability => axis_label("spectral_radius"),
    }
}

/// The series of `slices.svg`: the objective along each design variable through the
/// optimiser's result, x scaled to the bound interval; where the cycle was lost before a
/// bound, the legend says so and a cross marks the place.
fn slice_series(opt: &Optimum, spec: &OptimiseSpec) -> Vec<Series> {
    let mut series = Vec::new();
    let mut violating = Vec::new();
    let mut lost = Vec::new();
    for (sl, v) in opt.slices.iter().zip(&spec.variables) {
        let scaled = |x: f64| (x - v.lower) / (v.upper - v.lower);
        let pts: Vec<(f64, f64)> = sl
            .points
            .iter()
            .map(|p| (scaled(p.value), p.objective))
            .collect();
        let symbol = parameters::lookup(&sl.variable).map_or(sl.variable.as_str(), |m| m.symbol);
        let lost_note = match (sl.lost_below, sl.lost_above) {
            (None, None) => String::new(),
            (Some(a), None) => format!(" (cycle lost below {a:.4})"),
            (None, Some(b)) => format!(" (cycle lost above {b:.4})"),
            (Some(a), Some(b)) => format!(" (cycle lost below {a:.4} and above {b:.4})"),
        };
        // A cross where the cycle was lost, at the objective of the nearest slice point.
        for at in [sl.lost_below, sl.lost_above].into_iter().flatten() {
            let nearest = pts.iter().min_by(|a, b| {
                (a.0 - scaled(at))
                    .abs()
                    .total_cmp(&(b.0 - scaled(at)).abs())
            });
            if let Some(&(_, y)) = nearest {
                lost.push((scaled(at), y));
            }
        }
        series.push(Series::new(
            format!("{symbol} ∈ [{}, {}]{lost_note}", v.lower, v.upper),
            pts,
            SeriesStyle::LineAndMarkers,
        ));
        violating.extend(
            sl.points
                .iter()
                .filter(|p| !p.feasible)
                .map(|p| (scaled(p.value), p.objective)),
        );
    }
    series.push(Series::new(
        "constraint violated",
        violating,
        SeriesStyle::OpenMarkers,
    ));
    let at: Vec<(f64, f64)> = spec
        .variables
        .iter()
        .zip(&opt.starts_best.values)
        .map(|(v, x)| {
            (
                (x - v.lower) / (v.upper - v.lower),
                opt.starts_best.objective,
            )
        })
        .collect();
    series.push(Series::new(
        "optimiser's result",
        at,
        SeriesStyle::Triangles,
    ));
    if !lost.is_empty() {
        series.push(Series::new("cycle lost", lost, SeriesStyle::Crosses));
    }
    series
}

/// The baselines of the report for walker `p`: its own gait and the best stable point of the
/// Section 3.5.2 grid solved for it ([`baseline::baselines`]). Independent of the working
/// directory: the grid is embedded, nothing is read from disk.
pub fn baselines(p: &FlatFootProblem) -> Result<Baselines, ReportError> {
    let embedded = |m: String| ReportError::Failed(format!("{STIFFNESS_RATIO_ORIGIN}: {m}"));
    let Problem::FlatFoot(study) = Problem::from_toml(STIFFNESS_RATIO, STIFFNESS_RATIO_ORIGIN)
        .map_err(|e| embedded(e.to_string()))?
    else {
        return Err(embedded("not a flat_foot problem".into()));
    };
    let spec = study
        .sweep
        .as_ref()
        .ok_or_else(|| embedded("no [sweep] table".into()))?;
    let grid = Grid::new(spec).map_err(|e| embedded(e.to_string()))?;
    Ok(baseline::baselines(&p.spec, &grid))
}

/// The Markdown report: the optimum of `opt` (found on walker `p` within `spec`; `best` is `p`
/// at the optimum) beside the walker's own gait and the best grid point, the starts, and the
/// slices' verdict; `command` and the wall time `wall` \[s\] as its provenance.
pub fn markdown(
    p: &FlatFootSpec,
    spec: &OptimiseSpec,
    opt: &Optimum,
    best: &FlatFootSpec,
    baselines: &Baselines,
    wall: f64,
    command: &str,
) -> String {
    let mut s = String::new();
    header(&mut s, spec, opt, wall, command);
    gait_table(&mut s, p, opt, best, baselines);
    gait_change(&mut s, opt, baselines);
    starts(&mut s, opt);
    slices(&mut s, opt);
    agreement(&mut s, opt);
    s
}

/// Title, provenance, design variables and constraints.
fn header(s: &mut String, spec: &OptimiseSpec, opt: &Optimum, wall: f64, command: &str) {
    let _ = writeln!(
        s,
        "# Co-optimised springs: `stride optimise --objective {}`\n",
        serde_json::to_value(opt.objective)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "Generated by `{command}` (stride {}); {:.2} s wall.\n",
        env!("CARGO_PKG_VERSION"),
        wall
    );
    let _ = writeln!(s, "Design variables and bounds: {}. Constraints: spectral radius ≤ {}, Froude ≥ {}, heel-off {:?}. Everything else as the calibrated reference walker.\n",
        spec.variables.iter().map(|v| format!("{} ∈ [{}, {}]", v.parameter, v.lower, v.upper)).collect::<Vec<_>>().join(", "),
        spec.max_spectral_radius, spec.min_froude, spec.heel_off);
}

/// The reference gait's metrics, when it has a cycle of the flat-foot walker.
fn reference_metrics(b: &Baselines) -> Option<GaitMetrics> {
    match &b.reference.metrics {
        Some(Metrics::FlatFoot(m)) => Some(*m),
        _ => None,
    }
}

/// The table of the design variables and the gait: reference, best grid point, optimum.
fn gait_table(s: &mut String, p: &FlatFootSpec, opt: &Optimum, best: &FlatFootSpec, b: &Baselines) {
    let (reference, grid) = (&b.reference, b.grid.as_ref());
    let _ = writeln!(
        s,
        "| | reference gait (Section 3.5.1) | best stable point of the Section 3.5.2 grid (r × K_ft of `problems/stiffness_ratio.toml`, this walker) | optimum |"
    );
    let _ = writeln!(s, "|---|---|---|---|");
    let param = |q: &FlatFootSpec, n: &str| get_parameter(q, n).unwrap_or(f64::NAN);
    for n in &opt.names {
        let g = match grid {
            None => "— (no stable point on the grid)".to_string(),
            Some(g) => match g.parameters.iter().find(|(k, _)| k == n) {
                Some((_, v)) => format!("{v:.4}"),
                None => format!("{:.4} (not a grid axis)", param(p, n)),
            },
        };
        let _ = writeln!(
            s,
            "| {n} | {:.4} | {g} | {:.4} |",
            param(p, n),
            param(best, n)
        );
    }
    let rm = reference_metrics(b);
    let gm = grid.and_then(|g| g.metrics);
    let om = opt.best.metrics;
    type Get = fn(&GaitMetrics) -> f64;
    let rows: [(&str, Get); 5] = [
        ("cost of transport", |m| m.cot),
        ("Froude number", |m| m.froude),
        ("step length (stride/l)", |m| m.step_length),
        ("step period (T/√(l/g))", |m| m.step_period),
        ("W_act [J]", |m| m.w_act),
    ];
    for (name, get) in rows {
        let f = |m: Option<GaitMetrics>| m.map_or("—".into(), |m| format!("{:.5}", get(&m)));
        let _ = writeln!(s, "| {name} | {} | {} | {:.5} |", f(rm), f(gm), get(&om));
    }
    let _ = writeln!(
        s,
        "| spectral radius | {:.4} | {} | {:.4} |",
        reference.spectral_radius,
        grid.map_or("—".into(), |g| format!("{:.4}", g.spectral_radius)),
        opt.best.spectral_radius
    );
    let _ = writeln!(
        s,
        "| heel-off | {} | {} | {} |",
        reference.heel_off,
        grid.map_or("—".into(), |g| g.heel_off.to_string()),
        opt.best.heel_off
    );
    let _ = writeln!(
        s,
        "| postures | {} | {} | {} |\n",
        reference.postures.join(" → "),
        grid.map_or("—".into(), |g| g.postures.join(" → ")),
        opt.best.postures.join(" → ")
    );
}

/// The gain in cost of transport and what changed in the gait (when both baselines walk).
fn gait_change(s: &mut String, opt: &Optimum, b: &Baselines) {
    let (Some(r), Some(g)) = (
        reference_metrics(b),
        b.grid.as_ref().and_then(|g| g.metrics),
    ) else {
        return;
    };
    let (reference, om) = (&b.reference, opt.best.metrics);
    let _ = writeln!(s, "Gain in cost of transport: {:+.2} % against the reference gait, {:+.2} % against the best grid point.\n",
        100.0 * (om.cot / r.cot - 1.0), 100.0 * (om.cot / g.cot - 1.0));
    let same = reference.postures == opt.best.postures;
    let _ = writeln!(
        s,
        "What changed in the gait: the posture sequence is {}; heel-off {}; step length {:+.1} % and step period {:+.1} % against the reference gait (Froude number {:.3} → {:.3}), at {:+.1} % active work per step.\n",
        if same { "the reference gait's" } else { "different from the reference gait's (see the table)" },
        match (reference.heel_off, opt.best.heel_off) {
            (false, false) => "in neither gait".to_string(),
            (true, true) => "in both gaits".to_string(),
            (a, b) => format!("{} → {}", a, b),
        },
        100.0 * (om.step_length / r.step_length - 1.0),
        100.0 * (om.step_period / r.step_period - 1.0),
        r.froude,
        om.froude,
        100.0 * (om.w_act / r.w_act - 1.0)
    );
}

/// The search in one line, then a table row per start.
fn starts(s: &mut String, opt: &Optimum) {
    let _ = writeln!(
        s,
        "Search: {}-point start grid by continuation ({} with a limit cycle, {} feasible), {} starts in parallel, {} limit-cycle solves, {} gradients.\n",
        opt.grid_points,
        opt.grid.len(),
        opt.grid.iter().filter(|d| d.feasible).count(),
        opt.starts.len(),
        opt.evaluations,
        if opt.exact_gradients { "exact (dual and hyper-dual step maps)" } else { "by central differences" }
    );
    let _ = writeln!(s, "## Starts\n");
    let _ = writeln!(
        s,
        "| start | end | objective | spectral radius | postures at the end | method | iterations | status |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for st in &opt.starts {
        let _ = writeln!(
            s,
            "| {} | {} | {:.6} | {:.4} | {} | {} | {} | {} |",
            values(&st.start),
            values(&st.end.values),
            st.end.objective,
            st.end.spectral_radius,
            st.end.postures.join(" → "),
            st.method,
            st.iterations,
            st.status
        );
    }
}

/// The slices through the optimiser's result and their verdict; the restart from a better
/// slice point, if there was one, with its own slices.
fn slices(s: &mut String, opt: &Optimum) {
    let _ = writeln!(s, "\n## Slices through the optimiser's result\n");
    let _ = writeln!(s, "Each variable moved across its bounds ({SLICE_STEPS} steps) with the others at the best design where a start ended, the cycle followed by continuation until lost (`slices.svg`). A feasible slice point counts as better when its objective is lower by more than {BETTER:.0e} relative (integration noise).\n");
    slice_table(s, &opt.slices, &opt.starts_best);
    let _ = writeln!(s, "\nVerdict: {}", verdict(&opt.slice_better));
    let Some(r) = &opt.restart else {
        return;
    };
    let st = &r.result;
    let _ = writeln!(s, "\n## Restart from the better slice point\n");
    let _ = writeln!(
        s,
        "From {} the start ended at {} with objective {:.6} (spectral radius {:.4}, {}; {} iterations, {}). The starts' best was {:.6}; the reported design is the better of the two ends.\n",
        values(&st.start),
        values(&st.end.values),
        st.end.objective,
        st.end.spectral_radius,
        st.method,
        st.iterations,
        st.status,
        opt.starts_best.objective
    );
    slice_table(s, &r.slices, &st.end);
    let _ = writeln!(
        s,
        "\nVerdict on the restart's end: {}",
        verdict(&r.slice_better)
    );
}

/// Whether the starts agree, and if not how many end at the starts' best.
fn agreement(s: &mut String, opt: &Optimum) {
    let _ = writeln!(
        s,
        "\n{}",
        if opt.starts_agree {
            "All starts reach the same optimum (within 1 % of each bound interval and 1e-4 relative in the objective).".to_string()
        } else {
            let agree = opt
                .starts
                .iter()
                .filter(|st| {
                    (st.end.objective - opt.starts_best.objective).abs()
                        <= 1e-4 * opt.starts_best.objective.abs()
                })
                .count();
            format!(
                "The starts do **not** all reach the same design: {agree} of {} end at the starts' best, the others at different local optima (compare the posture sequences: the landscape is only piecewise smooth, each posture sequence its own smooth piece).",
                opt.starts.len()
            )
        }
    );
}

/// A design's values with four decimals, comma-separated.
fn values(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The verdict of the slices on the design they pass through.
fn verdict(better: &Option<SliceImprovement>) -> String {
    match better {
        None => "no feasible slice point is better: coordinate-wise optimal at the slices' resolution.".into(),
        Some(b) => format!(
            "**not optimal**: moving {} alone reaches the feasible design ({}) with objective {:.6}.",
            b.variable,
            values(&b.values),
            b.objective
        ),
    }
}

/// One row per slice: its range, best feasible point and whether that beats `at`.
fn slice_table(s: &mut String, slices: &[Slice], at: &Design) {
    let _ = writeln!(
        s,
        "| variable | range with a limit cycle | best feasible slice point | its objective | objective of the design sliced | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for sl in slices {
        let lo = sl.points.first().map_or(f64::NAN, |p| p.value);
        let hi = sl.points.last().map_or(f64::NAN, |p| p.value);
        let best = sl.best_feasible();
        let (bv, bo) = best.map_or((f64::NAN, f64::NAN), |p| (p.value, p.objective));
        let verdict =
            if best.is_some_and(|p| p.objective < at.objective - BETTER * at.objective.abs()) {
                "a slice point is better: not optimal along this variable"
            } else {
                "no slice point is better"
            };
        let _ = writeln!(
            s,
            "| {} | {lo:.4} – {hi:.4}{}{} | {bv:.4} | {bo:.6} | {:.6} | {verdict} |",
            sl.variable,
            sl.lost_below
                .map_or(String::new(), |v| format!(" (lost below {v:.4})")),
            sl.lost_above
                .map_or(String::new(), |v| format!(" (lost above {v:.4})")),
            at.objective
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_names_the_better_slice_point_or_says_there_is_none() {
        assert_eq!(
            verdict(&None),
            "no feasible slice point is better: coordinate-wise optimal at the slices' resolution."
        );
        let better = SliceImprovement {
            variable: "actuation.k_h".into(),
            values: vec![15.0, 0.004_083_6],
            objective: 0.028_611_23,
        };
        assert_eq!(
            verdict(&Some(better)),
            "**not optimal**: moving actuation.k_h alone reaches the feasible design (15.0000, 0.0041) with objective 0.028611."
        );
    }

    #[test]
    fn the_objective_axis_names_what_is_minimised() {
        assert_eq!(
            objective_label(Objective::Speed),
            "−v (Froude number, negated) [–]"
        );
        assert!(objective_label(Objective::Cot).ends_with("[–]"));
    }
}
