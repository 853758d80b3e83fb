//! One record per (problem, solver): what the solve returned, its timings and the machine, as
//! one JSON file `records/<solver>/<problem slug>.json` under the suite's output folder. A
//! finished record is never recomputed (`--resume` is the default); shards write disjoint sets
//! of files, and merging is copying them into one folder.

use super::{SuiteProblem, SuiteSolver};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The outcome of one solver on one problem, over its repeats.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// [`SuiteProblem::name`].
    pub problem: String,
    /// [`SuiteSolver::name`].
    pub solver: String,
    /// The solver's own termination status, as it words it.
    pub status: String,
    /// The solver reports convergence (IPOPT: also at its "acceptable" level).
    pub converged: bool,
    /// Iterations of the last solve.
    pub iterations: Option<usize>,
    /// `f(x)` at the returned point of the last solve.
    pub objective: Option<f64>,
    /// Largest row or bound violation at that point, computed from the NLP (for IPOPT: by the
    /// peer from its own transcription).
    pub max_violation: Option<f64>,
    /// The solver's stationarity measure at the end (SQP and IPM: relative
    /// `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)`; IPOPT: `‖∇f + Jᵀλ + z‖∞`), where it reports one.
    pub stationarity: Option<f64>,
    /// Variables and constraint rows.
    pub size: Option<(usize, usize)>,
    /// Wall time of each timed solve \[s\] (the solver call only; building the problem is not
    /// timed).
    pub wall_times_s: Vec<f64>,
    /// CPU time of the solving thread in each solve \[s\] (where the platform reports it).
    pub cpu_times_s: Vec<f64>,
    /// Where the last solve's time went \[s\] (e.g. `evaluation`, `qp`, `factorisation`), as
    /// far as the solver reports it.
    pub time_split_s: BTreeMap<String, f64>,
    /// Why fewer solves than asked were timed, if so (a failed or over-long first solve is
    /// not repeated: a failure's time enters no comparison).
    pub note: Option<String>,
    /// Where it ran.
    pub machine: Machine,
    /// Solver software versions (stride's own, IPOPT's stack).
    pub versions: BTreeMap<String, String>,
}

impl Record {
    /// A record of a solve that produced nothing (killed, crashed, could not start): `status`
    /// says why, the times are what was spent.
    pub fn failed(
        problem: &SuiteProblem,
        solver: SuiteSolver,
        status: String,
        spent_s: f64,
    ) -> Self {
        Record {
            problem: problem.name(),
            solver: solver.name().into(),
            status,
            converged: false,
            iterations: None,
            objective: None,
            max_violation: None,
            stationarity: None,
            size: None,
            wall_times_s: vec![spent_s],
            cpu_times_s: Vec::new(),
            time_split_s: BTreeMap::new(),
            note: None,
            machine: Machine::here(),
            versions: stride_version(),
        }
    }

    /// Median wall time over the timed solves \[s\].
    pub fn wall_median_s(&self) -> Option<f64> {
        median(&self.wall_times_s)
    }

    /// Median CPU time over the timed solves \[s\] (the wall time where no CPU time was
    /// measured).
    pub fn cpu_median_s(&self) -> Option<f64> {
        median(&self.cpu_times_s).or_else(|| self.wall_median_s())
    }

    /// Spread of the wall times, `max − min` \[s\].
    pub fn wall_spread_s(&self) -> Option<f64> {
        let max = self.wall_times_s.iter().copied().reduce(f64::max)?;
        let min = self.wall_times_s.iter().copied().reduce(f64::min)?;
        Some(max - min)
    }
}

/// The median of `v` (`None` if empty).
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len();
    Some(if k % 2 == 1 {
        s[k / 2]
    } else {
        0.5 * (s[k / 2 - 1] + s[k / 2])
    })
}

/// stride's version as a record's `versions` entry.
pub fn stride_version() -> BTreeMap<String, String> {
    BTreeMap::from([("stride".to_string(), env!("CARGO_PKG_VERSION").to_string())])
}

/// The machine a record was made on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    /// CPU model (`/proc/cpuinfo`), or the architecture where unknown.
    pub cpu: String,
    /// Logical CPUs.
    pub cpus: usize,
    /// Operating system.
    pub os: String,
}

impl Machine {
    /// This machine.
    pub fn here() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| std::env::consts::ARCH.to_string());
        Machine {
            cpu,
            // All of the machine's CPUs, not the ones this (possibly pinned) process may use.
            cpus: std::fs::read_to_string("/proc/cpuinfo")
                .map(|t| t.lines().filter(|l| l.starts_with("processor")).count())
                .ok()
                .filter(|&n| n > 0)
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            os: std::env::consts::OS.into(),
        }
    }
}

/// Why records could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// A record file is not a record.
    #[error("{path}: not a suite record: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// Two folders hold different records of the same (problem, solver).
    #[error("{0} and {1} hold different records of the same problem and solver")]
    Conflict(PathBuf, PathBuf),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RecordError + '_ {
    move |e| RecordError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The file of the record of `solver` on `problem` under the output folder `out`.
pub fn path(out: &Path, problem: &SuiteProblem, solver: SuiteSolver) -> PathBuf {
    out.join("records")
        .join(solver.name())
        .join(format!("{}.json", problem.slug()))
}

