//! `stride sweep PROBLEM.toml [--out DIR] [--threads N] [--format text|json] [--resume]
//! [--shard K/N]`.
//!
//! Runs the `[sweep]` study of a problem file. Points are appended to `points.jsonl` (a journal,
//! one JSON object per line) and `points.csv` as they finish, so an interrupted run loses
//! nothing; `--resume` reads the journal and computes only the missing points. The journal's
//! first line records the problem's fingerprint and the code version
//! ([`stride::studies::journal`]); a resume refuses a journal of another problem or code
//! version unless `--force` is given. At the end the
//! files are rewritten in grid order (`points.csv`, `points.json`), so they are identical for any
//! number of threads and for resumed runs, and the figures are drawn.
//!
//! With `--shard K/N` only the branches of that shard are computed ([`Shard`]) and only the
//! journal is written, its header extended by a [`ShardRecord`] (the shard, the grid's size,
//! the problem and its path); `--resume` works per shard. `stride merge`
//! ([`super::merge`]) checks a complete set of shard journals and writes the final files
//! through the same [`write_outputs`] as the unsharded run, so they are byte-identical to it.

use super::{write_file, CommandError, Format};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;
use stride::problem::{parameters, FlatFootProblem, Problem};
use stride::report::figures::Provenance;
use stride::report::figures::{self, Series, SeriesStyle};
use stride::report::study;
use stride::studies::boundary_curve::CurveKind;
use stride::studies::journal::{Journal, JournalHeader, Shard, ShardRecord};
use stride::studies::sweep::{run_branch, Grid, PointResult};

/// Options of the sweep command.
pub struct SweepOptions<'a> {
    /// Problem file.
    pub problem: &'a Path,
    /// Output folder.
    pub out: &'a Path,
    /// Worker threads (None: rayon's default).
    pub threads: Option<std::num::NonZeroUsize>,
    /// Output format of the summary.
    pub format: Format,
    /// Continue an interrupted run in `out`.
    pub resume: bool,
    /// With `resume`: merge the journal's points even when it was written for another problem
    /// or by another code version.
    pub force: bool,
    /// Compute only this shard's branches and write only its journal.
    pub shard: Option<Shard>,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

const CSV_HEADER: &str = "branch,index,parameters,converged,status,period,theta1,theta2,dtheta1,spectral_radius,stable,heel_off,postures,step_length,step_period,froude,w_act,cot,plain_step_length_m,plain_step_period_s,plain_froude,plain_cot,newton_iterations";

fn csv_row(p: &PointResult) -> String {
    let params: Vec<String> = p
        .parameters
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    let m = p.metrics.as_ref();
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.8}"));
    format!(
        "{},{},{},{},\"{}\",{},{:.10},{:.10},{:.10},{:.6},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        p.branch,
        p.index,
        params.join(";"),
        p.converged,
        p.status.replace('"', "'"),
        p.period,
        p.fixed_point[0],
        p.fixed_point[1],
        p.fixed_point[2],
        p.spectral_radius,
        p.stable,
        p.heel_off,
        p.postures.join(">"),
        f(m.map(|m| m.step_length)),
        f(m.map(|m| m.step_period)),
        f(m.map(|m| m.froude)),
        f(m.map(|m| m.w_act)),
        f(m.map(|m| m.cot)),
        f(m.map(|m| m.plain.step_length_m)),
        f(m.map(|m| m.plain.step_period_s)),
        f(m.map(|m| m.plain.froude)),
        f(m.map(|m| m.plain.cot)),
        p.newton_iterations
    )
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> CommandError + '_ {
    move |e| CommandError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Loads a sweep problem and its grid.
pub fn load(problem: &Path) -> Result<(FlatFootProblem, Grid), CommandError> {
    let Problem::FlatFoot(p) = Problem::load(Some(problem))? else {
        return Err(CommandError::Input(format!(
            "{}: sweep needs a flat_foot problem",
            problem.display()
        )));
    };
    let Some(spec) = &p.sweep else {
        return Err(CommandError::Input(format!(
            "{}: no [sweep] table (axes and continuation parameter)",
            problem.display()
        )));
    };
    let grid =
        Grid::new(spec).map_err(|e| CommandError::Input(format!("{}: {e}", problem.display())))?;
    Ok((*p, grid))
}

