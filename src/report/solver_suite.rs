//! The solver suite's report: the Markdown table of every (problem, solver) with its verdict,
//! the summary per solver, the targets computed from the records, the Dolan–Moré
//! performance profiles (CPU time and iterations) as SVG + PNG, and `suite.json`
//! ([`write_report`] writes them all from a folder of records).

use super::figures::{line_plot, FigureError, Provenance, Series, SeriesStyle};
use super::{json_text, write_text, ReportError};
use crate::solver_suite::record::{self, RunLog};
use crate::solver_suite::verdict::{self, Cost, Judged};
use crate::solver_suite::{SuiteProblem, SuiteSolver};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use stride_solvers::performance_profile::{geometric_mean_ratio, Profile};

/// Target: the IPM at least this many times faster than IPOPT on ref_T1.5 trap N = 40.
pub const TARGET_REFERENCE_SPEEDUP: f64 = 3.0;
/// Target: the IPM's geometric-mean speed-up over IPOPT across the five-link combinations.
pub const TARGET_GEOMEAN_SPEEDUP: f64 = 2.0;
/// Target: the whole suite (every problem, every solver, K = 3) within this wall time \[s\].
pub const TARGET_SUITE_WALL_S: f64 = 900.0;
/// The repeat count the wall-time target is stated for.
pub const TARGET_REPEAT: usize = 3;

/// What the report is made from.
pub struct SuiteData<'a> {
    /// Problems, in order.
    pub problems: &'a [SuiteProblem],
    /// Solvers, in order.
    pub solvers: &'a [SuiteSolver],
    /// Every record with its verdict.
    pub judged: &'a [Judged],
    /// The runs that made the records.
    pub runs: &'a [RunLog],
}

impl SuiteData<'_> {
    fn find(&self, p: &SuiteProblem, s: SuiteSolver) -> Option<&Judged> {
        self.judged
            .iter()
            .find(|j| j.record.problem == p.name() && j.record.solver == s.name())
    }

    /// The CPU medians of `s` on the problems of `family` where it succeeded (`None` where it
    /// failed or has no record).
    fn successful_times(&self, family: &[SuiteProblem], s: SuiteSolver) -> Vec<Option<f64>> {
        family
            .iter()
            .map(|p| {
                self.find(p, s)
                    .filter(|j| j.verdict.success())
                    .and_then(|j| j.record.cpu_median_s())
            })
            .collect()
    }
}

fn cell(j: Option<&Judged>, why_not: Option<&str>) -> String {
    match (j, why_not) {
        (_, Some(_)) => "n/a".into(),
        (None, None) => "—".into(),
        (Some(j), None) => {
            let r = &j.record;
            let mark = if j.verdict.success() { "✓" } else { "✗" };
            let t = r
                .cpu_median_s()
                .map_or("—".into(), |t| format!("{}", Seconds(t)));
            let it = r.iterations.map_or("—".into(), |k| k.to_string());
            format!("{mark} {t} ({it})")
        }
    }
}

/// Seconds with three significant digits.
struct Seconds(f64);

impl std::fmt::Display for Seconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.0;
        if t >= 100.0 {
            write!(f, "{t:.0} s")
        } else if t >= 10.0 {
            write!(f, "{t:.1} s")
        } else if t >= 1.0 {
            write!(f, "{t:.2} s")
        } else if t >= 0.01 {
            write!(f, "{:.0} ms", t * 1e3)
        } else if t >= 0.001 {
            write!(f, "{:.1} ms", t * 1e3)
        } else {
            write!(f, "{:.2} ms", t * 1e3)
        }
    }
}

fn met(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**missed**"
    }
}