/// Reads one record file.
pub fn read(path: &Path) -> Result<Record, RecordError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| RecordError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes `record` to `path` (through a temporary file, so a killed run never leaves half a
/// record that resuming would take for a finished one).
pub fn write(path: &Path, record: &Record) -> Result<(), RecordError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let text = serde_json::to_string_pretty(record).expect("records serialise");
    let tmp = path.with_extension("json.part");
    std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Every record under `out/records/`, sorted by file path.
pub fn read_all(out: &Path) -> Result<Vec<Record>, RecordError> {
    let mut files = Vec::new();
    let root = out.join("records");
    if !root.exists() {
        return Ok(Vec::new());
    }
    for dir in std::fs::read_dir(&root).map_err(io(&root))? {
        let dir = dir.map_err(io(&root))?.path();
        if !dir.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&dir).map_err(io(&dir))? {
            let f = f.map_err(io(&dir))?.path();
            if f.extension().is_some_and(|e| e == "json") {
                files.push(f);
            }
        }
    }
    files.sort();
    files.iter().map(|f| read(f)).collect()
}

/// Copies the records of the shard folders `from` into `out` (a record already in `out` with
/// the same content is kept; a different one is a [`RecordError::Conflict`]); returns how many
/// were copied.
pub fn merge(from: &[PathBuf], out: &Path) -> Result<usize, RecordError> {
    let mut copied = 0;
    for shard in from {
        let root = shard.join("records");
        for dir in std::fs::read_dir(&root).map_err(io(&root))? {
            let dir = dir.map_err(io(&root))?.path();
            if !dir.is_dir() {
                continue;
            }
            let solver = dir.file_name().expect("a folder name").to_owned();
            for f in std::fs::read_dir(&dir).map_err(io(&dir))? {
                let f = f.map_err(io(&dir))?.path();
                if f.extension().is_none_or(|e| e != "json") {
                    continue;
                }
                let record = read(&f)?;
                let target = out
                    .join("records")
                    .join(&solver)
                    .join(f.file_name().expect("a file name"));
                if target.exists() {
                    if read(&target)? != record {
                        return Err(RecordError::Conflict(f, target));
                    }
                    continue;
                }
                write(&target, &record)?;
                copied += 1;
            }
        }
    }
    Ok(copied)
}

/// A cross-start: `solver` started at the point where `from_solver` ended on `problem` (one
/// untimed solve). If it converges and stays at that point's objective, the point is a local
/// minimum of the problem, not a wrong answer ([`super::verdict`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossStart {
    /// [`SuiteProblem::name`].
    pub problem: String,
    /// The solver whose end point is the start.
    pub from_solver: String,
    /// The solver started there.
    pub solver: String,
    /// It reports convergence.
    pub converged: bool,
    /// Its objective at the end.
    pub objective: Option<f64>,
    /// Its status.
    pub status: String,
}

impl CrossStart {
    /// The cross-start that `record` (a solve from `from`'s end point) amounts to.
    pub fn of(record: Record, from: SuiteSolver) -> Self {
        CrossStart {
            problem: record.problem,
            from_solver: from.name().into(),
            solver: record.solver,
            converged: record.converged,
            objective: record.objective,
            status: record.status,
        }
    }
}

/// The file of the cross-start of `solver` from `from`'s end point on `problem`.
pub fn cross_path(
    out: &Path,
    problem: &SuiteProblem,
    from: SuiteSolver,
    solver: SuiteSolver,
) -> PathBuf {
    out.join("cross_starts").join(format!(
        "{}__from_{}__{}.json",
        solver.name(),
        from.name(),
        problem.slug()
    ))
}

/// The file of the end point (`{"solution": [...]}`) of `solver` on `problem`.
pub fn solution_path(out: &Path, problem: &SuiteProblem, solver: SuiteSolver) -> PathBuf {
    out.join("solutions")
        .join(solver.name())
        .join(format!("{}.json", problem.slug()))
}

/// Every cross-start under `out/cross_starts/`.
pub fn read_cross_starts(out: &Path) -> Result<Vec<CrossStart>, RecordError> {
    let dir = out.join("cross_starts");
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(io(&dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).map_err(io(f))?;
            serde_json::from_str(&text).map_err(|e| RecordError::Parse {
                path: f.clone(),
                message: e.to_string(),
            })
        })
        .collect()
}

/// One invocation of the suite: what it ran and how long it took (for the wall-time target;
/// appended to `runs.json` in the output folder).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunLog {
    /// Records computed (resumed ones not counted).
    pub tasks_run: usize,
    /// Wall time of the invocation \[s\].
    pub wall_s: f64,
    /// Timed solves per record asked for.
    pub repeat: usize,
    /// Parallel jobs.
    pub jobs: usize,
    /// `K/N` when sharded.
    pub shard: Option<String>,
    /// The command line.
    pub command: String,
}

/// The runs logged in `out/runs.json` (none if the file does not exist).
pub fn read_runs(out: &Path) -> Result<Vec<RunLog>, RecordError> {
    let path = out.join("runs.json");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text).map_err(|e| RecordError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })
}

/// Appends `run` to `out/runs.json`.
pub fn append_run(out: &Path, run: RunLog) -> Result<(), RecordError> {
    let mut runs = read_runs(out)?;
    runs.push(run);
    let path = out.join("runs.json");
    std::fs::create_dir_all(out).map_err(io(out))?;
    let text = serde_json::to_string_pretty(&runs).expect("runs serialise");
    std::fs::write(&path, text + "\n").map_err(io(&path))
}