/// Runs the sweep, or with `shard` its share of the branches.
pub fn run(o: &SweepOptions<'_>) -> Result<String, CommandError> {
    let made = o.made;
    let (p, grid) = load(o.problem)?;
    let start = Instant::now();
    std::fs::create_dir_all(o.out).map_err(io_err(o.out))?;
    let journal = o.out.join("points.jsonl");
    // A shard writes its journal only; the unsharded run also appends to points.csv.
    let csv_path = o.shard.is_none().then(|| o.out.join("points.csv"));
    let branches = grid.branches();
    let owns = |b: usize| o.shard.is_none_or(|s| s.owns(b));
    let mut header = JournalHeader::of(&p);
    header.shard = o.shard.map(|shard| ShardRecord {
        shard,
        branches: branches.len(),
        points: grid.len(),
        problem_path: o.problem.display().to_string(),
        problem: serde_json::to_value(&p).expect("a validated problem serializes"),
    });
    let mut previous: BTreeMap<(usize, usize), PointResult> = BTreeMap::new();
    if o.resume && journal.exists() {
        let text = std::fs::read_to_string(&journal).map_err(io_err(&journal))?;
        let found = Journal::parse(&text)
            .map_err(|e| CommandError::Input(format!("{}: {e}", journal.display())))?;
        let mismatch = match &found.header {
            Some(h) => h.mismatch(&header),
            None => Some("it has no header naming its problem and code version (written by an older stride, or cut before its first line)".into()),
        };
        if let Some(why) = mismatch {
            if !o.force {
                return Err(CommandError::Input(format!(
                    "{}: cannot resume: {why}. Run without --resume to start afresh, or add --force to merge the old points anyway",
                    journal.display()
                )));
            }
            eprintln!("warning: --force: resuming although {why}");
        }
        if let Some(e) = &found.cut {
            // The cut point is recomputed.
            eprintln!("note: ignoring an incomplete last journal line ({e})");
        }
        previous = found.points;
        previous.retain(|&(b, _), _| owns(b));
        // Drop the cut line (and points of branches this run does not own) so that new points
        // append after complete records.
        let kept: Vec<&PointResult> = previous.values().collect();
        std::fs::write(&journal, Journal::text(&header, &kept)).map_err(io_err(&journal))?;
    } else {
        std::fs::write(&journal, header.line() + "\n").map_err(io_err(&journal))?;
        if let Some(csv_path) = &csv_path {
            write_file(csv_path, &format!("{CSV_HEADER}\n"))?;
        }
    }
    let total = (0..branches.len()).filter(|&b| owns(b)).count() * grid.continuation_values().len();
    let progress = Progress::new(total, previous.len());
    let append = |path: &Path| {
        std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(path)
            .map_err(io_err(path))
    };
    let sink = Mutex::new(Sink {
        journal: append(&journal)?,
        csv: csv_path.as_deref().map(append).transpose()?,
        results: BTreeMap::new(),
        error: None,
    });
    let work = || {
        branches
            .par_iter()
            .enumerate()
            .filter(|&(b, _)| owns(b))
            .for_each(|(b, fixed)| {
                let done = |i: usize| previous.get(&(b, i)).cloned();
                let emit = |r: PointResult| {
                    // Compare serialized forms: NaN fields make `==` false for equal records.
                    let resumed = previous.get(&(r.branch, r.index)).is_some_and(|p| {
                        serde_json::to_string(p).ok() == serde_json::to_string(&r).ok()
                    });
                    let mut s = sink.lock().expect("sink lock");
                    if !resumed {
                        if let Err(e) = s.record(&r) {
                            s.error.get_or_insert(e.to_string());
                        }
                        progress.point(&r);
                    }
                    s.results.insert((r.branch, r.index), r);
                };
                run_branch(&p.spec, &grid, b, fixed, &done, &emit);
            })
    };
    match o.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.get())
            .build()
            .map_err(|e| CommandError::Failed(e.to_string()))?
            .install(work),
        None => work(),
    }
    progress.finish();
    let sink = sink.into_inner().expect("sink lock");
    if let Some(e) = sink.error {
        return Err(CommandError::Output {
            path: journal.display().to_string(),
            message: e,
        });
    }
    let results: Vec<PointResult> = sink.results.into_values().collect();
    let wrote = match o.shard {
        Some(s) => {
            format!("the journal of shard {s} (combine the shards with `stride merge`)")
        }
        None => {
            write_outputs(
                o.out,
                made,
                &p,
                &grid,
                &results,
                &stamp_command(o.problem.display(), o.out),
            )?;
            "points.csv, points.json, census.md and figures".to_string()
        }
    };
    let wall = start.elapsed().as_secs_f64();
    Ok(summary(o.format, &results, wall, o.out, &wrote))
}

