//! `stride optimise` on a kneed walker with a series-elastic hip (the Ch. 4 prototype): the
//! hip spring and the controller's delays co-optimised, the file's design beside the optimum.

use super::optimise::OptimiseOptions;
use super::{command_line, write_file, CommandError, Format};
use std::time::Instant;
use stride::problem::KneedProblem;
use stride::report::optimise_kneed::{
    markdown, optimum_json, optimum_toml, summary, write_figures,
};
use stride::studies::kneed_optimise::{optimise, KneedOptimiseError};

/// Runs the optimisation of a kneed walker with the options of `stride optimise` (objective,
/// output folder, format, report) and writes its outputs into `o.out`.
pub fn run(
    p: &KneedProblem,
    origin: &str,
    o: &OptimiseOptions<'_>,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<String, CommandError> {
    let (objective, out, made, format, report) = (o.objective, o.out, o.made, o.format, o.report);
    let start = Instant::now();
    let spec = p.optimise.clone().unwrap_or_default();
    let objective = objective.unwrap_or(spec.objective);
    let opt = optimise(&p.spec, &spec, objective, progress).map_err(|e| match e {
        KneedOptimiseError::Invalid(..) => CommandError::Input(format!("{origin}: {e}")),
        KneedOptimiseError::NoStart(_) => CommandError::Failed(format!("{origin}: {e}")),
    })?;
    let wall = start.elapsed().as_secs_f64();
    let command = command_line();
    let best = p
        .at_optimum(&opt, &command)
        .map_err(|e| CommandError::Input(e.to_string()))?;
    let text = optimum_json(&spec, objective, &opt, &command, wall);
    write_file(&out.join("optimum.json"), &text)?;
    write_file(&out.join("optimum.toml"), &optimum_toml(&best, &command)?)?;
    write_figures(out, made, &opt, &spec, objective, &best)?;
    let md = markdown(origin, &spec, objective, &opt, wall, &command);
    if let Some(path) = report {
        write_file(path, &md)?;
    }
    let summary = match format {
        Format::Json => text,
        Format::Text => summary(&opt, objective, &spec, wall, out),
    };
    if opt.best.feasible {
        Ok(summary)
    } else {
        print!("{summary}");
        Err(CommandError::Failed(format!(
            "{origin}: no design meets the constraints (best found: spectral radius {:.4} against {}, speed {:.4} m/s against {}); outputs written to {}",
            opt.best.spectral_radius,
            spec.max_spectral_radius,
            opt.best.speed_m_s,
            spec.min_speed,
            out.display()
        )))
    }
}
