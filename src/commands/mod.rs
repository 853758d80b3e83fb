//! CLI subcommands: each parses nothing itself, takes typed options from `main`, runs a study
//! and writes its results. Errors carry the process exit status: 2 for bad input, 1 for a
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

/// Writes `text` to `path`, creating parent folders.
pub fn write_file(path: &Path, text: &str) -> Result<(), CommandError> {
    let err = |e: std::io::Error| CommandError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    std::fs::write(path, text).map_err(err)
}

/// The command line that produced a result, for stamping generated files.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("stride {}", args.join(" "))
}
