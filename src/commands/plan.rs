//! `stride plan [PROBLEM.toml] [--nodes N] [--scheme trap|hs] [--objective cot|torque2]
//! [--clearance-profile FRACTION] [--max-iterations N] [--solver sqp|ipm] [--format text|json]
//! [--out DIR]`.
//!
//! Plans one periodic step of the five-link biped (the benchmark NLP of
//! `docs/five_link_nlp.md`, by default the embedded `ref_T1.5` case) by SQP (or, with
//! `--solver ipm`, by the interior-point method) from the benchmark's initial guess, then
//! writes, for the last iterate whether or not it
//! converged: `nodes.csv` (every collocation point), `summary.json` (status, the Section 6
//! metrics, the re-integrated cost of transport, the iteration log, the problem) and the
//! figures of [`stride::report::plan_figures`]. A run that does not converge exits with status 1
//! after naming the ten most violated rows.

use super::{command_line, write_file, CommandError, Format};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use stride::check::FieldError;
use stride::models::five_link::{NL, TORQUE_NAMES};
use stride::planning::gcipm::{nlp_start, FrameworkSpec};
use stride::planning::metrics::{self, PlanMetrics, Point};
use stride::planning::reintegrate::{reintegrate, Reintegration};
use stride::planning::{
    ipm_settings, prepare, ClearanceProfile, GaitSpec, Objective, PlanOutcome, PlanSolver, Scheme,
    SolveSummary,
};
use stride::problem::{plan_file_field, PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::figures::Provenance;
use stride::report::plan_figures;
use stride_solvers::sqp::Settings;

/// Number of violated rows named when the solver does not converge.
pub const WORST_ROWS: usize = 10;

/// The planner of `stride plan`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Direct-collocation NLP (minimum cost of transport) solved by our SQP.
    Nlp,
    /// The thesis's framework on the GCIPM (Sec. 2.2): a BVP, inverse kinematics and dynamics.
    Gcipm,
}

/// Options of the plan command; `None` keeps the problem file's value.
pub struct PlanOptions<'a> {
    /// Problem file (None: the embedded `five_link_ch2.toml`).
    pub problem: Option<&'a Path>,
    /// Number of intervals `N` (even).
    pub nodes: Option<usize>,
    /// Collocation scheme.
    pub scheme: Option<Scheme>,
    /// Objective.
    pub objective: Option<Objective>,
    /// Swing-clearance profile fraction in `[0, 1]`.
    pub clearance_profile: Option<f64>,
    /// Iteration limit of the solver.
    pub max_iterations: Option<usize>,
    /// NLP solver.
    pub solver: PlanSolver,
    /// Earlier `summary.json` whose `solution` is the starting point (None: the Sec. 7 guess).
    pub warm_start: Option<&'a Path>,
    /// Start the solver from the framework gait of the problem's `[framework]` table.
    pub from_gcipm: bool,
    /// Which planner.
    pub method: Method,
    /// Format of the summary on stdout.
    pub format: Format,
    /// Output folder.
    pub out: &'a Path,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

/// The problem's specification and SQP settings with the command-line overrides applied and
/// validated; errors name the option or the file field.
fn effective(
    problem: &PlanProblem,
    source: &str,
    o: &PlanOptions<'_>,
) -> Result<(GaitSpec, Settings), CommandError> {
    let mut spec = problem.spec();
    spec.intervals = o.nodes.unwrap_or(spec.intervals);
    spec.scheme = o.scheme.unwrap_or(spec.scheme);
    spec.objective = o.objective.unwrap_or(spec.objective);
    if let Some(fraction) = o.clearance_profile {
        spec.clearance_profile = Some(ClearanceProfile { fraction });
    }
    spec.validate().map_err(|FieldError { field, message }| {
        let name = match field.as_str() {
            "nodes" if o.nodes.is_some() => "--nodes".to_string(),
            "clearance_profile.fraction" if o.clearance_profile.is_some() => {
                "--clearance-profile".to_string()
            }
            _ => format!("{source}: {}", plan_file_field(&field)),
        };
        CommandError::Input(format!("{name} {message}"))
    })?;
    let mut settings = problem.settings();
    if let Some(n) = o.max_iterations {
        if n == 0 {
            return Err(CommandError::Input(
                "--max-iterations must be at least 1".into(),
            ));
        }
        settings.max_iterations = n;
    }
    Ok((spec, settings))
}