/// The Markdown report.
pub fn markdown(d: &SuiteData<'_>, command: &str, figures: &[PathBuf]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Solver suite\n");
    let _ = writeln!(
        s,
        "Made by `{command}` from the records under `records/` (one JSON file per problem and \
         solver); `stride bench-solvers --report-only --out DIR` rewrites this file and the \
         profiles from them.\n"
    );
    if let Some(r) = d.judged.first() {
        let m = &r.record.machine;
        let _ =
            writeln!(
            s,
            "Machine: {} ({} logical CPUs, {}). Every solve ran pinned to one core, one thread; \
             times are the median CPU time of the solving thread over the timed repeats (the \
             records also hold wall times and their spread). A solve counts only when it \
             converges, meets the problem's violation tolerance, and its objective agrees with \
             the best known value to {:.0e} relative, or is a published or cross-start-verified \
             other local minimum; anything else is a failure and an infinite cost in the profiles. \
             IPOPT's times are those of its CasADi peer: IPOPT itself plus CasADi's evaluation of \
             the functions and derivatives (its SX virtual machine), called from Python; on the \
             small HS problems that overhead dominates.\n",
            m.cpu, m.cpus, m.os, verdict::TOL_OBJECTIVE
        );
    }
    targets(&mut s, d);
    summary(&mut s, d);
    if !figures.is_empty() {
        let _ = writeln!(s, "## Performance profiles\n");
        let covered = verdict::profiled(d.problems, d.solvers);
        let _ = writeln!(
            s,
            "ρ(τ): the fraction of the {} problems to which every solver applies (problems \
             without a KKT point left out) that a solver solves within τ × the best solver's cost. \
             ρ at log₂ τ = 0 is the fraction it wins; its right end the fraction it solves.\n",
            covered.len()
        );
        for f in figures {
            let name = f
                .file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into());
            let _ = writeln!(s, "![{name}]({name})\n");
        }
    }
    let _ = writeln!(s, "## Every problem\n");
    let _ = writeln!(
        s,
        "Cells: ✓ success or ✗ failure, CPU time (iterations); n/a where the solver does not \
         apply; — where there is no record.\n"
    );
    let mut header = "| problem | best known |".to_string();
    let mut rule = "|---|---|".to_string();
    for sv in d.solvers {
        let _ = write!(header, " {} |", sv.name());
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{header}\n{rule}");
    for p in d.problems {
        let best = d
            .judged
            .iter()
            .find(|j| j.record.problem == p.name())
            .and_then(|j| j.best)
            .map_or("—".into(), |b| format!("{b:.10}"));
        let _ = write!(s, "| {p} | {best} |");
        for &sv in d.solvers {
            let _ = write!(s, " {} |", cell(d.find(p, sv), sv.applies_to(p).err()));
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "\n## Failures and other minima\n");
    let mut any = false;
    for p in d.problems {
        for &sv in d.solvers {
            let Some(j) = d.find(p, sv) else { continue };
            if j.verdict.success() && j.verdict == verdict::Verdict::Solved {
                continue;
            }
            if matches!(j.verdict, verdict::Verdict::Refused) {
                continue;
            }
            any = true;
            let _ = writeln!(
                s,
                "- {p}, {}: {} (status: {}){}",
                sv.name(),
                j.verdict,
                j.record.status,
                j.record
                    .note
                    .as_ref()
                    .map_or(String::new(), |n| format!("; {n}"))
            );
        }
    }
    if !any {
        let _ = writeln!(s, "None.");
    }
    let mut not_applicable: Vec<String> = Vec::new();
    for p in d.problems {
        for &sv in d.solvers {
            if let Err(why) = sv.applies_to(p) {
                let line = format!("- {} on {}: {why}", sv.name(), p.family());
                if !not_applicable.contains(&line) {
                    not_applicable.push(line);
                }
            }
        }
    }
    if !not_applicable.is_empty() {
        let _ = writeln!(s, "\nWhere a solver does not apply:\n");
        for l in not_applicable {
            let _ = writeln!(s, "{l}");
        }
    }
    s
}

fn summary(s: &mut String, d: &SuiteData<'_>) {
    let _ = writeln!(s, "## Per solver\n");
    let _ = writeln!(
        s,
        "| solver | records | successes | failures | wins ρ(1) | solved ρ(∞) | total CPU time |\n|---|---|---|---|---|---|---|"
    );
    let covered = verdict::profiled(d.problems, d.solvers);
    let prof = verdict::profiles(&covered, d.solvers, d.judged, Cost::CpuTime);
    for (i, &sv) in d.solvers.iter().enumerate() {
        let mine: Vec<&Judged> = d
            .judged
            .iter()
            .filter(|j| j.record.solver == sv.name())
            .collect();
        let ok = mine.iter().filter(|j| j.verdict.success()).count();
        let total: f64 = mine
            .iter()
            .map(|j| j.record.cpu_times_s.iter().sum::<f64>())
            .sum();
        let (wins, solved) =
            prof.as_ref()
                .map_or(("—".into(), "—".into()), |p: &Vec<Profile>| {
                    (
                        format!("{:.2}", p[i].at(1.0)),
                        format!("{:.2}", p[i].solved),
                    )
                });
        let _ = writeln!(
            s,
            "| {} | {} | {ok} | {} | {wins} | {solved} | {} |",
            sv.name(),
            mine.len(),
            mine.len() - ok,
            Seconds(total)
        );
    }
    let _ = writeln!(s);
}

fn targets(s: &mut String, d: &SuiteData<'_>) {
    let _ = writeln!(s, "## Targets\n");
    let five: Vec<SuiteProblem> = crate::solver_suite::problems::five_link();
    let have = |sv| d.solvers.contains(&sv);
    let with_five_link = five.iter().all(|p| d.problems.contains(p));
    if with_five_link && have(SuiteSolver::Ipm) && have(SuiteSolver::Ipopt) {
        speed_targets(s, d, &five);
    }
    wall_time_target(s, d);
    let _ = writeln!(s);
}

/// The IPM against IPOPT on the five-link combinations `five`: the reference case, how many
/// converge, and the geometric-mean speed-up.
fn speed_targets(s: &mut String, d: &SuiteData<'_>, five: &[SuiteProblem]) {
    // The speed targets are for one solve at a time: with several jobs the solves slow each
    // other down (they share the machine's caches and memory bandwidth).
    let jobs = d.runs.iter().map(|r| r.jobs).max().unwrap_or(1);
    let speed_verdict = |ok: bool| {
        if jobs == 1 {
            met(ok).to_string()
        } else {
            format!("not judged here ({jobs} solves ran at once; the target is for one at a time, `--jobs 1`)")
        }
    };
    let reference = SuiteProblem::FiveLink {
        case: crate::solver_suite::FiveLinkCase::Reference,
        scheme: crate::planning::Scheme::Trap,
        nodes: 40,
    };
    let t = |sv| {
        d.find(&reference, sv)
            .filter(|j| j.verdict.success())
            .and_then(|j| j.record.cpu_median_s())
    };
    match (t(SuiteSolver::Ipm), t(SuiteSolver::Ipopt)) {
        (Some(a), Some(b)) => {
            let _ = writeln!(
                s,
                "- IPM on ref_T1.5 trap N = 40: {} against IPOPT's {}, {:.2}× faster (target ≥ {TARGET_REFERENCE_SPEEDUP}× at the same objective): {}.",
                Seconds(a),
                Seconds(b),
                b / a,
                speed_verdict(b / a >= TARGET_REFERENCE_SPEEDUP)
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "- IPM on ref_T1.5 trap N = 40: no successful pair of records: **missed**."
            );
        }
    }
    let ipm = d.successful_times(five, SuiteSolver::Ipm);
    let ipopt = d.successful_times(five, SuiteSolver::Ipopt);
    let converged_times = |sv| -> Vec<Option<f64>> {
        five.iter()
            .map(|p| {
                d.find(p, sv)
                    .filter(|j| j.record.converged)
                    .and_then(|j| j.record.cpu_median_s())
            })
            .collect()
    };
    let (ipm_c, ipopt_c) = (
        converged_times(SuiteSolver::Ipm),
        converged_times(SuiteSolver::Ipopt),
    );
    let converged = ipm_c.iter().filter(|t| t.is_some()).count();
    let counted = ipm.iter().filter(|t| t.is_some()).count();
    let _ = writeln!(
        s,
        "- IPM converges on {converged} of {} five-link combinations (target: all): {}; {counted} of them are successes (at the best known objective or a verified other minimum).",
        five.len(),
        met(converged == five.len())
    );
    let pairs = |a: &[Option<f64>], b: &[Option<f64>]| {
        a.iter()
            .zip(b)
            .filter(|(x, y)| x.is_some() && y.is_some())
            .count()
    };
    match geometric_mean_ratio(&ipopt_c, &ipm_c) {
        Some(g) => {
            let n = pairs(&ipm_c, &ipopt_c);
            let _ = writeln!(
                s,
                "- Geometric-mean CPU-time ratio IPOPT / IPM over the {n} five-link combinations where both converge (whichever minimum): {g:.2}× (target ≥ {TARGET_GEOMEAN_SPEEDUP}× over all {}): {}.",
                five.len(),
                speed_verdict(g >= TARGET_GEOMEAN_SPEEDUP && n == five.len())
            );
        }
        None => {
            let _ = writeln!(
                s,
                "- Geometric-mean ratio: no five-link combination where both converge: **missed**."
            );
        }
    }
    if let Some(g) = geometric_mean_ratio(&ipopt, &ipm) {
        let _ = writeln!(
            s,
            "- The same over the {} combinations both solve (same objective to {:.0e}, or a verified other minimum): {g:.2}×.",
            pairs(&ipm, &ipopt),
            verdict::TOL_OBJECTIVE
        );
    }
}

/// The whole suite's wall time against its target (judged only for the whole suite at the
/// target's repeat count).
fn wall_time_target(s: &mut String, d: &SuiteData<'_>) {
    let full: Vec<&RunLog> = d.runs.iter().collect();
    let whole_suite = crate::solver_suite::Suite::All
        .problems()
        .iter()
        .all(|p| d.problems.contains(p));
    if !full.is_empty() {
        let wall: f64 = full.iter().map(|r| r.wall_s).sum();
        let tasks: usize = full.iter().map(|r| r.tasks_run).sum();
        let repeats: Vec<usize> = full.iter().map(|r| r.repeat).collect();
        let k_ok = repeats.iter().all(|&k| k == TARGET_REPEAT);
        let jobs = full.iter().map(|r| r.jobs).max().unwrap_or(1);
        let _ = writeln!(
            s,
            "- Suite wall time: {:.1} min for {tasks} records in {} run(s) with repeat {} on {jobs} parallel job(s) (target ≤ {:.0} min with K = {TARGET_REPEAT} on 2 cores){}.",
            wall / 60.0,
            full.len(),
            repeats
                .iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            TARGET_SUITE_WALL_S / 60.0,
            if k_ok && whole_suite && d.judged.len() >= tasks {
                format!(": {}", met(wall <= TARGET_SUITE_WALL_S))
            } else {
                " (not judged: not the whole suite, or another repeat count)".into()
            }
        );
    }
}

/// Writes the time and iteration profiles into `dir` (`profile_time.svg`,
/// `profile_iterations.svg`, each with a PNG beside it); returns the SVG paths (none when no
/// problem is covered by every solver).
pub fn write_profiles(
    dir: &Path,
    made: &Provenance,
    d: &SuiteData<'_>,
) -> Result<Vec<PathBuf>, FigureError> {
    let covered = verdict::profiled(d.problems, d.solvers);
    let mut written = Vec::new();
    for (cost, file, what) in [
        (Cost::CpuTime, "profile_time.svg", "CPU time"),
        (Cost::Iterations, "profile_iterations.svg", "iterations"),
    ] {
        let Some(profiles) = verdict::profiles(&covered, d.solvers, d.judged, cost) else {
            continue;
        };
        let tau_max = profiles
            .iter()
            .flat_map(|p| p.steps.iter().map(|(t, _)| *t))
            .fold(2.0_f64, f64::max);
        let right = tau_max.log2() * 1.05 + 0.05;
        let series: Vec<Series> = profiles
            .iter()
            .zip(d.solvers)
            .map(|(p, sv)| Series::new(sv.name(), staircase(p, right), SeriesStyle::Line))
            .collect();
        let path = dir.join(file);
        line_plot(
            &path,
            made,
            &format!("Performance profile by {what} ({} problems)", covered.len()),
            &format!("log₂ τ, τ = {what} / best solver's {what} [–]"),
            "fraction of problems solved ρ(τ) [–]",
            &series,
        )?;
        written.push(path);
    }
    Ok(written)
}

/// Judges every record under `dir` (of `problems` and `solvers`) and writes `suite.md`,
/// `suite.json` and the profiles there; `command` is named in `suite.md`. Returns the judged
/// records and the path of `suite.md`.
pub fn write_report(
    dir: &Path,
    made: &Provenance,
    problems: &[SuiteProblem],
    solvers: &[SuiteSolver],
    command: &str,
) -> Result<(Vec<Judged>, PathBuf), ReportError> {
    let failed = |e: record::RecordError| ReportError::Failed(e.to_string());
    let records = record::read_all(dir).map_err(failed)?;
    let cross = record::read_cross_starts(dir).map_err(failed)?;
    let runs = record::read_runs(dir).map_err(failed)?;
    let judged: Vec<Judged> = problems
        .iter()
        .flat_map(|p| verdict::judge(p, &records, &cross))
        .filter(|j| solvers.iter().any(|s| s.name() == j.record.solver))
        .collect();
    let data = SuiteData {
        problems,
        solvers,
        judged: &judged,
        runs: &runs,
    };
    let figures =
        write_profiles(dir, made, &data).map_err(|e| ReportError::Failed(e.to_string()))?;
    let path = dir.join("suite.md");
    write_text(&path, &markdown(&data, command, &figures))?;
    // Each record with its verdict and the summary of its times.
    let rows: Vec<serde_json::Value> = judged
        .iter()
        .map(|j| {
            let mut v = serde_json::to_value(j).expect("serialises");
            let r = &j.record;
            v["success"] = j.verdict.success().into();
            v["wall_median_s"] = r.wall_median_s().into();
            v["wall_spread_s"] = r.wall_spread_s().into();
            v["cpu_median_s"] = r.cpu_median_s().into();
            v
        })
        .collect();
    let json = serde_json::json!({ "records": rows, "cross_starts": cross, "runs": runs });
    write_text(&dir.join("suite.json"), &json_text(&json))?;
    Ok((judged, path))
}

/// The step function of `p` as a polyline from `log₂ τ = 0` to `right`.
fn staircase(p: &Profile, right: f64) -> Vec<(f64, f64)> {
    let mut pts = vec![(0.0, 0.0)];
    let mut level = 0.0;
    for &(tau, rho) in &p.steps {
        let x = tau.log2();
        pts.push((x, level));
        pts.push((x, rho));
        level = rho;
    }
    pts.push((right, level));
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_staircase_rises_at_each_jump() {
        let p = Profile {
            steps: vec![(1.0, 0.5), (4.0, 1.0)],
            solved: 1.0,
        };
        let s = staircase(&p, 3.0);
        assert_eq!(
            s,
            vec![
                (0.0, 0.0),
                (0.0, 0.0),
                (0.0, 0.5),
                (2.0, 0.5),
                (2.0, 1.0),
                (3.0, 1.0)
            ]
        );
    }
}
