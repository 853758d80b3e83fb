//! `stride optimise [PROBLEM.toml] --objective cot|speed|stability [--out DIR] [--format text|json]
//! [--report FILE]`.

use super::simulate::sampled_walk;
use super::{command_line, write_file, CommandError, Format};
use rayon::prelude::*;
use std::fmt::Write;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;
use stride::problem::parameters::{self, axis_label};
use stride::problem::{FlatFootProblem, Problem};
use stride::report::figures::Provenance;
use stride::report::figures::{self, Series, SeriesStyle};
use stride::studies::limit_cycle::{self, sim_settings, walker, Metrics};
use stride::studies::optimise::{
    apply, optimise, Design, Objective, OptimiseError, OptimiseSpec, Optimum, Slice,
    SliceImprovement, BETTER, SLICE_STEPS,
};
use stride::studies::sweep::{run_branch, Grid, PointResult};

/// Options of the optimise command.
pub struct OptimiseOptions<'a> {
    /// Problem file (None: the embedded reference walker).
    pub problem: Option<&'a Path>,
    /// Objective override.
    pub objective: Option<Objective>,
    /// Output folder for JSON, history and figures.
    pub out: &'a Path,
    /// Summary format.
    pub format: Format,
    /// Optional Markdown report comparing the optimum with the thesis's gaits.
    pub report: Option<&'a Path>,
    /// Only these of the problem's design variables (None: all).
    pub variables: Option<&'a [String]>,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

/// Keeps only the design variables named in `keep` (in the spec's order); a name the spec does
/// not list is an input error.
pub fn restrict(
    variables: &mut Vec<stride::studies::optimise::Variable>,
    keep: Option<&[String]>,
) -> Result<(), CommandError> {
    let Some(keep) = keep else { return Ok(()) };
    if let Some(name) = keep
        .iter()
        .find(|n| !variables.iter().any(|v| &v.parameter == *n))
    {
        let listed: Vec<&str> = variables.iter().map(|v| v.parameter.as_str()).collect();
        return Err(CommandError::Input(format!(
            "--variables: `{name}` is not a design variable of this problem (it lists {})",
            listed.join(", ")
        )));
    }
    variables.retain(|v| keep.contains(&v.parameter));
    Ok(())
}

/// Runs the optimisation and writes its outputs.
pub fn run(o: &OptimiseOptions<'_>) -> Result<String, CommandError> {
    let made = o.made;
    let start = Instant::now();
    let p = match Problem::load(o.problem)? {
        Problem::FlatFoot(p) => p,
        Problem::Kneed(k) => {
            k.spec.require_round_feet("optimise").map_err(CommandError::Input)?;
            let origin = o.problem.map_or(String::new(), |p| p.display().to_string());
            let (spinner, progress) = progress_line();
            let mut k = *k;
            let mut spec = k.optimise.clone().unwrap_or_default();
            restrict(&mut spec.variables, o.variables)?;
            k.optimise = Some(spec);
            let result = super::optimise_kneed::run(
                &k, &origin, o, &progress,
            );
            if let Some(b) = &spinner {
                b.finish_and_clear();
            }
            return result;
        }
        Problem::Simplest(_) => {
            return Err(CommandError::Input(
                "optimise needs a flat_foot problem (the Chapter 3 walker) or a kneed walker with a series-elastic hip (the Chapter 4 prototype)".into(),
            ))
        }
    };
    let mut spec = p.optimise.clone().unwrap_or_default();
    restrict(&mut spec.variables, o.variables)?;
    let objective = o.objective.unwrap_or(spec.objective);
    let (spinner, progress) = progress_line();
    let result = optimise(&p.spec, &spec, objective, &progress);
    if let Some(b) = &spinner {
        b.finish_and_clear();
    }
    let opt = result.map_err(|e| match e {
        OptimiseError::Invalid { .. } => CommandError::Input(format!(
            "{}: {e}",
            o.problem
                .map_or("<embedded reference_gait.toml>".into(), |p| p
                    .display()
                    .to_string())
        )),
        _ => CommandError::Failed(e.to_string()),
    })?;
    let wall = start.elapsed().as_secs_f64();
    let mut best_problem = (*p).clone();
    apply(&mut best_problem.spec, &opt.names, &opt.best.values).map_err(CommandError::Input)?;
    let design: serde_json::Map<String, serde_json::Value> = opt
        .names
        .iter()
        .zip(&opt.best.values)
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    let iterations: usize = opt.starts.iter().map(|s| s.iterations).sum();
    let json = serde_json::json!({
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
        "generated_by": command_line(),
        "wall_time_s": wall,
    });
    let text = serde_json::to_string_pretty(&json).expect("serializes") + "\n";
    write_file(&o.out.join("optimum.json"), &text)?;
    figures_of(o.out, made, &opt, &spec, &best_problem)?;
    if let Some(path) = o.report {
        let grid = best_grid_point(&p)?;
        write_file(
            path,
            &report(&p, &spec, &opt, &best_problem, grid.as_ref(), wall),
        )?;
    }
    let summary = match o.format {
        Format::Json => text,
        Format::Text => summary(&opt, objective, wall, o.out),
    };
    if opt.best.feasible {
        Ok(summary)
    } else {
        print!("{summary}");
        Err(CommandError::Failed(opt.status))
    }
}