/// The summary a sweep or a merge prints: points, failures, wall time and what was written.
pub fn summary(
    format: Format,
    results: &[PointResult],
    wall: f64,
    out: &Path,
    wrote: &str,
) -> String {
    let failed = results.iter().filter(|r| !r.converged).count();
    match format {
        Format::Json => {
            serde_json::to_string_pretty(&serde_json::json!({
                "points": results.len(),
                "failed": failed,
                "wall_time_s": wall,
                "out": out.display().to_string(),
            }))
            .expect("serializes")
                + "\n"
        }
        Format::Text => format!(
            "{} points ({} failed) in {:.2} s; wrote {wrote} to {}\n",
            results.len(),
            failed,
            wall,
            out.display()
        ),
    }
}

/// Writes the final files of a complete sweep of `p` over `grid` into `out`: `points.csv` and
/// `points.json` (in grid order), the figures and their `README.md`, `census.md`, and
/// `comparison.md` when the grid compares with Tables 3.3/3.4. Every file depends only on the
/// problem, the points and `command` (the `generated by` stamp), never on threads, shards or
/// timing, so the unsharded sweep and `stride merge` write the same bytes through it.
pub fn write_outputs(
    out: &Path,
    made: &Provenance,
    p: &FlatFootProblem,
    grid: &Grid,
    results: &[PointResult],
    command: &str,
) -> Result<(), CommandError> {
    let header = JournalHeader::of(p);
    let mut csv = format!("# generated by `{command}`\n{CSV_HEADER}\n");
    for r in results {
        let _ = writeln!(csv, "{}", csv_row(r));
    }
    write_file(&out.join("points.csv"), &csv)?;
    let json = serde_json::json!({
        "generated_by": command,
        "stride_version": env!("CARGO_PKG_VERSION"),
        "code_version": header.code_version,
        "problem_fingerprint": header.problem_fingerprint,
        "problem": p,
        "grid": { "names": grid.names, "values": grid.values },
        "points": results,
    });
    write_file(
        &out.join("points.json"),
        &(serde_json::to_string_pretty(&json).expect("serializes") + "\n"),
    )?;
    draw_figures(out, made, grid, results, command)?;
    draw_plane(out, made, p, grid, results, command)?;
    write_file(
        &out.join("census.md"),
        &stride::studies::census::census(&p.spec, results, command),
    )?;
    if grid.compare.is_some() {
        let md = stride::studies::thesis_tables::comparison(results, command)
            + "\n"
            + &stride::studies::thesis_tables::conclusions(results);
        write_file(&out.join("comparison.md"), &md)?;
    }
    Ok(())
}

