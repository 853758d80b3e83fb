//! `stride optimise [PROBLEM.toml] --objective cot|speed|stability [--out DIR] [--format text|json]
//! [--report FILE]`.

use super::{command_line, write_file, CommandError, Format};
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;
use stride::problem::Problem;
use stride::report::figures::Provenance;
use stride::report::optimise::{baselines, markdown, optimum_json, summary, write_figures};
use stride::studies::optimise::{
    apply, optimise, restrict_variables, Objective, OptimiseError, Variable,
};

/// Options of the optimise command.
pub struct OptimiseOptions<'a> {
    /// Problem file (None: the embedded reference walker).
    pub problem: Option<&'a Path>,
    /// Objective override.
    pub objective: Option<Objective>,
    /// Output folder for JSON, history and figures.
    pub out: &'a Path,
    /// Summary format.
    pub format: Format,
    /// Optional Markdown report comparing the optimum with the thesis's gaits.
    pub report: Option<&'a Path>,
    /// Only these of the problem's design variables (None: all).
    pub variables: Option<&'a [String]>,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

/// Keeps only the design variables named in `keep`; a name the spec does not list is an
/// input error naming `--variables`.
pub fn restrict(
    variables: &mut Vec<Variable>,
    keep: Option<&[String]>,
) -> Result<(), CommandError> {
    let Some(keep) = keep else { return Ok(()) };
    restrict_variables(variables, keep)
        .map_err(|e| CommandError::Input(format!("--variables: {}", e.message)))
}

/// Runs the optimisation and writes its outputs.
pub fn run(o: &OptimiseOptions<'_>) -> Result<String, CommandError> {
    let made = o.made;
    let start = Instant::now();
    let p = match Problem::load(o.problem)? {
        Problem::FlatFoot(p) => p,
        Problem::Kneed(k) => {
            k.spec
                .require_round_feet("optimise")
                .map_err(|e| CommandError::Input(e.to_string()))?;
            let origin = o.problem.map_or(String::new(), |p| p.display().to_string());
            let (spinner, progress) = progress_line();
            let mut k = *k;
            let mut spec = k.optimise.clone().unwrap_or_default();
            restrict(&mut spec.variables, o.variables)?;
            k.optimise = Some(spec);
            let result = super::optimise_kneed::run(
                &k, &origin, o, &progress,
            );
            if let Some(b) = &spinner {
                b.finish_and_clear();
            }
            return result;
        }
        Problem::Simplest(_) => {
            return Err(CommandError::Input(
                "optimise needs a flat_foot problem (the Chapter 3 walker) or a kneed walker with a series-elastic hip (the Chapter 4 prototype)".into(),
            ))
        }
    };
    let mut spec = p.optimise.clone().unwrap_or_default();
    restrict(&mut spec.variables, o.variables)?;
    let objective = o.objective.unwrap_or(spec.objective);
    let (spinner, progress) = progress_line();
    let result = optimise(&p.spec, &spec, objective, &progress);
    if let Some(b) = &spinner {
        b.finish_and_clear();
    }
    let opt = result.map_err(|e| match e {
        OptimiseError::Invalid { .. } => CommandError::Input(format!(
            "{}: {e}",
            o.problem
                .map_or("<embedded reference_gait.toml>".into(), |p| p
                    .display()
                    .to_string())
        )),
        _ => CommandError::Failed(e.to_string()),
    })?;
    let wall = start.elapsed().as_secs_f64();
    let mut best_problem = (*p).clone();
    apply(&mut best_problem.spec, &opt.names, &opt.best.values)
        .map_err(|e| CommandError::Input(e.to_string()))?;
    let command = command_line();
    let text = optimum_json(&opt, objective, &spec, &command, wall);
    write_file(&o.out.join("optimum.json"), &text)?;
    write_figures(o.out, made, &opt, &spec, &best_problem)?;
    if let Some(path) = o.report {
        let baselines = baselines(&p)?;
        write_file(
            path,
            &markdown(
                &p.spec,
                &spec,
                &opt,
                &best_problem.spec,
                &baselines,
                wall,
                &command,
            ),
        )?;
    }
    let summary = match o.format {
        Format::Json => text,
        Format::Text => summary(&opt, objective, wall, o.out),
    };
    if opt.best.feasible {
        Ok(summary)
    } else {
        print!("{summary}");
        Err(CommandError::Failed(opt.status))
    }
}

/// A spinner on a terminal (else lines on stderr) and the progress callback that drives it.
fn progress_line() -> (Option<indicatif::ProgressBar>, impl Fn(&str) + Sync) {
    let spinner = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed}] {msg}")
                .expect("valid template"),
        );
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let bar = spinner.clone();
    let progress = move |msg: &str| match &bar {
        Some(b) => b.set_message(msg.to_string()),
        None => eprintln!("optimise: {msg}"),
    };
    (spinner, progress)
}