/// A spinner on a terminal (else lines on stderr) and the progress callback that drives it.
fn progress_line() -> (Option<indicatif::ProgressBar>, impl Fn(&str) + Sync) {
    let spinner = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed}] {msg}")
                .expect("valid template"),
        );
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let bar = spinner.clone();
    let progress = move |msg: &str| match &bar {
        Some(b) => b.set_message(msg.to_string()),
        None => eprintln!("optimise: {msg}"),
    };
    (spinner, progress)
}

fn summary(opt: &Optimum, objective: Objective, wall: f64, out: &Path) -> String {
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

fn figures_of(
    out: &Path,
    made: &Provenance,
    opt: &Optimum,
    spec: &OptimiseSpec,
    best: &FlatFootProblem,
) -> Result<(), CommandError> {
    let err = |e: figures::FigureError| CommandError::Output {
        path: out.display().to_string(),
        message: e.to_string(),
    };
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
    figures::line_plot(
        &out.join("objective.svg"),
        made,
        "Objective versus SQP iteration",
        "SQP iteration [–]",
        &objective_label(opt.objective),
        &series,
    )
    .map_err(err)?;
    slice_figure(&out.join("slices.svg"), made, opt, spec).map_err(err)?;
    let w = walker(&best.spec);
    let (samples, _) = sampled_walk(
        &w,
        &opt.best.fixed_point,
        2,
        &sim_settings(&best.spec.solver),
    );
    if !samples.is_empty() {
        figures::phase_portrait(
            &out.join("phase_portrait.svg"),
            made,
            &samples,
            "Optimum: phase portrait θ1–θ̇1",
        )
        .map_err(err)?;
        figures::stick_figures(
            &out.join("stick_figure.svg"),
            made,
            &samples,
            &w.geometry,
            12,
            "Optimum: stick figure",
        )
        .map_err(err)?;
    }
    Ok(())
}

/// The axis label of an objective as minimised.
fn objective_label(objective: Objective) -> String {
    match objective {
        Objective::Cot => axis_label("cot"),
        Objective::Speed => "−v (Froude number, negated) [–]".to_string(),
        Objective::Stability => axis_label("spectral_radius"),
    }
}

/// Objective along each design variable through the optimum, x scaled to the bound interval;
/// where the cycle was lost before a bound, the legend says so and a cross marks the place.
fn slice_figure(
    path: &Path,
    made: &Provenance,
    opt: &Optimum,
    spec: &OptimiseSpec,
) -> Result<(), figures::FigureError> {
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
    figures::line_plot(
        path,
        made,
        "Slices through the optimiser's result (other variables held there)",
        "position within the bounds (0 = lower, 1 = upper) [–]",
        &objective_label(opt.objective),
        &series,
    )
}

/// The stiffness-ratio study of Section 3.5.2 (Tables 3.3/3.4), embedded at build time: its
/// `[sweep]` grid (r × K_ft) is what the report's grid column is computed on.
const STIFFNESS_RATIO: &str = include_str!("../../problems/stiffness_ratio.toml");

/// Origin named in errors about [`STIFFNESS_RATIO`].
const STIFFNESS_RATIO_ORIGIN: &str = "problems/stiffness_ratio.toml (embedded)";

/// The best converged, stable point (lowest cost of transport) of the Section 3.5.2 grid,
/// solved for walker `p` (its parameters other than r and K_ft) by the sweep's continuation,
/// one branch per r in parallel; `None` when no point of the grid has a stable cycle.
/// Independent of the working directory: the grid is embedded, nothing is read from disk.
fn best_grid_point(p: &FlatFootProblem) -> Result<Option<PointResult>, CommandError> {
    let embedded = |m: String| CommandError::Failed(format!("{STIFFNESS_RATIO_ORIGIN}: {m}"));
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
    let points = Mutex::new(Vec::new());
    let emit = |r: PointResult| {
        if let Ok(mut v) = points.lock() {
            v.push(r);
        }
    };
    grid.branches()
        .par_iter()
        .enumerate()
        .for_each(|(b, fixed)| run_branch(&p.spec, &grid, b, fixed, &|_| None, &emit));
    let points = points
        .into_inner()
        .map_err(|e| CommandError::Failed(format!("grid of {STIFFNESS_RATIO_ORIGIN}: {e}")))?;
    let cot = |q: &PointResult| q.metrics.as_ref().map_or(f64::INFINITY, |m| m.cot);
    Ok(points
        .into_iter()
        .filter(|q| q.converged && q.stable && q.metrics.is_some())
        .min_by(|a, b| cot(a).total_cmp(&cot(b))))
}

/// The verdict of the slices on the design they pass through.
fn verdict(better: &Option<SliceImprovement>) -> String {
    match better {
        None => "no feasible slice point is better: coordinate-wise optimal at the slices' resolution.".into(),
        Some(b) => format!(
            "**not optimal**: moving {} alone reaches the feasible design ({}) with objective {:.6}.",
            b.variable,
            b.values
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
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

fn report(
    p: &FlatFootProblem,
    spec: &OptimiseSpec,
    opt: &Optimum,
    best: &FlatFootProblem,
    grid: Option<&PointResult>,
    wall: f64,
) -> String {
    let mut s = String::new();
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
        "Generated by `{}` (stride {}); {:.2} s wall.\n",
        command_line(),
        env!("CARGO_PKG_VERSION"),
        wall
    );
    let _ = writeln!(s, "Design variables and bounds: {}. Constraints: spectral radius ≤ {}, Froude ≥ {}, heel-off {:?}. Everything else as the calibrated reference walker.\n",
        spec.variables.iter().map(|v| format!("{} ∈ [{}, {}]", v.parameter, v.lower, v.upper)).collect::<Vec<_>>().join(", "),
        spec.max_spectral_radius, spec.min_froude, spec.heel_off);
    let reference = limit_cycle::flat_foot(
        &p.spec,
        [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ],
    );
    let _ = writeln!(
        s,
        "| | reference gait (Section 3.5.1) | best stable point of the Section 3.5.2 grid (r × K_ft of `problems/stiffness_ratio.toml`, this walker) | optimum |"
    );
    let _ = writeln!(s, "|---|---|---|---|");
    let param = |q: &FlatFootProblem, n: &str| {
        stride::studies::sweep::get_parameter(&q.spec, n).unwrap_or(f64::NAN)
    };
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
    let rm = match &reference.metrics {
        Some(Metrics::FlatFoot(m)) => Some(*m),
        _ => None,
    };
    let gm = grid.and_then(|g| g.metrics);
    let om = opt.best.metrics;
    type Get = fn(&stride::gait::GaitMetrics) -> f64;
    let rows: [(&str, Get); 5] = [
        ("cost of transport", |m| m.cot),
        ("Froude number", |m| m.froude),
        ("step length (stride/l)", |m| m.step_length),
        ("step period (T/√(l/g))", |m| m.step_period),
        ("W_act [J]", |m| m.w_act),
    ];
    for (name, get) in rows {
        let f = |m: Option<stride::gait::GaitMetrics>| {
            m.map_or("—".into(), |m| format!("{:.5}", get(&m)))
        };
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
    if let (Some(r), Some(g)) = (rm, gm) {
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
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for st in &opt.starts {
        let _ = writeln!(
            s,
            "| {} | {} | {:.6} | {:.4} | {} | {} | {} | {} |",
            fmt(&st.start),
            fmt(&st.end.values),
            st.end.objective,
            st.end.spectral_radius,
            st.end.postures.join(" → "),
            st.method,
            st.iterations,
            st.status
        );
    }
    let _ = writeln!(s, "\n## Slices through the optimiser's result\n");
    let _ = writeln!(s, "Each variable moved across its bounds ({SLICE_STEPS} steps) with the others at the best design where a start ended, the cycle followed by continuation until lost (`slices.svg`). A feasible slice point counts as better when its objective is lower by more than {BETTER:.0e} relative (integration noise).\n");
    slice_table(&mut s, &opt.slices, &opt.starts_best);
    let _ = writeln!(s, "\nVerdict: {}", verdict(&opt.slice_better));
    if let Some(r) = &opt.restart {
        let st = &r.result;
        let _ = writeln!(s, "\n## Restart from the better slice point\n");
        let _ = writeln!(
            s,
            "From {} the start ended at {} with objective {:.6} (spectral radius {:.4}, {}; {} iterations, {}). The starts' best was {:.6}; the reported design is the better of the two ends.\n",
            fmt(&st.start),
            fmt(&st.end.values),
            st.end.objective,
            st.end.spectral_radius,
            st.method,
            st.iterations,
            st.status,
            opt.starts_best.objective
        );
        slice_table(&mut s, &r.slices, &st.end);
        let _ = writeln!(
            s,
            "\nVerdict on the restart's end: {}",
            verdict(&r.slice_better)
        );
    }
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
    s
}
