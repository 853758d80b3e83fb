//! CLI subcommands: each parses nothing itself, takes typed options from `main`, calls the
//! library (the studies and planners, and [`stride::report`] for every rendered output) and
//! writes what it returns. Errors carry the process exit status: 2 for bad input, 1 for a
//! solver or model failure (finished results are written first).

pub mod bench_solvers;
pub mod calibrate;
pub mod gallery;
pub mod gcipm_report;
pub mod limit_cycle;
pub mod merge;
pub mod optimise;
pub mod optimise_kneed;
pub mod plan;
pub mod plan_gcipm;
pub mod prototype_report;
pub mod simulate;
pub mod sweep;

use std::path::Path;

/// A command failure with its exit status.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// Malformed or non-physical input (exit status 2).
    #[error("{0}")]
    Input(String),
    /// The model or a solver failed (exit status 1).
    #[error("{0}")]
    Failed(String),
    /// Output could not be written (exit status 1).
    #[error("cannot write {path}: {message}")]
    Output {
        /// File.
        path: String,
        /// Cause.
        message: String,
    },
}

impl CommandError {
    /// Process exit status.
    pub fn exit_code(&self) -> i32 {
        match self {
            CommandError::Input(_) => 2,
            _ => 1,
        }
    }
}

/// A report that could not be written names the file; any other report failure is a failure
/// of the study it runs.
impl From<stride::report::ReportError> for CommandError {
    fn from(e: stride::report::ReportError) -> Self {
        match e {
            stride::report::ReportError::Output { path, message } => {
                CommandError::Output { path, message }
            }
            e => CommandError::Failed(e.to_string()),
        }
    }
}

impl From<stride::problem::ProblemError> for CommandError {
    fn from(e: stride::problem::ProblemError) -> Self {
        CommandError::Input(e.to_string())
    }
}

/// Output format of a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Human-readable summary.
    Text,
    /// Machine-readable JSON.
    Json,
}

/// Writes `text` to `path`, creating parent folders ([`stride::report::write_text`]).
pub fn write_file(path: &Path, text: &str) -> Result<(), CommandError> {
    Ok(stride::report::write_text(path, text)?)
}

/// The command line that produced a result, for stamping generated files.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("stride {}", args.join(" "))
}
