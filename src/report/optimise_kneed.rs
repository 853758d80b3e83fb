//! The outputs of `stride optimise` on a kneed walker with a series-elastic hip (the Ch. 4
//! prototype): `optimum.json`, `optimum.toml` (the problem at the optimum), the summary, the
//! figures of the search and of the optimum's gait, and the Markdown report of the file's
//! design beside the optimum.

use super::figures::{line_plot, FigureError, Provenance, Series, SeriesStyle};
use super::{json_text, prototype, ReportError};
use crate::problem::KneedProblem;
use crate::studies::kneed_optimise::{
    unit, CotKind, Evaluation, KneedOptimiseSpec, KneedOptimum, LAST_STEP, SLICE_HALF_WIDTH,
};
use crate::studies::optimise::Objective;
use std::fmt::Write;
use std::path::Path;

/// `optimum.json`: the objective, the constraints and bounds of `spec`, the whole result,
/// `command` as its generator and the wall time `wall` \[s\].
pub fn optimum_json(
    spec: &KneedOptimiseSpec,
    objective: Objective,
    opt: &KneedOptimum,
    command: &str,
    wall: f64,
) -> String {
    json_text(&serde_json::json!({
        "model": "kneed",
        "objective_kind": objective,
        "cot": spec.cot,
        "constraints": { "max_spectral_radius": spec.max_spectral_radius },
        "bounds": spec.variables,
        "result": opt,
        "generated_by": command,
        "wall_time_s": wall,
    }))
}

/// `optimum.toml`: the problem at the optimum ([`KneedProblem::at_optimum`]) behind a comment
/// naming `command` and how to reproduce its cycle.
pub fn optimum_toml(best: &KneedProblem, command: &str) -> Result<String, ReportError> {
    let toml = toml::to_string(best).map_err(|e| ReportError::Failed(e.to_string()))?;
    Ok(format!(
        "# The optimum of `{command}`: run `stride limit-cycle` on this file to reproduce its cycle.\n{toml}"
    ))
}

/// The objective as users read it: the speed itself when it is maximised (the search
/// minimises −speed), otherwise the value minimised.
fn shown(objective: Objective, value: f64) -> f64 {
    if objective == Objective::Speed {
        -value
    } else {
        value
    }
}

/// `a → b` as a relative change in percent of `a`.
fn change(a: f64, b: f64) -> f64 {
    100.0 * (b - a) / a.abs()
}

/// What the objective is, in words.
fn objective_name(objective: Objective, spec: &KneedOptimiseSpec) -> &'static str {
    match (objective, spec.cot) {
        (Objective::Cot, CotKind::Total) => {
            "total cost of transport (motor input and solenoid) [–]"
        }
        (Objective::Cot, CotKind::Mechanical) => {
            "mechanical cost of transport (motor positive work) [–]"
        }
        (Objective::Speed, _) => "speed, maximised [m/s]",
        (Objective::Stability, _) => "spectral radius of the return map [–]",
    }
}

/// The readable summary: the objective and every variable from the file's design to the
/// optimum, its gait, the search, the verification and the files written to `out`.
pub fn summary(
    opt: &KneedOptimum,
    objective: Objective,
    spec: &KneedOptimiseSpec,
    wall: f64,
    out: &Path,
) -> String {
    let mut s = String::new();
    let (a, b) = (&opt.base, &opt.best);
    let _ = writeln!(
        s,
        "objective        {} : {:.6} (file) → {:.6} (optimum, {:+.1} %)",
        objective_name(objective, spec),
        shown(objective, a.objective),
        shown(objective, b.objective),
        change(shown(objective, a.objective), shown(objective, b.objective))
    );
    for (i, n) in opt.names.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {n:<20} {:.4} → {:.4} {}",
            a.values[i],
            b.values[i],
            unit(n)
        );
    }
    let _ = writeln!(
        s,
        "gait             step {:.4} m in {:.4} s, {:.4} m/s; CoT total {:.4}, mechanical {:.4}; spectral radius {:.4}",
        b.step_length_m, b.step_period_s, b.speed_m_s, b.cot_total, b.cot_mechanical, b.spectral_radius
    );
    let _ = writeln!(
        s,
        "search           {} grid designs ({} with a cycle), {} search(es), {} limit-cycle solves, {:.1} s",
        opt.grid[0],
        opt.grid[1],
        opt.searches.len(),
        opt.evaluations,
        wall
    );
    let _ = writeln!(s, "verification     {}", verdict(opt));
    let _ = writeln!(
        s,
        "outputs          {0}/optimum.json, {0}/optimum.toml, {0}/slices.svg, {0}/searches.svg; the optimum's gait: postures.svg, contact_switches.svg, relative_thigh_angle.svg, motor_power.svg, motor_work.svg",
        out.display()
    );
    s
}