/// For a two-axis sweep, `boundaries.csv` and `plane.svg`: the folds, family ends, stability
/// boundary and heel-off onset in the plane (continuation axis, other axis), from the points
/// ([`stride::studies::boundaries`]). Nothing for other grids or when there is no boundary.
fn draw_plane(
    out: &Path,
    made: &Provenance,
    base: &FlatFootProblem,
    grid: &Grid,
    results: &[PointResult],
    command: &str,
) -> Result<(), CommandError> {
    use stride::studies::boundaries::{boundaries, csv, BoundaryKind};
    let Some(points) = boundaries(results).filter(|b| !b.is_empty()) else {
        return Ok(());
    };
    let [y_name, x_name] = [&grid.names[0], &grid.names[1]];
    write_file(
        &out.join("boundaries.csv"),
        &csv(&points, x_name, y_name, command),
    )?;
    let mut series: Vec<Series> = [
        (BoundaryKind::Fold, SeriesStyle::Triangles),
        (BoundaryKind::TurningPoint, SeriesStyle::OpenMarkers),
        (BoundaryKind::FamilyEnd, SeriesStyle::Diamonds),
        (BoundaryKind::Stability, SeriesStyle::OpenMarkers),
        (BoundaryKind::HeelOffOnset, SeriesStyle::Markers),
    ]
    .into_iter()
    .filter_map(|(kind, style)| {
        let xy: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.kind == kind)
            .map(|p| (p.x, p.y))
            .collect();
        (!xy.is_empty()).then(|| Series::new(kind.label(), xy, style))
    })
    .collect();
    for &kind in &grid.curves {
        series.extend(boundary_curve(
            kind, out, base, grid, results, &points, command,
        )?);
    }
    // The thesis's heel-off onset (Sec. 3.5.3.1) where it gives one, in this plane's axes.
    if x_name == "actuation.k_ft" && y_name == "actuation.ratio" {
        let thesis: Vec<(f64, f64)> = stride::studies::thesis_tables::THESIS_HEEL_OFF_ONSET
            .iter()
            .filter_map(|&(r, k)| k.map(|k| (k, r)))
            .collect();
        let colour = series
            .iter()
            .position(|s| s.name == BoundaryKind::HeelOffOnset.label());
        let overlay = Series::new("thesis: heel-off onset", thesis, SeriesStyle::HollowSquares);
        series.push(match colour {
            Some(i) => overlay.coloured(i),
            None => overlay,
        });
    }
    let path = out.join("plane.svg");
    figures::line_plot(
        &path,
        made,
        &format!(
            "Boundaries in the ({}, {}) plane",
            parameters::lookup(x_name).map_or(x_name.as_str(), |m| m.symbol),
            parameters::lookup(y_name).map_or(y_name.as_str(), |m| m.symbol)
        ),
        &parameters::axis_label(x_name),
        &parameters::axis_label(y_name),
        &series,
    )
    .map_err(|e| CommandError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Offset in the continuation parameter at which the heel-off onset curve is checked against
/// the heel force on both sides (`heel_off_curve.md`).
const HEEL_OFF_SIGN_DELTA: f64 = 1e-3;

/// The `kind` curve of a two-axis sweep ([`stride::studies::boundary_curve`]), written as
/// `fold_curve.csv` or `heel_off_curve.csv` with its comparison against the grid's boundaries
/// (`fold_curve.md`, `heel_off_curve.md`; a fold must lie within a tenth of the grid step of
/// the curve, a heel-off onset within half a step) and returned as a series of `plane.svg`; a
/// warning (and no series) when it cannot be traced.
fn boundary_curve(
    kind: CurveKind,
    out: &Path,
    base: &FlatFootProblem,
    grid: &Grid,
    results: &[PointResult],
    boundaries: &[stride::studies::boundaries::BoundaryPoint],
    command: &str,
) -> Result<Option<Series>, CommandError> {
    use stride::studies::boundary_curve::heel_off::{sign_check_table, sign_checks};
    use stride::studies::boundary_curve::{comparison, csv, from_sweep};
    let (stem, name) = kind.name();
    eprintln!("tracing the {name} by two-parameter continuation");
    let started = std::time::Instant::now();
    match from_sweep(kind, &base.spec, &grid.names, results) {
        Some(Ok(curve)) => {
            write_file(
                &out.join(format!("{stem}.csv")),
                &csv(&curve, &grid.names, command),
            )?;
            let step = grid
                .continuation_values()
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(f64::INFINITY, f64::min);
            let tolerance = match kind {
                CurveKind::Fold => 0.1 * step,
                CurveKind::HeelOffOnset => 0.5 * step,
            };
            let (mut table, _) =
                comparison(kind, &curve, boundaries, &grid.names, tolerance, command);
            if kind == CurveKind::HeelOffOnset {
                let [y_name, x_name] = [&grid.names[0], &grid.names[1]];
                match sign_checks(&base.spec, x_name, y_name, &curve, HEEL_OFF_SIGN_DELTA) {
                    Ok(checks) => {
                        table += &sign_check_table(&checks, [x_name, y_name], HEEL_OFF_SIGN_DELTA)
                    }
                    Err(e) => table += &format!("\nThe heel-force sign check failed: {e}\n"),
                }
            }
            write_file(&out.join(format!("{stem}.md")), &table)?;
            eprintln!(
                "{name}: {} points in {:.1} s, stopped {} (down) and {} (up)",
                curve.points.len(),
                started.elapsed().as_secs_f64(),
                curve.stops[0],
                curve.stops[1]
            );
            let xy = curve.points.iter().map(|p| (p.x, p.y)).collect();
            Ok(Some(Series::new(
                format!("{name} (continuation)"),
                xy,
                SeriesStyle::Line,
            )))
        }
        Some(Err(e)) => {
            eprintln!("warning: no {name}: {e}");
            Ok(None)
        }
        None => {
            eprintln!("warning: no {name}: the sweep shows no such boundary to start from");
            Ok(None)
        }
    }
}

/// The regenerating command of an unsharded run of `problem` into `out`, without `--resume`
/// and `--threads` (which do not change results).
pub fn stamp_command(problem: impl std::fmt::Display, out: &Path) -> String {
    format!("stride sweep {problem} --out {}", out.display())
}

/// Where finished points go: the journal, the unsharded run's progress CSV, and memory.
struct Sink {
    journal: std::fs::File,
    csv: Option<std::fs::File>,
    results: BTreeMap<(usize, usize), PointResult>,
    error: Option<String>,
}

impl Sink {
    /// Appends a point to the journal (and the CSV) and flushes both.
    fn record(&mut self, r: &PointResult) -> std::io::Result<()> {
        let line = serde_json::to_string(r).expect("point serializes");
        writeln!(self.journal, "{line}")?;
        self.journal.flush()?;
        if let Some(csv) = &mut self.csv {
            writeln!(csv, "{}", csv_row(r))?;
            csv.flush()?;
        }
        Ok(())
    }
}

/// Progress: an indicatif bar on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: std::sync::atomic::AtomicUsize,
    failed: std::sync::atomic::AtomicUsize,
}