/// Plans the step and writes its outputs.
pub fn run(o: &PlanOptions<'_>) -> Result<String, CommandError> {
    let made = o.made;
    if o.method == Method::Gcipm {
        return super::plan_gcipm::run(o);
    }
    if o.from_gcipm && o.warm_start.is_some() {
        return Err(CommandError::Input(
            "--from-gcipm and --warm-start both choose the start point: give one".into(),
        ));
    }
    let start = Instant::now();
    let problem = PlanProblem::load(o.problem)?;
    let source = o.problem.map_or(FIVE_LINK_CH2_ORIGIN.to_string(), |p| {
        p.display().to_string()
    });
    let (spec, settings) = effective(&problem, &source, o)?;
    let prepared = prepare(&spec).map_err(|e| CommandError::Input(format!("{source}: {e}")))?;
    let nlp = &prepared.nlp;
    let start_point = match (o.warm_start, o.from_gcipm) {
        (Some(path), _) => warm_start(path, nlp.num_variables())?,
        (None, true) => {
            let framework = FrameworkSpec {
                gait: spec.clone(),
                ..problem.framework_spec()
            };
            nlp_start(nlp, &framework)
                .map_err(|e| CommandError::Failed(format!("--from-gcipm: no start point: {e}")))?
        }
        (None, false) => prepared.initial_guess.clone(),
    };
    eprintln!(
        "plan: {} ({}, N = {}: {} variables, {} rows, built in {:.3} s); {} from {}, at most {} iterations",
        case_name(&problem),
        spec.scheme.name(),
        spec.intervals,
        nlp.num_variables(),
        nlp.num_rows(),
        prepared.build_time_s,
        o.solver.name().to_uppercase(),
        match (o.warm_start, o.from_gcipm) {
            (Some(p), _) => format!("the solution in {}", p.display()),
            (None, true) => "the GCIPM framework gait".to_string(),
            (None, false) => "the initial guess".to_string(),
        },
        settings.max_iterations
    );
    let outcome = match o.solver {
        PlanSolver::Sqp => prepared.solve_from(&start_point, &settings),
        PlanSolver::Ipm => prepared.solve_ipm_from(&start_point, &ipm_settings(&settings)),
    };
    let sol = outcome.solution.summary();
    let solver = o.solver.name().to_uppercase();
    eprintln!(
        "plan: {solver} {} after {} iterations in {:.2} s ({}): constraint violation {:.3e}, stationarity {:.3e}",
        outcome.solution.status(),
        sol.iterations,
        sol.wall_time_s,
        time_split(&sol),
        sol.constraint_violation,
        sol.stationarity
    );

    let points = metrics::points(nlp, sol.x);
    let evaluated = points
        .as_ref()
        .map_err(|e| e.to_string())
        .and_then(|p| metrics::metrics(&spec, p).map_err(|e| e.to_string()));
    let replay = reintegrate(nlp, sol.x).map_err(|e| e.to_string());
    let worst = nlp.worst_rows(sol.x, WORST_ROWS);

    if let Ok(p) = &points {
        write_file(&o.out.join("nodes.csv"), &nodes_csv(p))?;
        plan_figures::write_all(o.out, made, &spec, p).map_err(|e| CommandError::Output {
            path: o.out.display().to_string(),
            message: e.to_string(),
        })?;
    }
    let summary = Summary {
        problem: &problem,
        source: &source,
        spec: &spec,
        settings: &settings,
        outcome: &outcome,
        metrics: &evaluated,
        replay: &replay,
        worst: &worst,
    };
    let json = serde_json::to_string_pretty(&summary.json(start.elapsed().as_secs_f64()))
        .expect("summary serializes")
        + "\n";
    write_file(&o.out.join("summary.json"), &json)?;
    let report = match o.format {
        Format::Json => json,
        Format::Text => summary.text(o.out, points.is_ok()),
    };
    if outcome.converged() {
        return Ok(report);
    }
    print!("{report}");
    let mut msg = format!(
        "{solver} did not converge: {} after {} iterations (constraint violation {:.3e}, stationarity {:.3e}); the outputs in {} are for the last iterate. The {} most violated rows:",
        outcome.solution.status(),
        sol.iterations,
        sol.constraint_violation,
        sol.stationarity,
        o.out.display(),
        worst.len()
    );
    for (name, v) in &worst {
        let _ = write!(msg, "\n  {name:<28} {v:.3e}");
    }
    Err(CommandError::Failed(msg))
}