/// The slices' and the gradient's verdict on the optimum.
fn verdict(opt: &KneedOptimum) -> String {
    let slices = match &opt.slice_better {
        None => format!("no feasible slice point within ±{SLICE_HALF_WIDTH} of the box is better"),
        Some(e) => format!(
            "**not optimal**: a slice point is better (objective {:.6} at {})",
            e.objective,
            values(&e.values)
        ),
    };
    let gradient = match (opt.projected_gradient, opt.active_constraints.is_empty()) {
        (Some(g), true) => format!("largest projected-gradient component {g:.1e} × |objective| per box width"),
        (Some(g), false) => format!(
            "active constraint: {} (the projected gradient, {g:.1e} × |objective| per box width, is then no optimality measure)",
            opt.active_constraints.join("; ")
        ),
        (None, _) => "projected gradient not available (a neighbour has no cycle)".into(),
    };
    format!("{slices}; {gradient}")
}

/// A design's values with four decimals, comma-separated.
fn values(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Writes the figures into `out`: `slices.svg` and `searches.svg` of the search, and the
/// optimum's gait (the problem `best`) as the prototype report draws the twin's
/// (`postures.svg`, Fig. 4.7; `contact_switches.svg`, `relative_thigh_angle.svg`,
/// `motor_power.svg`, `motor_work.svg`, Figs. 4.10–4.12). Every failure names `out`.
pub fn write_figures(
    out: &Path,
    made: &Provenance,
    opt: &KneedOptimum,
    spec: &KneedOptimiseSpec,
    objective: Objective,
    best: &KneedProblem,
) -> Result<(), ReportError> {
    let err = |e: FigureError| ReportError::output(out, e);
    line_plot(
        &out.join("slices.svg"),
        made,
        "Slices through the optimum (other variables held there)",
        "position within the bounds (0 = lower, 1 = upper) [–]",
        objective_name(objective, spec),
        &slice_series(opt, spec, objective),
    )
    .map_err(err)?;
    let searches: Vec<Series> = opt
        .searches
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Series::new(
                format!("search {} (from {})", i + 1, r.from),
                r.merit_history
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| m.is_finite())
                    .map(|(k, m)| (k as f64 + 1.0, *m))
                    .collect(),
                SeriesStyle::Line,
            )
        })
        .collect();
    line_plot(
        &out.join("searches.svg"),
        made,
        "Best merit versus limit-cycle evaluations, per compass search",
        "limit-cycle evaluations [–]",
        "best merit so far [–]",
        &searches,
    )
    .map_err(err)?;
    let gait = |e: ReportError| ReportError::output(out, e);
    let solved = prototype::solve("optimum", best.clone()).map_err(gait)?;
    prototype::cycle_figures(out, made, &solved).map_err(gait)?;
    prototype::postures_figure(&out.join("postures.svg"), made, &solved).map_err(gait)
}

/// The series of `slices.svg`: the objective (as shown) along each variable through the
/// optimum, x scaled to the bound interval; the infeasible points and the optimum marked.
fn slice_series(opt: &KneedOptimum, spec: &KneedOptimiseSpec, objective: Objective) -> Vec<Series> {
    let mut series = Vec::new();
    let mut infeasible = Vec::new();
    for (sl, v) in opt.slices.iter().zip(&spec.variables) {
        let scaled = |x: f64| (x - v.lower) / (v.upper - v.lower);
        series.push(Series::new(
            format!(
                "{} ∈ [{}, {}] {}",
                sl.variable,
                v.lower,
                v.upper,
                unit(&sl.variable)
            ),
            sl.points
                .iter()
                .map(|p| (scaled(p.0), shown(objective, p.1)))
                .collect(),
            SeriesStyle::LineAndMarkers,
        ));
        infeasible.extend(
            sl.points
                .iter()
                .filter(|p| !p.2)
                .map(|p| (scaled(p.0), shown(objective, p.1))),
        );
    }
    series.push(Series::new(
        "constraint violated",
        infeasible,
        SeriesStyle::OpenMarkers,
    ));
    let at = spec
        .variables
        .iter()
        .zip(&opt.best.values)
        .map(|(v, x)| {
            (
                (x - v.lower) / (v.upper - v.lower),
                shown(objective, opt.best.objective),
            )
        })
        .collect();
    series.push(Series::new("optimum", at, SeriesStyle::Crosses));
    series
}

