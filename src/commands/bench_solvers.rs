//! `stride bench-solvers`: the solver suite ([`stride::solver_suite`]) as one command.
//!
//! Every (problem, solver) runs in a child process of its own, pinned to one core
//! (`taskset`, where available) with one thread, `--jobs` at a time: our solvers through the
//! hidden `stride bench-solve`, IPOPT through the CasADi peer in `benches/peers/` (its own
//! virtual environment, set up on first use; never a dependency of the build). A child that
//! outlives its deadline is killed and recorded as a failure. Each finished record is one file,
//! so an interrupted run resumes where it stopped and shards (`--shard K/N`) merge by copying
//! (`--merge`). The report (`suite.md`, `suite.json`, profiles;
//! [`stride::report::solver_suite`]) is rewritten from the records at the end of every run.

use super::CommandError;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use stride::report::figures::Provenance;
use stride::report::solver_suite::write_report;
use stride::solver_suite::record::{self, CrossStart, Record, RunLog};
use stride::solver_suite::verdict::{self, Verdict};
use stride::solver_suite::{run, shard, tasks, Shard, Suite, SuiteProblem, SuiteSolver, Task};

/// Options of `stride bench-solvers`.
pub struct BenchOptions<'a> {
    /// Problem family.
    pub suite: Suite,
    /// Solvers, in table order.
    pub solvers: &'a [SuiteSolver],
    /// Only problems whose name starts with one of these.
    pub only: &'a [String],
    /// Timed solves per record.
    pub repeat: usize,
    /// Output folder.
    pub out: &'a Path,
    /// Parallel child processes.
    pub jobs: usize,
    /// A solve longer than this is a failure \[s\].
    pub time_limit_s: f64,
    /// This shard only.
    pub shard: Option<Shard>,
    /// Shard folders to merge into `out` first.
    pub merge: &'a [PathBuf],
    /// Rewrite the report only.
    pub report_only: bool,
    /// Cross-start the records at a different objective.
    pub cross_check: bool,
    /// The IPOPT peer's folder (`benches/peers`).
    pub peers: &'a Path,
    /// The command line, for the report.
    pub command: &'a str,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

/// Runs the suite and writes the report; returns the summary line.
pub fn run(o: &BenchOptions<'_>) -> Result<String, CommandError> {
    if o.repeat == 0 {
        return Err(CommandError::Input("--repeat must be at least 1".into()));
    }
    if o.time_limit_s.is_nan() || o.time_limit_s <= 0.0 {
        return Err(CommandError::Input("--time-limit must be positive".into()));
    }
    if o.jobs == 0 {
        return Err(CommandError::Input("--jobs must be at least 1".into()));
    }
    let runs_solves = !o.report_only && o.merge.is_empty();
    if let Some(s) = o
        .solvers
        .iter()
        .find(|s| **s == SuiteSolver::Ripopt && !s.in_process() && (runs_solves || o.cross_check))
    {
        return Err(CommandError::Input(format!(
            "--solvers {}: this stride was built without the `ripopt` feature (cargo build --release --features ripopt); a build without it can still --merge and --report-only ripopt records",
            s.name()
        )));
    }
    let failed = |e: record::RecordError| CommandError::Failed(e.to_string());
    if !o.merge.is_empty() {
        let n = record::merge(o.merge, o.out).map_err(failed)?;
        eprintln!("bench-solvers: merged {n} records into {}", o.out.display());
    }
    let problems: Vec<SuiteProblem> = o
        .suite
        .problems()
        .into_iter()
        .filter(|p| o.only.is_empty() || o.only.iter().any(|x| p.name().starts_with(x.as_str())))
        .collect();
    if problems.is_empty() {
        return Err(CommandError::Input(format!(
            "--only {}: no problem of the suite matches",
            o.only.join(", ")
        )));
    }
    let mut all = tasks(&problems, o.solvers);
    if let Some(s) = o.shard {
        all = shard(all, s);
    }
    let mut ran = 0;
    if runs_solves {
        let pending: Vec<Task> = all
            .iter()
            .filter(|t| !record::path(o.out, &t.problem, t.solver).exists())
            .cloned()
            .collect();
        let skipped = all.len() - pending.len();
        if skipped > 0 {
            eprintln!(
                "bench-solvers: {skipped} records already in {}, kept",
                o.out.display()
            );
        }
        if pending.iter().any(|t| t.solver == SuiteSolver::Ipopt) {
            ensure_peer(o.peers)?;
        }
        let clock = Instant::now();
        run_pool(&pending, o)?;
        ran = pending.len();
        record::append_run(
            o.out,
            RunLog {
                tasks_run: ran,
                wall_s: clock.elapsed().as_secs_f64(),
                repeat: o.repeat,
                jobs: o.jobs,
                shard: o.shard.map(|s| s.to_string()),
                command: o.command.into(),
            },
        )
        .map_err(failed)?;
    }
    if o.cross_check {
        cross_check(&problems, o)?;
    }
    let (judged, written) = write_report(o.out, o.made, &problems, o.solvers, o.command)?;
    let ok = judged.iter().filter(|j| j.verdict.success()).count();
    Ok(format!(
        "{} records ({ran} computed now), {ok} successes; report {}\n",
        judged.len(),
        written.display()
    ))
}

