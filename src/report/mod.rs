//! Writers and figures: every CSV, JSON, Markdown and text summary the command line prints or
//! writes, rendered from the results of the studies and planners below, and the figures.
//!
//! Renderers that return text cannot fail; the ones that write files or run the study they
//! report on return a [`ReportError`].

pub mod calibrate;
pub mod figures;
pub mod gallery;
pub mod gcipm;
pub mod limit_cycle;
pub mod optimise;
pub mod optimise_kneed;
pub mod plan;
pub mod plan_figures;
pub mod prototype;
pub mod prototype_flat_foot;
pub mod simulation;
pub mod solver_suite;
pub mod study;
pub mod sweep;

use figures::FigureError;
use std::path::Path;

/// Why a report could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// An embedded problem did not load.
    #[error("embedded problem: {0}")]
    Problem(#[from] crate::problem::ProblemError),
    /// A limit cycle was not found.
    #[error("{0}: no limit cycle ({1})")]
    NoCycle(&'static str, String),
    /// A study, planner or solver the report runs failed; the text says which and why.
    #[error("{0}")]
    Failed(String),
    /// A figure failed.
    #[error("figure: {0}")]
    Figure(#[from] FigureError),
    /// A file or folder (`path`) could not be written.
    #[error("cannot write {path}: {message}")]
    Output {
        /// File or folder.
        path: String,
        /// Cause.
        message: String,
    },
}

impl ReportError {
    /// An [`Output`](ReportError::Output) error of `path`.
    pub fn output(path: &Path, cause: impl std::fmt::Display) -> Self {
        ReportError::Output {
            path: path.display().to_string(),
            message: cause.to_string(),
        }
    }
}

/// Writes `text` to `path`, creating parent folders; an error names `path`.
pub fn write_text(path: &Path, text: &str) -> Result<(), ReportError> {
    let err = |e: std::io::Error| ReportError::output(path, e);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    std::fs::write(path, text).map_err(err)
}

/// `value` as pretty-printed JSON with a final newline, as every JSON file is written.
pub fn json_text(value: &impl serde::Serialize) -> String {
    serde_json::to_string_pretty(value).expect("reports serialize") + "\n"
}
