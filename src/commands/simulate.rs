//! `stride simulate PROBLEM.toml --steps N --out DIR`: trajectory CSV, event log and figures.

use super::{command_line, write_file, CommandError};
use std::path::Path;
use stride::problem::Problem;
use stride::report::figures::Provenance;
use stride::report::simulation::{
    events_csv, sampled_walk, summary, trajectory_csv, write_figures,
};
use stride::studies::limit_cycle::{sim_settings, walker};

/// Simulates `steps` steps from the problem's guess (the section state of Eq. 3.21).
pub fn run(
    problem: &Path,
    steps: usize,
    out: &Path,
    made: &Provenance,
) -> Result<String, CommandError> {
    let Problem::FlatFoot(p) = Problem::load(Some(problem))? else {
        return Err(CommandError::Input(format!(
            "{}: simulate supports flat_foot problems",
            problem.display()
        )));
    };
    if steps == 0 {
        return Err(CommandError::Input("--steps must be at least 1".into()));
    }
    let w = walker(&p.spec);
    let settings = sim_settings(&p.spec.solver);
    let (samples, result) = sampled_walk(&w, &p.spec.guess.state(), steps, &settings);
    std::fs::create_dir_all(out).map_err(|e| CommandError::Output {
        path: out.display().to_string(),
        message: e.to_string(),
    })?;
    let command = command_line();
    write_file(
        &out.join("trajectory.csv"),
        &trajectory_csv(&samples, &command),
    )?;
    write_file(&out.join("events.csv"), &events_csv(&result, &command))?;
    write_figures(out, made, &samples, &w.geometry)?;
    let summary = summary(&result, steps, &samples, out);
    match result.failure {
        None => Ok(summary),
        Some(e) => {
            print!("{summary}");
            Err(CommandError::Failed(format!(
                "step {} failed: {e}",
                result.steps.len() + 1
            )))
        }
    }
}
