//! `stride gallery [--results DIR]`: writes `DIR/README.md` (default `results/README.md`), the
//! gallery of every figure under `DIR` with the thesis figure it reproduces and the command that
//! regenerates it ([`stride::report::gallery`]).

use super::{write_file, CommandError};
use std::path::Path;
use stride::report::gallery;

/// Writes the gallery; returns the summary line.
pub fn run(results: &Path) -> Result<String, CommandError> {
    let entries = gallery::entries(results).map_err(|e| CommandError::Output {
        path: results.display().to_string(),
        message: e.to_string(),
    })?;
    let path = results.join("README.md");
    write_file(&path, &gallery::markdown(&entries))?;
    let unrecorded = entries.iter().filter(|e| e.command.is_empty()).count();
    let without_png = entries.iter().filter(|e| !e.png).count();
    Ok(format!(
        "{} figures in {} ({unrecorded} without a recorded command, {without_png} without a PNG)",
        entries.len(),
        path.display()
    ))
}
