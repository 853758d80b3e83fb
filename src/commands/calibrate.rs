//! `stride calibrate PROBLEM.toml [--write] [--report FILE]`: identify `K_h` and `B_a` from the
//! reference gait, optionally record them in the problem file and write the comparison report.

use super::{command_line, write_file, CommandError};
use std::path::Path;
use stride::problem::{calibration, Problem};
use stride::report::calibrate::{kneed_markdown, markdown};
use stride::studies::calibrate::{calibrate, foot_mass_readings, Calibration};

/// Runs the calibration; returns the text report.
pub fn run(problem: &Path, write: bool, report: Option<&Path>) -> Result<String, CommandError> {
    let p = match Problem::load(Some(problem))? {
        Problem::FlatFoot(p) => p,
        Problem::Kneed(k) => {
            k.spec
                .require_round_feet("calibrate")
                .map_err(|e| CommandError::Input(e.to_string()))?;
            if write {
                return Err(CommandError::Input(format!(
                    "{}: --write records fitted values only in flat_foot problems; for a kneed walker the fit is a report (no measured gait is reached)",
                    problem.display()
                )));
            }
            let md = kneed_markdown(&problem.display().to_string(), &command_line(), &k);
            if let Some(path) = report {
                write_file(path, &md)?;
            }
            return Ok(md);
        }
        Problem::Simplest(_) => {
            return Err(CommandError::Input(format!(
                "{}: calibrate needs a flat_foot or kneed problem",
                problem.display()
            )))
        }
    };
    let cmd = command_line();
    let cal = calibrate(&p.spec, &cmd).map_err(|e| CommandError::Failed(e.to_string()))?;
    let md = markdown(&p.spec, &cal, &foot_mass_readings(&p.spec, &cal), &cmd);
    if write {
        record_in_file(problem, &cal)?;
    }
    if let Some(path) = report {
        write_file(path, &md)?;
    }
    Ok(md)
}

/// Writes the fitted values and the calibration record into the problem file, keeping its
/// comments and layout; the file must still load.
fn record_in_file(path: &Path, cal: &Calibration) -> Result<(), CommandError> {
    let io = |e: std::io::Error| CommandError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let text = std::fs::read_to_string(path).map_err(io)?;
    let text = calibration::recorded(&text, cal).map_err(|e| CommandError::Input(e.to_string()))?;
    std::fs::write(path, text).map_err(io)?;
    Problem::load(Some(path))?;
    Ok(())
}
