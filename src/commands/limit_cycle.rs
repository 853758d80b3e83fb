//! `stride limit-cycle [PROBLEM.toml] [--format text|json] [--out FILE]`.

use super::{write_file, CommandError, Format};
use std::path::Path;
use stride::problem::Problem;
use stride::report::limit_cycle::{json, text_summary};

/// Finds the limit cycle of the problem (embedded reference gait when `problem` is `None`).
pub fn run(
    problem: Option<&Path>,
    format: Format,
    out: Option<&Path>,
) -> Result<String, CommandError> {
    let report = Problem::load(problem)?.limit_cycle();
    let text = match format {
        Format::Json => json(&report),
        Format::Text => text_summary(&report),
    };
    if let Some(path) = out {
        write_file(path, &text)?;
    }
    if report.converged {
        Ok(text)
    } else {
        if out.is_none() {
            print!("{text}");
        }
        Err(CommandError::Failed(format!(
            "no limit cycle: {} after {} Newton iterations (last iterate {:?}, residual {:.3e})",
            report.status, report.newton_iterations, report.fixed_point, report.residual
        )))
    }
}
