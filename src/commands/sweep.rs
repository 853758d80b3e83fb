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
//! through the same [`stride::report::sweep::write_outputs`] as the unsharded run, so they are
//! byte-identical to it.

use super::{write_file, CommandError, Format};
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;
use stride::problem::{FlatFootProblem, Problem};
use stride::report::figures::Provenance;
use stride::report::sweep::{
    csv_row, stamp_command, summary_json, summary_text, write_outputs, CSV_HEADER,
};
use stride::studies::journal::{Journal, JournalHeader, Shard, ShardRecord};
use stride::studies::sweep::{run_branches, BranchSelection, Grid, PointResult};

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
    let previous = start_journal(o, &header, &journal, csv_path.as_deref(), &owns)?;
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
    let done = |b: usize, i: usize| previous.get(&(b, i)).cloned();
    let emit = |r: PointResult| {
        // Compare serialized forms: NaN fields make `==` false for equal records.
        let resumed = previous
            .get(&(r.branch, r.index))
            .is_some_and(|p| serde_json::to_string(p).ok() == serde_json::to_string(&r).ok());
        let mut s = sink.lock().expect("sink lock");
        if !resumed {
            if let Err(e) = s.record(&r) {
                s.error.get_or_insert(e.to_string());
            }
            progress.point(&r);
        }
        s.results.insert((r.branch, r.index), r);
    };
    let select = BranchSelection {
        owns: &owns,
        done: &done,
        stop: &|| false,
    };
    let work = || run_branches(&p.spec, &grid, &select, &emit);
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
                &|line| eprintln!("{line}"),
            )?;
            "points.csv, points.json, census.md and figures".to_string()
        }
    };
    let wall = start.elapsed().as_secs_f64();
    Ok(summary(o.format, &results, wall, o.out, &wrote))
}

/// Starts the journal (and the unsharded run's progress CSV) of a run, or with `--resume`
/// reads the points it already holds (those of the branches the run `owns`) and rewrites it
/// without a cut last line; returns the points already computed.
fn start_journal(
    o: &SweepOptions<'_>,
    header: &JournalHeader,
    journal: &Path,
    csv_path: Option<&Path>,
    owns: &dyn Fn(usize) -> bool,
) -> Result<BTreeMap<(usize, usize), PointResult>, CommandError> {
    if !(o.resume && journal.exists()) {
        std::fs::write(journal, header.line() + "\n").map_err(io_err(journal))?;
        if let Some(csv_path) = csv_path {
            write_file(csv_path, &format!("{CSV_HEADER}\n"))?;
        }
        return Ok(BTreeMap::new());
    }
    let text = std::fs::read_to_string(journal).map_err(io_err(journal))?;
    let found = Journal::parse(&text)
        .map_err(|e| CommandError::Input(format!("{}: {e}", journal.display())))?;
    let mismatch = match &found.header {
        Some(h) => h.mismatch(header),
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
    let mut previous = found.points;
    previous.retain(|&(b, _), _| owns(b));
    // Drop the cut line (and points of branches this run does not own) so that new points
    // append after complete records.
    let kept: Vec<&PointResult> = previous.values().collect();
    std::fs::write(journal, Journal::text(header, &kept)).map_err(io_err(journal))?;
    Ok(previous)
}

/// The summary a sweep or a merge prints: points, failures, wall time and what was written.
pub fn summary(
    format: Format,
    results: &[PointResult],
    wall: f64,
    out: &Path,
    wrote: &str,
) -> String {
    match format {
        Format::Json => summary_json(results, wall, out),
        Format::Text => summary_text(results, wall, out, wrote),
    }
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