fn write(path: &Path, text: &str) -> Result<(), CommandError> {
    std::fs::write(path, text).map_err(|e| CommandError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Runs `pending` on `o.jobs` workers, each pinned to its own core, with a progress bar.
fn run_pool(pending: &[Task], o: &BenchOptions<'_>) -> Result<(), CommandError> {
    let bar = progress_bar(pending.len() as u64);
    let queue = Mutex::new(pending.iter());
    let errors = Mutex::new(Vec::new());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|scope| {
        for worker in 0..o.jobs.min(pending.len().max(1)) {
            let (queue, errors, bar) = (&queue, &errors, &bar);
            let say = move |line: String| {
                if bar.is_hidden() {
                    eprintln!("bench-solvers: {line}");
                } else {
                    bar.println(line);
                }
            };
            scope.spawn(move || loop {
                let Some(task) = queue.lock().expect("queue").next() else {
                    break;
                };
                bar.set_message(format!("{} {}", task.solver.name(), task.problem));
                match run_task(task, worker % cores, o) {
                    Ok(r) => {
                        let t = r.cpu_median_s().unwrap_or(f64::NAN);
                        say(format!(
                            "{} {}: {} ({t:.3} s CPU)",
                            task.solver.name(),
                            task.problem,
                            r.status
                        ));
                    }
                    Err(e) => {
                        say(format!(
                            "{} {}: could not run: {e} (no record written; a resumed run retries)",
                            task.solver.name(),
                            task.problem
                        ));
                        errors.lock().expect("errors").push(e)
                    }
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    let errors = errors.into_inner().expect("errors");
    match errors.into_iter().next() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// A bar over `len` records on a terminal (hidden otherwise: then each record is a line).
fn progress_bar(len: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} records, {msg} [{elapsed_precise} elapsed, ETA {eta}]",
        )
        .expect("valid template"),
    );
    b
}

/// The environment of a child: one thread everywhere.
fn single_threaded(cmd: &mut Command) -> &mut Command {
    for k in [
        "RAYON_NUM_THREADS",
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
    ] {
        cmd.env(k, "1");
    }
    cmd
}

/// `program args…` pinned to `core` where `taskset` exists.
fn pinned(core: usize, program: &Path, args: &[String]) -> Command {
    let taskset = Path::new("/usr/bin/taskset");
    let mut cmd = if taskset.exists() {
        let mut c = Command::new(taskset);
        c.arg("-c").arg(core.to_string()).arg(program);
        c
    } else {
        Command::new(program)
    };
    cmd.args(args);
    single_threaded(&mut cmd);
    cmd
}

/// Seconds a child may spend outside its timed solves (building the problem: the design NLP
/// solves a limit cycle first, the peer builds its CasADi graph).
const BUILD_ALLOWANCE_S: f64 = 60.0;

/// Runs `cmd` until it exits or its deadline passes (then kills it): `time_limit_s` per
/// solve it may still start plus [`BUILD_ALLOWANCE_S`], where the solves a child has finished
/// are counted from the number it writes to `progress` (if it does). `Ok(true)` on success,
/// `Ok(false)` when killed, the exit status and stderr as `Err` otherwise.
fn run_with_deadline(
    mut cmd: Command,
    time_limit_s: f64,
    progress: Option<&Path>,
) -> Result<bool, String> {
    let err_file = tempfile_path("stderr");
    let stderr = std::fs::File::create(&err_file).map_err(|e| e.to_string())?;
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(|e| format!("cannot start {cmd:?}: {e}"))?;
    let clock = Instant::now();
    let result = loop {
        match child.try_wait().map_err(|e| e.to_string())? {
            Some(status) if status.success() => break Ok(true),
            Some(status) => {
                let text = std::fs::read_to_string(&err_file).unwrap_or_default();
                break Err(format!("{status}: {}", text.trim()));
            }
            None if clock.elapsed().as_secs_f64() > {
                let done: f64 = progress
                    .and_then(|p| std::fs::read_to_string(p).ok())
                    .and_then(|t| t.trim().parse().ok())
                    .unwrap_or(0.0);
                (done + 1.0) * time_limit_s + BUILD_ALLOWANCE_S
            } =>
            {
                let _ = child.kill();
                let _ = child.wait();
                break Ok(false);
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    let _ = std::fs::remove_file(&err_file);
    result
}

/// A fresh path in the temporary folder.
fn tempfile_path(what: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    std::env::temp_dir().join(format!(
        "stride-bench-{}-{}.{what}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ))
}

/// Runs one task on `core` and writes its record (and end point).
fn run_task(task: &Task, core: usize, o: &BenchOptions<'_>) -> Result<Record, CommandError> {
    let path = record::path(o.out, &task.problem, task.solver);
    let solution = record::solution_path(o.out, &task.problem, task.solver);
    if let Some(dir) = solution.parent() {
        std::fs::create_dir_all(dir).map_err(|e| CommandError::Output {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
    }
    let clock = Instant::now();
    let outcome = if task.solver == SuiteSolver::Ipopt {
        let tmp = tempfile_path("json");
        let cmd = peer_command(task, core, o, &tmp, &solution, None)?;
        // The peer reports no progress: all its repeats within one deadline.
        let done = run_with_deadline(cmd, o.time_limit_s * o.repeat as f64, None)
            .map_err(CommandError::Failed)?;
        let r = done.then(|| peer_record(&task.problem, &tmp)).transpose()?;
        let _ = std::fs::remove_file(&tmp);
        r
    } else {
        let (exe, args) = bench_solve(task, o.repeat, o.time_limit_s, &path, &solution)?;
        let progress = path.with_extension("progress");
        let done = run_with_deadline(pinned(core, &exe, &args), o.time_limit_s, Some(&progress))
            .map_err(CommandError::Failed)?;
        let _ = std::fs::remove_file(&progress);
        done.then(|| record::read(&path))
            .transpose()
            .map_err(|e| CommandError::Failed(e.to_string()))?
    };
    let r = match outcome {
        Some(r) => r,
        None => Record::failed(
            &task.problem,
            task.solver,
            format!(
                "killed after {:.0} s (time limit {} s per solve)",
                clock.elapsed().as_secs_f64(),
                o.time_limit_s
            ),
            clock.elapsed().as_secs_f64(),
        ),
    };
    record::write(&path, &r).map_err(|e| CommandError::Failed(e.to_string()))?;
    Ok(r)
}

/// This program and the arguments of `stride bench-solve` for `task`.
fn bench_solve(
    task: &Task,
    repeat: usize,
    time_limit_s: f64,
    record: &Path,
    solution: &Path,
) -> Result<(PathBuf, Vec<String>), CommandError> {
    let exe = std::env::current_exe().map_err(|e| CommandError::Failed(e.to_string()))?;
    let args = vec![
        "bench-solve".to_string(),
        "--problem".into(),
        task.problem.name(),
        "--solver".into(),
        task.solver.name().into(),
        "--repeat".into(),
        repeat.to_string(),
        "--time-limit".into(),
        time_limit_s.to_string(),
        "--record".into(),
        record.display().to_string(),
        "--solution".into(),
        solution.display().to_string(),
    ];
    Ok((exe, args))
}

/// The peer's Python (its virtual environment).
fn peer_python(peers: &Path) -> PathBuf {
    peers
        .join("five_link_ipopt")
        .join(".venv")
        .join("bin")
        .join("python")
}

/// Sets up the peer's virtual environment if it is missing.
fn ensure_peer(peers: &Path) -> Result<(), CommandError> {
    if peer_python(peers).exists() {
        return Ok(());
    }
    let setup = peers.join("five_link_ipopt").join("setup.sh");
    if !setup.exists() {
        return Err(CommandError::Input(format!(
            "--solvers ipopt needs the CasADi peer: {} not found (run from the repository root or pass --peers DIR)",
            setup.display()
        )));
    }
    eprintln!(
        "bench-solvers: setting up the IPOPT peer ({})",
        setup.display()
    );
    let status = Command::new("bash")
        .arg(&setup)
        .status()
        .map_err(|e| CommandError::Failed(format!("{}: {e}", setup.display())))?;
    if !status.success() {
        return Err(CommandError::Failed(format!(
            "{} failed ({status})",
            setup.display()
        )));
    }
    Ok(())
}

/// The peer's command for `task`: the five-link script or the HS script, `--repeat`, JSON to
/// `json`, its end point to `solution`, from `x0` if given.
fn peer_command(
    task: &Task,
    core: usize,
    o: &BenchOptions<'_>,
    json: &Path,
    solution: &Path,
    x0: Option<&Path>,
) -> Result<Command, CommandError> {
    let mut args: Vec<String> = match &task.problem {
        SuiteProblem::FiveLink {
            case,
            scheme,
            nodes,
        } => vec![
            o.peers
                .join("five_link_ipopt")
                .join("five_link_ipopt.py")
                .display()
                .to_string(),
            "--case".into(),
            case.name().into(),
            "--scheme".into(),
            scheme.name().into(),
            "--nodes".into(),
            nodes.to_string(),
        ],
        SuiteProblem::Hs(name) => vec![
            o.peers.join("hs_ipopt.py").display().to_string(),
            "--problem".into(),
            name.to_string(),
        ],
        p => return Err(CommandError::Input(format!("ipopt does not apply to {p}"))),
    };
    let repeat = if x0.is_some() { 1 } else { o.repeat };
    args.extend([
        "--repeat".into(),
        repeat.to_string(),
        "--json-out".into(),
        json.display().to_string(),
        "--solution-out".into(),
        solution.display().to_string(),
    ]);
    if let Some(x0) = x0 {
        args.extend(["--x0".into(), x0.display().to_string()]);
    }
    Ok(pinned(core, &peer_python(o.peers), &args))
}

/// The peer's JSON as a record.
fn peer_record(problem: &SuiteProblem, json: &Path) -> Result<Record, CommandError> {
    let text = std::fs::read_to_string(json)
        .map_err(|e| CommandError::Failed(format!("{}: {e}", json.display())))?;
    // Python's json writes NaN and ±Infinity, which strict JSON has not: read them as null.
    let text = text
        .replace("-Infinity", "null")
        .replace("Infinity", "null")
        .replace("NaN", "null");
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CommandError::Failed(format!("{}: {e}", json.display())))?;
    let v = if let Some(a) = v.as_array() {
        a.first().cloned().unwrap_or_default()
    } else {
        v
    };
    let f = |k: &str| v.get(k).and_then(|x| x.as_f64());
    let list = |k: &str| -> Vec<f64> {
        v.get(k).and_then(|x| x.as_array()).map_or(Vec::new(), |a| {
            a.iter().filter_map(|x| x.as_f64()).collect()
        })
    };
    let violation = match (f("max_constraint_violation"), f("max_bound_violation")) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    let mut versions = record::stride_version();
    if let Some(m) = v.get("versions").and_then(|x| x.as_object()) {
        for (k, x) in m {
            versions.insert(k.clone(), x.as_str().unwrap_or("?").to_string());
        }
    }
    let mut split = std::collections::BTreeMap::new();
    if let Some(e) = f("ipopt_eval_time_s_last") {
        split.insert("evaluation".to_string(), e);
    }
    Ok(Record {
        problem: problem.name(),
        solver: SuiteSolver::Ipopt.name().into(),
        status: v
            .get("status")
            .and_then(|x| x.as_str())
            .unwrap_or("?")
            .to_string(),
        converged: v.get("success").and_then(|x| x.as_bool()).unwrap_or(false),
        iterations: v
            .get("iterations")
            .and_then(|x| x.as_u64())
            .map(|k| k as usize),
        objective: f("objective"),
        max_violation: violation,
        stationarity: f("kkt_stationarity_inf"),
        size: match (v.get("n_vars"), v.get("n_rows")) {
            (Some(a), Some(b)) => a
                .as_u64()
                .zip(b.as_u64())
                .map(|(a, b)| (a as usize, b as usize)),
            _ => None,
        },
        wall_times_s: list("solve_times_s"),
        cpu_times_s: list("solve_cpu_times_s"),
        time_split_s: split,
        note: None,
        machine: record::Machine::here(),
        versions,
    })
}

/// For every record at a different objective, one untimed solve by the solver that found the
/// best value, started at the record's end point.
fn cross_check(problems: &[SuiteProblem], o: &BenchOptions<'_>) -> Result<(), CommandError> {
    let failed = |e: record::RecordError| CommandError::Failed(e.to_string());
    let records: Vec<Record> = record::read_all(o.out)
        .map_err(failed)?
        .into_iter()
        .filter(|r| o.solvers.iter().any(|s| s.name() == r.solver))
        .collect();
    for p in problems {
        let judged = verdict::judge(p, &records, &[]);
        let Some(best) = judged
            .iter()
            .filter(|j| j.verdict == Verdict::Solved)
            .min_by(|a, b| {
                a.record
                    .cpu_median_s()
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&b.record.cpu_median_s().unwrap_or(f64::INFINITY))
            })
        else {
            continue;
        };
        let checker = SuiteSolver::parse(&best.record.solver).expect("a suite solver");
        for j in judged
            .iter()
            .filter(|j| matches!(j.verdict, Verdict::WrongObjective { .. }))
        {
            let from = SuiteSolver::parse(&j.record.solver).expect("a suite solver");
            let out = record::cross_path(o.out, p, from, checker);
            if out.exists() {
                continue;
            }
            let x0 = record::solution_path(o.out, p, from);
            if !x0.exists() {
                eprintln!(
                    "bench-solvers: no end point of {} on {p} to cross-start from",
                    from.name()
                );
                continue;
            }
            eprintln!(
                "bench-solvers: {} from {}'s end point on {p}",
                checker.name(),
                from.name()
            );
            let c = cross_start(p, checker, from, &x0, o)?;
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir).map_err(|e| CommandError::Output {
                    path: dir.display().to_string(),
                    message: e.to_string(),
                })?;
            }
            write(
                &out,
                &(serde_json::to_string_pretty(&c).expect("serialises") + "\n"),
            )?;
        }
    }
    Ok(())
}

/// One cross-start in a child process (the peer's, or `stride bench-solve --x0`).
fn cross_start(
    p: &SuiteProblem,
    solver: SuiteSolver,
    from: SuiteSolver,
    x0: &Path,
    o: &BenchOptions<'_>,
) -> Result<CrossStart, CommandError> {
    let tmp = tempfile_path("json");
    let sol = tempfile_path("solution.json");
    let task = Task {
        problem: p.clone(),
        solver,
    };
    let cmd = if solver == SuiteSolver::Ipopt {
        peer_command(&task, 0, o, &tmp, &sol, Some(x0))?
    } else {
        let (exe, mut args) = bench_solve(&task, 1, o.time_limit_s, &tmp, &sol)?;
        args.extend([
            "--x0".into(),
            x0.display().to_string(),
            "--from".into(),
            from.name().into(),
        ]);
        pinned(0, &exe, &args)
    };
    let done = run_with_deadline(cmd, o.time_limit_s, None).map_err(CommandError::Failed)?;
    let c = if !done {
        let status = format!("killed after the time limit of {} s", o.time_limit_s);
        CrossStart::of(Record::failed(p, solver, status, o.time_limit_s), from)
    } else if solver == SuiteSolver::Ipopt {
        CrossStart::of(peer_record(p, &tmp)?, from)
    } else {
        let text = std::fs::read_to_string(&tmp)
            .map_err(|e| CommandError::Failed(format!("{}: {e}", tmp.display())))?;
        serde_json::from_str(&text)
            .map_err(|e| CommandError::Failed(format!("{}: {e}", tmp.display())))?
    };
    let _ = std::fs::remove_file(&tmp);
    let _ = std::fs::remove_file(&sol);
    Ok(c)
}

/// Options of the hidden `stride bench-solve` (one record, in this process).
pub struct SolveOptions<'a> {
    /// [`SuiteProblem::name`].
    pub problem: &'a str,
    /// Solver.
    pub solver: SuiteSolver,
    /// Timed solves.
    pub repeat: usize,
    /// Time limit per solve \[s\].
    pub time_limit_s: f64,
    /// Where the record goes.
    pub record: &'a Path,
    /// Where the end point goes (`{"solution": [...]}`).
    pub solution: &'a Path,
    /// A cross-start instead: one untimed solve from the `solution` array of this file, the
    /// end point of that solver; the record file then holds a [`CrossStart`].
    pub cross_start: Option<(&'a Path, SuiteSolver)>,
}

/// `stride bench-solve`: one record.
pub fn solve_one(o: &SolveOptions<'_>) -> Result<String, CommandError> {
    let problem = SuiteProblem::parse(o.problem).ok_or_else(|| {
        CommandError::Input(format!("--problem {}: not a suite problem", o.problem))
    })?;
    if let Some((x0, from)) = o.cross_start {
        let c = run::cross_start(&problem, o.solver, from, &read_solution(x0)?)
            .map_err(|e| CommandError::Failed(e.to_string()))?;
        write(
            o.record,
            &(serde_json::to_string_pretty(&c).expect("serialises") + "\n"),
        )?;
        return Ok(c.status + "\n");
    }
    let progress = o.record.with_extension("progress");
    let tick = |k: usize| {
        let _ = std::fs::write(&progress, k.to_string());
    };
    let solved = run::solve_reporting(&problem, o.solver, o.repeat, o.time_limit_s, &tick);
    let _ = std::fs::remove_file(&progress);
    let (r, x) = solved.map_err(|e| CommandError::Failed(e.to_string()))?;
    write(
        o.solution,
        &serde_json::json!({ "solution": x }).to_string(),
    )?;
    record::write(o.record, &r).map_err(|e| CommandError::Failed(e.to_string()))?;
    Ok(r.status + "\n")
}

/// The `solution` array of a JSON file.
fn read_solution(path: &Path) -> Result<Vec<f64>, CommandError> {
    let bad = |m: String| CommandError::Input(format!("{}: {m}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let a = v
        .get("solution")
        .and_then(|x| x.as_array())
        .ok_or_else(|| bad("no `solution` array".into()))?;
    a.iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| bad("a `solution` entry is not a number".into()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The peer's JSON (Python's, with NaN) becomes a record: violation the larger of rows and
    /// bounds, acceptable-level success as convergence, the CasADi versions kept.
    #[test]
    fn a_peer_line_with_nan_becomes_a_record() {
        let path = tempfile_path("peer-test.json");
        std::fs::write(
            &path,
            r#"[{"problem": "HS71", "n_vars": 4, "n_rows": 2, "status": "Solved_To_Acceptable_Level",
                "success": true, "objective": 17.0140173, "iterations": 9,
                "solve_times_s": [0.004, 0.003], "solve_cpu_times_s": [0.004, 0.003],
                "max_constraint_violation": 1e-12, "max_bound_violation": 2e-12,
                "kkt_stationarity_inf": NaN, "ipopt_t_wall_total_s_last": -Infinity,
                "versions": {"casadi": "3.7.2"}}]"#,
        )
        .unwrap();
        let r = peer_record(&SuiteProblem::Hs("HS71"), &path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(r.converged);
        assert_eq!(r.iterations, Some(9));
        assert_eq!(r.max_violation, Some(2e-12));
        assert_eq!(r.stationarity, None);
        assert_eq!(r.size, Some((4, 2)));
        assert_eq!(r.cpu_times_s, vec![0.004, 0.003]);
        assert_eq!(r.versions.get("casadi").map(String::as_str), Some("3.7.2"));
    }
}