/// One table row `name | a | b | change`, with `digits` decimals.
fn row(s: &mut String, name: &str, a: f64, b: f64, digits: usize) {
    let text = if a == 0.0 {
        if b == 0.0 {
            "unchanged".into()
        } else {
            "—".into()
        }
    } else {
        format!("{:+.1} %", change(a, b))
    };
    let _ = writeln!(s, "| {name} | {a:.digits$} | {b:.digits$} | {text} |");
}

/// The rows of the gait and energy numbers of two designs.
fn evaluation_rows(s: &mut String, a: &Evaluation, b: &Evaluation) {
    row(s, "step period [s]", a.step_period_s, b.step_period_s, 4);
    row(s, "step length [m]", a.step_length_m, b.step_length_m, 4);
    row(s, "speed [m/s]", a.speed_m_s, b.speed_m_s, 4);
    let names = [
        "motor positive work per step [J]",
        "electrical motor input per step [J]",
        "solenoid energy per step [J]",
        "impact losses per step [J]",
    ];
    for (k, name) in names.iter().enumerate() {
        row(s, name, a.energy_per_step_j[k], b.energy_per_step_j[k], 4);
    }
    row(s, "total CoT", a.cot_total, b.cot_total, 4);
    row(s, "mechanical CoT", a.cot_mechanical, b.cot_mechanical, 4);
    row(
        s,
        "spectral radius",
        a.spectral_radius,
        b.spectral_radius,
        4,
    );
}

/// The Markdown report of the optimisation of the file `origin`: the file's design beside the
/// optimum, the searches and the verification; `command` and the wall time `wall` \[s\] as its
/// provenance.
pub fn markdown(
    origin: &str,
    spec: &KneedOptimiseSpec,
    objective: Objective,
    opt: &KneedOptimum,
    wall: f64,
    command: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# How much could the prototype save? `stride optimise` on `{origin}`\n"
    );
    let _ = writeln!(
        s,
        "Generated by `{command}` (stride {}); {wall:.1} s wall, {} limit-cycle solves.\n",
        env!("CARGO_PKG_VERSION"),
        opt.evaluations
    );
    design_table(&mut s, spec, objective, opt);
    searches(&mut s, spec, objective, opt);
    verification(&mut s, objective, opt);
    s
}