/// The `solution` vector of an earlier run's `summary.json`, checked for length (`n`
/// variables) and finiteness; errors name `--warm-start` and the file.
fn warm_start(path: &Path, n: usize) -> Result<Vec<f64>, CommandError> {
    let bad = |why: String| CommandError::Input(format!("--warm-start {}: {why}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let values = json
        .get("solution")
        .and_then(|v| v.as_array())
        .ok_or_else(|| bad("no `solution` array (a summary.json of `stride plan`)".into()))?;
    let x: Vec<f64> = values
        .iter()
        .map(|v| v.as_f64().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("`solution` holds a non-finite or non-numeric entry".into()))?;
    if x.len() != n {
        return Err(bad(format!(
            "`solution` has {} variables, this problem {n} (the same scheme and N are needed)",
            x.len()
        )));
    }
    Ok(x)
}

/// The case label, or the title if there is none.
pub(super) fn case_name(problem: &PlanProblem) -> &str {
    if problem.case.is_empty() {
        &problem.title
    } else {
        &problem.case
    }
}

/// One row per collocation point (midpoints flagged in `kind`).
pub(super) fn nodes_csv(points: &[Point]) -> String {
    let mut csv = format!("# generated by `{}`\nkind,k,t", command_line());
    for prefix in ["theta", "dtheta", "tau"] {
        for i in 1..=NL {
            let _ = write!(csv, ",{prefix}{i}");
        }
    }
    csv.push_str(",zmp,cmp,fx,fz,hdot,swing_x,swing_z,hip_x,hip_z\n");
    for p in points {
        let kind = if p.midpoint { "mid" } else { "node" };
        let _ = write!(csv, "{kind},{},{:.9}", p.k, p.t);
        let o = &p.out;
        let derived = [
            o.zmp(),
            o.cmp(),
            o.grf[0],
            o.grf[1],
            o.hdot,
            o.swing_ankle[0],
            o.swing_ankle[1],
            o.hip[0],
            o.hip[1],
        ];
        let values = p.theta.iter().chain(&p.omega).chain(&p.tau).chain(&derived);
        for v in values {
            let _ = write!(csv, ",{v:.9e}");
        }
        csv.push('\n');
    }
    csv
}

/// Everything a run reports.
struct Summary<'a> {
    problem: &'a PlanProblem,
    source: &'a str,
    spec: &'a GaitSpec,
    settings: &'a Settings,
    outcome: &'a PlanOutcome,
    metrics: &'a Result<PlanMetrics, String>,
    replay: &'a Result<Reintegration, String>,
    worst: &'a [(String, f64)],
}

impl Summary<'_> {
    /// `summary.json`.
    fn json(&self, command_wall_time_s: f64) -> serde_json::Value {
        let solved = &self.outcome.solution;
        let sol = solved.summary();
        let m = self.metrics.as_ref().ok();
        let log = solved.log();
        let worst: Vec<serde_json::Value> = self
            .worst
            .iter()
            .map(|(row, v)| serde_json::json!({ "row": row, "violation": v }))
            .collect();
        serde_json::json!({
            "solver": solved.solver(),
            "status": solved.status(),
            "converged": self.outcome.converged(),
            "iterations": sol.iterations,
            "objective": sol.objective,
            "cot": m.map(|m| m.cot_mech),
            "froude": m.map(|m| m.froude),
            "max_constraint_violation": sol.constraint_violation,
            "stationarity": sol.stationarity,
            "zmp_range": m.map(|m| [m.zmp_min, m.zmp_max]),
            "max_cmp_zmp_ratio": m.map(|m| m.cmp_zmp_ratio_max),
            "max_friction_ratio": m.map(|m| m.friction_ratio_max),
            "wall_time_s": sol.wall_time_s,
            "build_time_s": self.outcome.build_time_s,
            "qp_time_s": sol.qp_time_s.unwrap_or(0.0),
            "eval_time_s": sol.eval_time_s,
            "factor_time_s": sol.factor_time_s,
            "stationarity_abs": sol.stationarity_abs,
            "stationarity_ipopt_scaled": sol.stationarity_ipopt,
            "complementarity": sol.complementarity,
            "max_abs_multiplier": sol.lambda.iter().chain(sol.z).fold(0.0f64, |a, b| a.max(b.abs())),
            "nodes": self.spec.intervals,
            "scheme": self.spec.scheme,
            "objective_kind": self.spec.objective,
            "variables": self.outcome.size.0,
            "rows": self.outcome.size.1,
            "solution": sol.x,
            "case": self.problem.case,
            "parameters": self.spec,
            "solver_settings": {
                "max_iterations": self.settings.max_iterations,
                "tol_constraint": self.settings.tol_constraint,
                "tol_stationarity": self.settings.tol_stationarity,
            },
            "metrics": m,
            "metrics_error": self.metrics.as_ref().err(),
            "reintegration": self.replay.as_ref().ok(),
            "reintegration_error": self.replay.as_ref().err(),
            "worst_rows": worst,
            "iteration_log": log,
            "problem": self.problem,
            "problem_source": self.source,
            "stride_version": env!("CARGO_PKG_VERSION"),
            "generated_by": command_line(),
            "command_wall_time_s": command_wall_time_s,
        })
    }

    /// The readable summary.
    fn text(&self, out: &Path, wrote_points: bool) -> String {
        let (spec, solved) = (self.spec, &self.outcome.solution);
        let sol = solved.summary();
        let model = &spec.model;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "case             {}: S_L {} m, Z_hip* {} m, H_m {} m, T {} s; {} N = {} ({} variables, {} rows), objective {}",
            case_name(self.problem),
            spec.step_length,
            spec.hip_height,
            spec.clearance,
            spec.period,
            spec.scheme.name(),
            spec.intervals,
            self.outcome.size.0,
            self.outcome.size.1,
            spec.objective.name()
        );
        let _ = writeln!(
            s,
            "status           {} after {} {} iterations (constraint violation {:.3e}, stationarity {:.3e}); solve {:.2} s ({}), build {:.3} s",
            solved.status(),
            sol.iterations,
            solved.solver().name().to_uppercase(),
            sol.constraint_violation,
            sol.stationarity,
            sol.wall_time_s,
            time_split(&sol),
            self.outcome.build_time_s
        );
        let _ = writeln!(s, "objective        {:.6}", sol.objective);
        match self.metrics {
            Ok(m) => {
                let _ = writeln!(
                    s,
                    "cost of transport {:.5} (per 2 S_L), {:.5} (per S_L), {:.5} (positive work only)",
                    m.cot_mech, m.cot_mech_hipdist, m.cot_positive_work
                );
                let _ = writeln!(
                    s,
                    "Froude           {:.4} (2 S_L/T, leg {} m), {:.4} (leg {} m), {:.4} (S_L/T)",
                    m.froude,
                    model.leg_length(),
                    m.froude_leg065,
                    metrics::ALTERNATIVE_LEG_LENGTH,
                    m.froude_hipdist
                );
                let _ = writeln!(
                    s,
                    "ZMP              [{:.4}, {:.4}] m from the stance ankle (foot [{}, {}] m); max |CMP − ZMP|/L_f {:.4} (bound {})",
                    m.zmp_min, m.zmp_max, -model.heel, model.toe, m.cmp_zmp_ratio_max, spec.cmp_ratio
                );
                let _ = writeln!(
                    s,
                    "ground force     max |Fx/Fz| {:.4} (μ {}), min Fz/W {:.4}; ∫Στ² dt {:.4} N²·m²·s",
                    m.friction_ratio_max, spec.friction, m.min_fz_over_weight, m.int_tau2
                );
                let _ = writeln!(
                    s,
                    "impact           Λ = ({:.4e}, {:.4e}) N·s, old stance ankle v_z {:.4e} m/s, kinetic energy lost {:.4e} J, swing ankle at touchdown ({:.4}, {:.4}) m/s",
                    m.impact_impulse[0],
                    m.impact_impulse[1],
                    m.impact_old_stance_vz,
                    m.impact_ke_loss_j,
                    m.touchdown_swing_velocity[0],
                    m.touchdown_swing_velocity[1]
                );
                let _ = writeln!(
                    s,
                    "joint            positive work [J]  |work| [J]  peak |τ| [N·m]"
                );
                for (j, name) in TORQUE_NAMES.iter().enumerate() {
                    let _ = writeln!(
                        s,
                        "  {:<14} {:>17.5} {:>11.5} {:>15.4}",
                        name.replace('_', " "),
                        m.joint_positive_work[j],
                        m.joint_abs_work[j],
                        m.joint_torque_peak[j]
                    );
                }
            }
            Err(e) => {
                let _ = writeln!(s, "metrics          not available: {e}");
            }
        }
        match self.replay {
            Ok(r) => {
                let _ = writeln!(
                    s,
                    "re-integration   from x_0 (DOP853, rtol {:.0e}): CoT {:.5}; x(T) − x_N {:.3e} rad, {:.3e} rad/s; largest at the nodes {:.3e} rad, {:.3e} rad/s",
                    r.rtol,
                    r.cot_mech,
                    r.final_state_deviation.angle_rad,
                    r.final_state_deviation.rate_rad_s,
                    r.max_node_deviation.angle_rad,
                    r.max_node_deviation.rate_rad_s
                );
                let p = &r.piecewise;
                let _ = writeln!(
                    s,
                    "                 from every node: CoT {:.5}; largest interval defect {:.3e} rad, {:.3e} rad/s",
                    p.cot_mech, p.max_interval_deviation.angle_rad, p.max_interval_deviation.rate_rad_s
                );
            }
            Err(e) => {
                let _ = writeln!(s, "re-integration   {e}");
            }
        }
        let mut files = vec!["summary.json"];
        if wrote_points {
            files.insert(0, "nodes.csv");
            files.extend(plan_figures::FILES);
        }
        let _ = writeln!(s, "outputs          {}/{}", out.display(), files.join(", "));
        s
    }
}

/// Where the solve's time went, for the log line: the QP time (SQP) or the KKT factorisation
/// time (IPM), and the evaluations.
fn time_split(sol: &SolveSummary<'_>) -> String {
    match sol.qp_time_s {
        Some(qp) => format!("QP {qp:.2} s, evaluations {:.2} s", sol.eval_time_s),
        None => format!(
            "KKT factorisations {:.2} s, evaluations {:.2} s",
            sol.factor_time_s, sol.eval_time_s
        ),
    }
}
