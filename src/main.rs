//! The `stride` command line.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
mod commands;

use commands::Format;

/// stride: limit cycles, gait studies, gait planning and stiffness co-optimisation for bipedal
/// walkers.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find a limit cycle by Newton–Poincaré with dual-number Jacobians (default: the embedded
    /// reference gait of Section 3.5.1).
    LimitCycle {
        /// Problem file (TOML); omit for the embedded reference gait.
        problem: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        /// Also write the report to this file.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Regenerate results/prototype/: the kneed-walker engine on McGeer's and Chen's walkers,
    /// the thesis's Ch. 4 arithmetic, the prototype's cycle and its figures.
    PrototypeReport {
        /// Output folder.
        #[arg(long, default_value = "results/prototype")]
        out: PathBuf,
    },
    /// Regenerate results/five_link/gcipm.md: the thesis's framework planner (GCIPM, Sec. 2.2)
    /// on its two cases, Eq. 2.23 through the impact map, and the NLP from both starts.
    GcipmReport {
        /// Output folder.
        #[arg(long, default_value = "results/five_link")]
        out: PathBuf,
    },
    /// Write results/README.md: the gallery of every figure under the results folder with the
    /// thesis figure it reproduces and the command that regenerates it.
    Gallery {
        /// Results folder.
        #[arg(long, default_value = "results")]
        results: PathBuf,
    },
    /// Simulate N steps and write the trajectory, the event log and figures.
    Simulate {
        /// Problem file (TOML).
        problem: PathBuf,
        /// Number of steps.
        #[arg(long, default_value_t = 4)]
        steps: usize,
        /// Output folder.
        #[arg(long, default_value = "simulation")]
        out: PathBuf,
    },
    /// Run the parameter study of a problem's [sweep] table (Tables 3.3/3.4 for
    /// problems/stiffness_ratio.toml): points.csv, points.json and figures.
    Sweep {
        /// Problem file (TOML) with a [sweep] table.
        problem: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "sweep")]
        out: PathBuf,
        /// Worker threads, at least 1 (default: all cores).
        #[arg(long)]
        threads: Option<std::num::NonZeroUsize>,
        /// Output format of the summary.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        /// Continue an interrupted run in the output folder.
        #[arg(long)]
        resume: bool,
        /// With --resume: merge the journal's points even if they were computed for a
        /// different problem or by a different stride version.
        #[arg(long, requires = "resume")]
        force: bool,
        /// Compute only shard K of N (1 ≤ K ≤ N): the branches b with b % N = K − 1, written
        /// as a journal to the output folder for `stride merge`.
        #[arg(long, value_name = "K/N")]
        shard: Option<stride::studies::journal::Shard>,
    },
    /// Combine the output folders of `stride sweep --shard K/N` (all N of them) into the files
    /// an unsharded `stride sweep` writes.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Output format of the summary.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
    },
    /// Co-optimise ankle and hip stiffness (default: the embedded reference walker) for cost of
    /// transport, speed or stability, subject to a stable limit cycle.
    Optimise {
        /// Problem file (TOML); omit for the embedded reference walker.
        problem: Option<PathBuf>,
        /// Objective (default: the problem's, else cot).
        #[arg(long, value_enum)]
        objective: Option<stride::studies::optimise::Objective>,
        /// Output folder (optimum.json, figures).
        #[arg(long, default_value = "optimise")]
        out: PathBuf,
        /// Summary format.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        /// Also write a Markdown comparison with the thesis's gaits.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Optimise only these of the problem's design variables (comma-separated names), the
        /// others held at the file's values.
        #[arg(long, value_delimiter = ',')]
        variables: Option<Vec<String>>,
    },
    /// Plan one periodic step of the five-link biped of Chapter 2 (default: the embedded
    /// benchmark case ref_T1.5) by SQP: nodes.csv, summary.json and figures.
    Plan {
        /// Problem file (TOML, model = "five_link"); omit for the embedded ref_T1.5 case.
        problem: Option<PathBuf>,
        /// Number of intervals N (even; default: the problem's).
        #[arg(long)]
        nodes: Option<usize>,
        /// Collocation scheme (default: the problem's).
        #[arg(long, value_enum)]
        scheme: Option<stride::planning::Scheme>,
        /// Objective (default: the problem's).
        #[arg(long, value_enum)]
        objective: Option<stride::planning::Objective>,
        /// Keep the swing ankle above FRACTION·H_m·sin(πt/T) at every interior point
        /// (FRACTION in [0, 1]; not part of the benchmark).
        #[arg(long, value_name = "FRACTION")]
        clearance_profile: Option<f64>,
        /// Iteration limit of the solver (default: the problem's).
        #[arg(long)]
        max_iterations: Option<usize>,
        /// NLP solver: our stabilised SQP (Clarabel QPs) or our primal–dual interior-point
        /// method (filter line search, IPOPT's scaled test at tol 1e-10 and the problem's
        /// tol_constraint).
        #[arg(long, value_enum, default_value = "sqp")]
        solver: stride::planning::PlanSolver,
        /// Start the solver from the `solution` of an earlier run's summary.json (any case with the
        /// same scheme and N) instead of the benchmark's Sec. 7 guess.
        #[arg(long, value_name = "SUMMARY.json")]
        warm_start: Option<PathBuf>,
        /// Start the SQP from the thesis's framework gait (the problem's `[framework]` table)
        /// on the NLP's grid instead of the Sec. 7 guess.
        #[arg(long)]
        from_gcipm: bool,
        /// Planner: the NLP (minimum cost of transport, our SQP) or the thesis's GCIPM
        /// framework of Sec. 2.2 (a BVP, inverse kinematics, inverse dynamics).
        #[arg(long, value_enum, default_value = "nlp")]
        method: commands::plan::Method,
        /// Summary format.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        /// Output folder.
        #[arg(long, default_value = "plan")]
        out: PathBuf,
    },
    /// Run the solver suite: every NLP solver (our SQP and interior-point method, ripopt when
    /// built with `--features ripopt`, IPOPT through the CasADi peer) on the five-link
    /// combinations, the Hock–Schittkowski subset, the GCIPM BVP and the stiffness design NLP;
    /// one JSON record per (problem, solver), a Markdown table and Dolan–Moré performance
    /// profiles. Resumable (finished records are kept); shards merge with --merge.
    BenchSolvers {
        /// Problem family.
        #[arg(long, value_enum, default_value = "all")]
        suite: stride::solver_suite::Suite,
        /// Solvers, comma-separated (default: sqp,ipm,ipopt, and ripopt in a build with the
        /// `ripopt` feature).
        #[arg(long, value_enum, value_delimiter = ',')]
        solvers: Vec<stride::solver_suite::SuiteSolver>,
        /// Only the problems whose names start with one of these (e.g. five_link/ref_T1.5,
        /// hs/HS71); repeatable.
        #[arg(long)]
        only: Vec<String>,
        /// Timed solves per record (the median and spread are reported).
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Output folder.
        #[arg(long, default_value = "results/solver_suite")]
        out: PathBuf,
        /// Parallel solves, each pinned to its own core.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// A solve longer than this is a failure [s].
        #[arg(long, default_value_t = 120.0)]
        time_limit: f64,
        /// Compute only shard K of N (task i belongs to shard i % N = K − 1).
        #[arg(long, value_name = "K/N")]
        shard: Option<stride::studies::journal::Shard>,
        /// Copy the records of these shard folders into --out, then write the report.
        #[arg(long, num_args = 1.., value_name = "DIR")]
        merge: Vec<PathBuf>,
        /// Rewrite the report from the records only.
        #[arg(long)]
        report_only: bool,
        /// Start the fastest successful solver at every end point with a different objective
        /// (an untimed solve): if it stays, the point is another local minimum, not a failure.
        #[arg(long)]
        cross_check: bool,
        /// Folder of the IPOPT peer (set up on first use).
        #[arg(long, default_value = "benches/peers")]
        peers: PathBuf,
    },
    /// One record of the solver suite in this process (used by bench-solvers).
    #[command(hide = true)]
    BenchSolve {
        #[arg(long)]
        problem: String,
        #[arg(long, value_enum)]
        solver: stride::solver_suite::SuiteSolver,
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        #[arg(long, default_value_t = 120.0)]
        time_limit: f64,
        #[arg(long)]
        record: PathBuf,
        #[arg(long)]
        solution: PathBuf,
        #[arg(long, requires = "from")]
        x0: Option<PathBuf>,
        #[arg(long, value_enum, requires = "x0")]
        from: Option<stride::solver_suite::SuiteSolver>,
    },
    /// Identify K_h and B_a from the reference gait (Section 3.5.1).
    Calibrate {
        /// Problem file (TOML).
        problem: PathBuf,
        /// Record the fitted values and the method in the problem file.
        #[arg(long)]
        write: bool,
        /// Write the comparison report (Markdown) here.
        #[arg(long)]
        report: Option<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    // Figures name the command that made them (program name normalised to `stride`).
    let args: Vec<String> = std::env::args()
        .skip(1)
        .map(|a| {
            if a.contains(char::is_whitespace) {
                format!("'{a}'")
            } else {
                a
            }
        })
        .collect();
    let made = stride::report::figures::Provenance::command(format!("stride {}", args.join(" ")));
    let result = match &cli.command {
        Command::LimitCycle {
            problem,
            format,
            out,
        } => commands::limit_cycle::run(problem.as_deref(), *format, out.as_deref()),
        Command::Simulate {
            problem,
            steps,
            out,
        } => commands::simulate::run(problem, *steps, out, &made),
        Command::PrototypeReport { out } => commands::prototype_report::run(out, &made),
        Command::GcipmReport { out } => commands::gcipm_report::run(out, &made),
        Command::Gallery { results } => commands::gallery::run(results),
        Command::Sweep {
            problem,
            out,
            threads,
            format,
            resume,
            force,
            shard,
        } => commands::sweep::run(&commands::sweep::SweepOptions {
            problem,
            out,
            threads: *threads,
            format: *format,
            resume: *resume,
            force: *force,
            shard: *shard,
            made: &made,
        }),
        Command::Merge { dirs, out, format } => commands::merge::run(dirs, out, *format, &made),
        Command::Optimise {
            problem,
            objective,
            out,
            format,
            report,
            variables,
        } => commands::optimise::run(&commands::optimise::OptimiseOptions {
            problem: problem.as_deref(),
            objective: *objective,
            out,
            format: *format,
            report: report.as_deref(),
            variables: variables.as_deref(),
            made: &made,
        }),
        Command::Calibrate {
            problem,
            write,
            report,
        } => commands::calibrate::run(problem, *write, report.as_deref()),
        Command::BenchSolvers {
            suite,
            solvers,
            only,
            repeat,
            out,
            jobs,
            time_limit,
            shard,
            merge,
            report_only,
            cross_check,
            peers,
        } => {
            let default: Vec<_> = stride::solver_suite::SuiteSolver::ALL
                .into_iter()
                .filter(|s| *s != stride::solver_suite::SuiteSolver::Ripopt || s.in_process())
                .collect();
            let command = format!("stride {}", args.join(" "));
            commands::bench_solvers::run(&commands::bench_solvers::BenchOptions {
                suite: *suite,
                solvers: if solvers.is_empty() {
                    &default
                } else {
                    solvers
                },
                only,
                repeat: *repeat,
                out,
                jobs: *jobs,
                time_limit_s: *time_limit,
                shard: *shard,
                merge,
                report_only: *report_only,
                cross_check: *cross_check,
                peers,
                command: &command,
                made: &made,
            })
        }
        Command::BenchSolve {
            problem,
            solver,
            repeat,
            time_limit,
            record,
            solution,
            x0,
            from,
        } => commands::bench_solvers::solve_one(&commands::bench_solvers::SolveOptions {
            problem,
            solver: *solver,
            repeat: *repeat,
            time_limit_s: *time_limit,
            record,
            solution,
            cross_start: x0.as_deref().zip(*from),
        }),
        Command::Plan {
            problem,
            nodes,
            scheme,
            objective,
            clearance_profile,
            max_iterations,
            solver,
            warm_start,
            from_gcipm,
            method,
            format,
            out,
        } => commands::plan::run(&commands::plan::PlanOptions {
            problem: problem.as_deref(),
            nodes: *nodes,
            scheme: *scheme,
            objective: *objective,
            clearance_profile: *clearance_profile,
            max_iterations: *max_iterations,
            solver: *solver,
            warm_start: warm_start.as_deref(),
            from_gcipm: *from_gcipm,
            method: *method,
            format: *format,
            out,
            made: &made,
        }),
    };
    match result {
        Ok(text) => print!("{text}"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