/// The objective, the constraint and the bounds; the file's design beside the optimum.
fn design_table(
    s: &mut String,
    spec: &KneedOptimiseSpec,
    objective: Objective,
    opt: &KneedOptimum,
) {
    let _ = writeln!(
        s,
        "Objective: {}. Constraint: a cycle of the return map with spectral radius ≤ {}. Design variables and bounds: {}. Everything else as in the file.\n",
        objective_name(objective, spec),
        spec.max_spectral_radius,
        spec.variables
            .iter()
            .map(|v| format!("{} ∈ [{}, {}] {}", v.parameter, v.lower, v.upper, unit(&v.parameter)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "| | the file's design | optimum | change |\n|---|---|---|---|"
    );
    for (i, n) in opt.names.iter().enumerate() {
        row(
            s,
            &format!("{n} [{}]", unit(n)),
            opt.base.values[i],
            opt.best.values[i],
            4,
        );
    }
    evaluation_rows(s, &opt.base, &opt.best);
    let _ = writeln!(
        s,
        "\n**Answer**: the objective goes from {:.5} to {:.5} ({:+.1} %).\n",
        shown(objective, opt.base.objective),
        shown(objective, opt.best.objective),
        change(
            shown(objective, opt.base.objective),
            shown(objective, opt.best.objective)
        )
    );
}

/// The start grid, a table row per search, and which searches end away from the optimum.
fn searches(s: &mut String, spec: &KneedOptimiseSpec, objective: Objective, opt: &KneedOptimum) {
    let _ = writeln!(s, "## Searches\n\nStart grid: {} designs at the cell centres of {} points per variable, {} with a cycle. Each search is a compass search on the penalised merit, stopped when its step is below {} of the box (see `src/studies/kneed_optimise.rs`).\n", opt.grid[0], spec.grid_points, opt.grid[1], LAST_STEP);
    let _ = writeln!(s, "| search | from | start objective | end objective | end design | polls | last step |\n|---|---|---|---|---|---|---|");
    for (i, r) in opt.searches.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | {:.6} | {:.6} | {} | {} | {:.1e} |",
            i + 1,
            r.from,
            shown(objective, r.start.objective),
            shown(objective, r.end.objective),
            values(&r.end.values),
            r.iterations,
            r.last_step
        );
    }
    let scaled = |x: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(&spec.variables)
            .map(|(x, v)| (x - v.lower) / (v.upper - v.lower))
            .collect()
    };
    let best = scaled(&opt.best.values);
    let elsewhere: Vec<usize> = opt
        .searches
        .iter()
        .enumerate()
        .filter(|(_, r)| {
            scaled(&r.end.values)
                .iter()
                .zip(&best)
                .any(|(a, b)| (a - b).abs() > 0.01)
        })
        .map(|(i, _)| i + 1)
        .collect();
    let _ = writeln!(
        s,
        "\n{}",
        if elsewhere.is_empty() {
            "Every search ends within 1 % of the box of the optimum.".to_string()
        } else {
            format!(
                "Search(es) {} end elsewhere (more than 1 % of the box away in some variable): a distinct local optimum or a stall, the table gives their objectives.",
                elsewhere
                    .iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
}

/// The verdict, a table row per slice, and the figures.
fn verification(s: &mut String, objective: Objective, opt: &KneedOptimum) {
    let _ = writeln!(s, "\n## Verification\n\n{}.\n", verdict(opt));
    let _ = writeln!(s, "| variable | slice range solved | best objective on the slice | derivative of the value minimised (per box width) | stops |\n|---|---|---|---|---|");
    for (sl, d) in opt.slices.iter().zip(&opt.gradient) {
        let lo = sl.points.first().map_or(f64::NAN, |p| p.0);
        let hi = sl.points.last().map_or(f64::NAN, |p| p.0);
        let min = sl
            .points
            .iter()
            .filter(|p| p.2)
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            s,
            "| {} | {lo:.4} – {hi:.4} | {:.6} | {} | {} |",
            sl.variable,
            shown(objective, min),
            d.map_or("—".into(), |d| format!("{d:.3e}")),
            if sl.stops.is_empty() {
                "—".into()
            } else {
                sl.stops.join("; ")
            }
        );
    }
    let _ = writeln!(s, "\nFigures: `slices.svg` (objective along each variable through the optimum), `searches.svg` (each search's best merit); the optimum's gait as `results/prototype/` draws the twin's: `postures.svg` (Fig. 4.7), `contact_switches.svg` (Fig. 4.10), `relative_thigh_angle.svg` (Fig. 4.11), `motor_power.svg` and `motor_work.svg` (Fig. 4.12). `optimum.toml` is the problem at the optimum.");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_gives_the_relative_change_or_says_why_there_is_none() {
        let mut s = String::new();
        row(&mut s, "speed [m/s]", 0.5, 0.55, 4);
        row(&mut s, "solenoid energy per step [J]", 0.0, 0.0, 4);
        row(&mut s, "impact losses per step [J]", 0.0, 0.1, 2);
        assert_eq!(
            s,
            "| speed [m/s] | 0.5000 | 0.5500 | +10.0 % |\n\
             | solenoid energy per step [J] | 0.0000 | 0.0000 | unchanged |\n\
             | impact losses per step [J] | 0.00 | 0.10 | — |\n"
        );
    }

    #[test]
    fn a_maximised_speed_is_shown_positive() {
        assert_eq!(shown(Objective::Speed, -0.4), 0.4);
        assert_eq!(shown(Objective::Cot, 0.4), 0.4);
    }
}
