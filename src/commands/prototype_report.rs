//! `stride prototype-report [--out DIR]`: regenerates `results/prototype/`.

use super::CommandError;
use std::path::Path;
use stride::report::figures::Provenance;
use stride::report::prototype;

/// Writes the validation and arithmetic reports (and, when the prototype cycle is found, its
/// comparison and figures) into `out`; lists the files written.
pub fn run(out: &Path, made: &Provenance) -> Result<String, CommandError> {
    let files =
        prototype::write_validation(out, made).map_err(|e| CommandError::Failed(e.to_string()))?;
    Ok(files.iter().map(|f| format!("wrote {f}\n")).collect())
}
