//! `stride plan --method gcipm [PROBLEM.toml] [--nodes N] [--format text|json] [--out DIR]`:
//! the thesis's own planner (Sec. 2.2, [`stride::planning::gcipm`]) on the same problem files
//! and model as the NLP planner.
//!
//! Writes ([`stride::report::gcipm::write_case`]) `nodes.csv` and the figures of the NLP
//! planner (from the framework gait's nodes), `framework.csv` (the task-space motion and the
//! GCIPM's ZMP and `Ḣ` beside the biped's), the figures of [`stride::report::gcipm`],
//! `report.md` (the thesis's printed numbers beside ours) and `summary.json`. A framework that
//! finds no gait exits with status 1 after writing `summary.json` with the reason.

use super::plan::PlanOptions;
use super::{command_line, write_file, CommandError, Format};
use std::time::Instant;
use stride::planning::gcipm;
use stride::problem::{PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::gcipm::{failure_json, text, write_case, FrameworkRun};
use stride::report::plan::case_name;

/// Plans the step with the framework and writes its outputs.
pub fn run(o: &PlanOptions<'_>) -> Result<String, CommandError> {
    let start = Instant::now();
    for (given, option) in [
        (o.scheme.is_some(), "--scheme"),
        (o.objective.is_some(), "--objective"),
        (o.clearance_profile.is_some(), "--clearance-profile"),
        (o.max_iterations.is_some(), "--max-iterations"),
        (o.warm_start.is_some(), "--warm-start"),
        (o.from_gcipm, "--from-gcipm"),
    ] {
        if given {
            return Err(CommandError::Input(format!(
                "{option} applies to the NLP planner (--method nlp), not to --method gcipm"
            )));
        }
    }
    let problem = PlanProblem::load(o.problem)?;
    let source = o.problem.map_or(FIVE_LINK_CH2_ORIGIN.to_string(), |p| {
        p.display().to_string()
    });
    let spec = problem
        .framework_with(o.nodes)
        .map_err(|e| CommandError::Input(format!("--nodes {}", e.message)))?;
    eprintln!(
        "plan: {} by the GCIPM framework (Sec. 2.2): BVP on {} Hermite–Simpson intervals",
        case_name(&problem),
        spec.intervals
    );
    let command = command_line();
    let gait = match gcipm::plan(&spec) {
        Ok(g) => g,
        Err(e) => {
            write_file(
                &o.out.join("summary.json"),
                &failure_json(&e, &spec, &problem, &source, &command),
            )?;
            return Err(CommandError::Failed(format!(
                "the framework found no gait: {e} (summary in {})",
                o.out.join("summary.json").display()
            )));
        }
    };
    let run = FrameworkRun::of(&problem, &source, gait)?;
    let json = write_case(o.out, o.made, &run, &command, start)?;
    Ok(match o.format {
        Format::Json => json,
        Format::Text => text(&run, o.out),
    })
}
