//! `stride gcipm-report [--out DIR]`: regenerates `results/five_link/gcipm.md` and the folders
//! beside it ([`stride::report::gcipm::write_report`]). It runs the framework planner on the
//! reference case (Eq. 2.25) and on the Froude-0.12 case (Sec. 2.3.1.1), derives Eq. 2.23's
//! pre-impact velocities through the model's impact map and tries the BVP with them, and
//! solves the NLP of `stride plan` twice, from the Sec. 7 guess and from the framework gait
//! (about a minute in release mode).

use super::{command_line, CommandError};
use std::path::Path;
use std::time::Instant;
use stride::problem::{PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::figures::Provenance;
use stride::report::gcipm::{write_report, FrameworkSource};

/// The fast case's problem file, relative to the project root.
const FAST_CASE: &str = "problems/five_link_fast.toml";

/// Runs everything and writes the report; lists the files written.
pub fn run(out: &Path, made: &Provenance) -> Result<String, CommandError> {
    let start = Instant::now();
    let reference = PlanProblem::load(None)?;
    let fast = PlanProblem::load(Some(Path::new(FAST_CASE)))?;
    Ok(write_report(
        out,
        made,
        FrameworkSource {
            problem: &reference,
            source: FIVE_LINK_CH2_ORIGIN,
        },
        FrameworkSource {
            problem: &fast,
            source: FAST_CASE,
        },
        &command_line(),
        start,
        &|line| eprintln!("{line}"),
    )?)
}
