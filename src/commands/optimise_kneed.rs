//! `stride optimise` on a kneed walker with a series-elastic hip (the Ch. 4 prototype): the
//! hip spring and the controller's delays co-optimised, the file's design beside the optimum.

use super::optimise::OptimiseOptions;
use super::{command_line, write_file, CommandError, Format};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use stride::problem::KneedProblem;
use stride::report::figures::Provenance;
use stride::report::figures::{self, Series, SeriesStyle};
use stride::report::prototype;
use stride::studies::kneed_optimise::{
    optimise, set_parameter, unit, CotKind, Evaluation, KneedOptimiseError, KneedOptimiseSpec,
    KneedOptimum, LAST_STEP, SLICE_HALF_WIDTH,
};
use stride::studies::optimise::Objective;

/// Runs the optimisation of a kneed walker with the options of `stride optimise` (objective,
/// output folder, format, report) and writes its outputs into `o.out`.
pub fn run(
    p: &KneedProblem,
    origin: &str,
    o: &OptimiseOptions<'_>,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<String, CommandError> {
    let (objective, out, made, format, report) = (o.objective, o.out, o.made, o.format, o.report);
    let start = Instant::now();
    let spec = p.optimise.clone().unwrap_or_default();
    let objective = objective.unwrap_or(spec.objective);
    let opt = optimise(&p.spec, &spec, objective, progress).map_err(|e| match e {
        KneedOptimiseError::Invalid(..) => CommandError::Input(format!("{origin}: {e}")),
        KneedOptimiseError::NoStart(_) => CommandError::Failed(format!("{origin}: {e}")),
    })?;
    let wall = start.elapsed().as_secs_f64();
    let best = best_problem(p, &opt)?;
    let json = serde_json::json!({
        "model": "kneed",
        "objective_kind": objective,
        "cot": spec.cot,
        "constraints": { "max_spectral_radius": spec.max_spectral_radius },
        "bounds": spec.variables,
        "result": opt,
        "generated_by": command_line(),
        "wall_time_s": wall,
    });
    let text = serde_json::to_string_pretty(&json).expect("serializes") + "\n";
    write_file(&out.join("optimum.json"), &text)?;
    let toml = toml::to_string(&best).map_err(|e| CommandError::Failed(e.to_string()))?;
    write_file(
        &out.join("optimum.toml"),
        &format!(
            "# The optimum of `{}`: run `stride limit-cycle` on this file to reproduce its cycle.\n{toml}",
            command_line()
        ),
    )?;
    figures_of(out, made, &opt, &spec, objective)?;
    optimum_figures(out, made, &best)?;
    let md = markdown(origin, &spec, objective, &opt, wall);
    if let Some(path) = report {
        write_file(path, &md)?;
    }
    let summary = match format {
        Format::Json => text,
        Format::Text => summary(&opt, objective, &spec, wall, out),
    };
    if opt.best.feasible {
        Ok(summary)
    } else {
        print!("{summary}");
        Err(CommandError::Failed(format!(
            "{origin}: no design meets the constraints (best found: spectral radius {:.4} against {}, speed {:.4} m/s against {}); outputs written to {}",
            opt.best.spectral_radius,
            spec.max_spectral_radius,
            opt.best.speed_m_s,
            spec.min_speed,
            out.display()
        )))
    }
}

/// The problem at the optimum, its guess at the optimum's cycle.
fn best_problem(p: &KneedProblem, opt: &KneedOptimum) -> Result<KneedProblem, CommandError> {
    let mut best = p.clone();
    for (n, v) in opt.names.iter().zip(&opt.best.values) {
        set_parameter(&mut best.spec, n, *v).map_err(CommandError::Input)?;
    }
    let u = opt.best.fixed_point;
    best.spec.guess.theta1 = u[0];
    best.spec.guess.dtheta1 = u[1];
    best.spec.guess.dtheta2 = u[2];
    if best.spec.hip.is_some() {
        best.spec.guess.psi = Some(u[3]);
    }
    best.title = format!("{} — optimum of `{}`", p.title, command_line());
    Ok(best)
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

fn summary(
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

fn values(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn figures_of(
    out: &Path,
    made: &Provenance,
    opt: &KneedOptimum,
    spec: &KneedOptimiseSpec,
    objective: Objective,
) -> Result<(), CommandError> {
    let err = |e: figures::FigureError| CommandError::Output {
        path: out.display().to_string(),
        message: e.to_string(),
    };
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
    figures::line_plot(
        &out.join("slices.svg"),
        made,
        "Slices through the optimum (other variables held there)",
        "position within the bounds (0 = lower, 1 = upper) [–]",
        objective_name(objective, spec),
        &series,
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
    figures::line_plot(
        &out.join("searches.svg"),
        made,
        "Best merit versus limit-cycle evaluations, per compass search",
        "limit-cycle evaluations [–]",
        "best merit so far [–]",
        &searches,
    )
    .map_err(err)
}

/// The optimum's gait as the prototype report draws the twin's (Figs. 4.7, 4.10–4.12).
fn optimum_figures(out: &Path, made: &Provenance, best: &KneedProblem) -> Result<(), CommandError> {
    let err = |e: prototype::ReportError| CommandError::Output {
        path: out.display().to_string(),
        message: e.to_string(),
    };
    let solved = prototype::solve("optimum", best.clone()).map_err(err)?;
    prototype::cycle_figures(out, made, &solved).map_err(err)?;
    prototype::postures_figure(&out.join("postures.svg"), made, &solved).map_err(err)
}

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

fn markdown(
    origin: &str,
    spec: &KneedOptimiseSpec,
    objective: Objective,
    opt: &KneedOptimum,
    wall: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# How much could the prototype save? `stride optimise` on `{origin}`\n"
    );
    let _ = writeln!(
        s,
        "Generated by `{}` (stride {}); {wall:.1} s wall, {} limit-cycle solves.\n",
        command_line(),
        env!("CARGO_PKG_VERSION"),
        opt.evaluations
    );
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
            &mut s,
            &format!("{n} [{}]", unit(n)),
            opt.base.values[i],
            opt.best.values[i],
            4,
        );
    }
    evaluation_rows(&mut s, &opt.base, &opt.best);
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
    s
}