impl Progress {
    fn new(total: usize, already: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} points, {msg} [{elapsed_precise} elapsed, ETA {eta}]",
                )
                .expect("valid template"),
            );
            b.set_position(already as u64);
            b.set_message("0 failed");
            b
        });
        Progress {
            bar,
            total,
            done: already.into(),
            failed: 0.into(),
        }
    }

    fn point(&self, r: &PointResult) {
        use std::sync::atomic::Ordering::Relaxed;
        let done = self.done.fetch_add(1, Relaxed) + 1;
        let failed =
            self.failed.fetch_add(usize::from(!r.converged), Relaxed) + usize::from(!r.converged);
        match &self.bar {
            Some(b) => {
                b.set_position(done as u64);
                b.set_message(format!("{failed} failed"));
            }
            None => {
                let params: Vec<String> = r
                    .parameters
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect();
                eprintln!(
                    "[{done}/{}] {}: {}",
                    self.total,
                    params.join(", "),
                    if r.converged {
                        "converged"
                    } else {
                        r.status.as_str()
                    }
                );
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

/// Figures of Figs. 3.5 a–c and 3.6 a–b: metrics versus the continuation parameter, one line
/// per branch; heel-off points, unstable points and failed points (at the branch's last value)
/// as three marker series shared by all branches.
fn draw_figures(
    out: &Path,
    made: &Provenance,
    grid: &Grid,
    results: &[PointResult],
    command: &str,
) -> Result<(), CommandError> {
    let x_name = grid.names.last().cloned().unwrap_or_default();
    for quantity in &study::QUANTITIES {
        let series = study::study_series(results, quantity);
        let (title, x_label, y_label) = study::labels(quantity, &x_name, grid.compare.is_some());
        let path = out.join(format!("{}.svg", quantity.0));
        figures::line_plot(&path, made, &title, &x_label, &y_label, &series).map_err(|e| {
            CommandError::Output {
                path: path.display().to_string(),
                message: e.to_string(),
            }
        })?;
    }
    write_file(
        &out.join("README.md"),
        &format!(
            "Generated by `{command}`.\n\nFigures: step_length.svg, step_period.svg, froude.svg (Fig. 3.5 a–c), w_act.svg, cot.svg (Fig. 3.6 a–b). Data: points.csv, points.json; census.md (failures by cause, settled points, first postures by r·K_ft). A two-axis grid also gets plane.svg and boundaries.csv (folds, family ends, stability boundary, heel-off onset), and with `curves = [\"fold\", \"heel_off_onset\"]` fold_curve.csv and heel_off_curve.csv (those boundaries by two-parameter continuation) with fold_curve.md and heel_off_curve.md (the curves against the grid's boundaries).\n{}",
            ignored_note(out, command)
        ),
    )
}

/// For a results folder whose `.gitignore` keeps some outputs out of the repository: which
/// ones, and how to get them back (empty otherwise).
fn ignored_note(out: &Path, command: &str) -> String {
    let Ok(text) = std::fs::read_to_string(out.join(".gitignore")) else {
        return String::new();
    };
    let names: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    if names.is_empty() {
        return String::new();
    }
    format!(
        "\nNot in the repository (this folder's `.gitignore`): {}. `{command}` writes them again.\n",
        names.join(", ")
    )
}
