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
    stride::report::figures::set_command(format!("stride {}", args.join(" ")));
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
        } => commands::simulate::run(problem, *steps, out),
        Command::PrototypeReport { out } => commands::prototype_report::run(out),
        Command::GcipmReport { out } => commands::gcipm_report::run(out),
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
        }),
        Command::Merge { dirs, out, format } => commands::merge::run(dirs, out, *format),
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
        }),
        Command::Calibrate {
            problem,
            write,
            report,
        } => commands::calibrate::run(problem, *write, report.as_deref()),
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
