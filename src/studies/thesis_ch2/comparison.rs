//! The thesis's claims about its framework gait checked beyond its printed tables
//! (`results/five_link/gcipm.md`):
//!
//! * Eq. 2.23 through the model's impact map: the pre-impact velocities it implies, the BVP
//!   from them, and where they bend the swing-ankle path ([`ImpactMapAttempt`]);
//! * the rounding of Table 2.3: the range of Eq. 2.26's coefficients over the box its printed
//!   velocities allow ([`RoundingScan`]);
//! * the foot the Froude-0.12 gait of Sec. 2.3.1.1 needs ([`FootGrowth`]);
//! * the NLP of the same model from the Sec. 7 guess and from the framework gait ([`NlpRun`]).

use super::DECIMALS;
use crate::models::five_link::NL;
use crate::planning::gcipm::paths::AnklePath;
use crate::planning::gcipm::{
    self, boundary, FrameworkError, FrameworkGait, FrameworkSpec, StartError,
};
use crate::planning::metrics::{self, PlanMetrics};
use crate::planning::{prepare, GaitSpec, PlanError};
use serde::Serialize;
use stride_solvers::sqp::Settings;

/// A framework gait and the planner's metrics of it.
#[derive(Clone, Copy, Debug)]
pub struct Case<'a> {
    /// The gait.
    pub gait: &'a FrameworkGait,
    /// Its metrics.
    pub metrics: &'a PlanMetrics,
}

/// Why a check could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ComparisonError {
    /// The framework failed where it must not (the boundary conditions, or the coarse grid).
    #[error("{0}")]
    Framework(#[from] FrameworkError),
    /// The swing-ankle quartic through Eq. 2.23's end slopes does not exist.
    #[error("the ankle path is undefined")]
    AnklePath,
    /// No point of the rounding box gave a gait.
    #[error("no BVP of the rounding scan converged")]
    Rounding,
    /// The NLP could not be built.
    #[error("{0}")]
    Nlp(#[from] PlanError),
    /// The framework gait gave no start point for the NLP.
    #[error("{0}")]
    NlpStart(#[from] StartError),
}

/// One NLP solve for the comparison.
#[derive(Clone, Debug, Serialize)]
pub struct NlpRun {
    /// Where it started.
    pub start: &'static str,
    /// The solver's status.
    pub status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Solve wall time \[s\].
    pub solve_time_s: f64,
    /// Objective at the end.
    pub objective: f64,
    /// Metrics at the end (`None` when they could not be evaluated).
    pub metrics: Option<PlanMetrics>,
}

/// The BVP with Eq. 2.23's velocities derived through the impact map.
#[derive(Clone, Debug, Serialize)]
pub struct ImpactMapAttempt {
    /// Task-space velocity right before touchdown `(Ẋ_hip, Ż_hip, ẋ_ankle, ż_ankle, θ̇₃)`
    /// \[m/s, rad/s\].
    pub pre_impact_velocity: [f64; NL],
    /// The joint rates there \[rad/s\].
    pub pre_impact_rates: [f64; NL],
    /// What the BVP from these velocities gave: the profiles, or why it failed.
    pub outcome: String,
    /// Lowest point `(x, z)` of the swing-ankle quartic through these end slopes \[m\].
    pub ankle_path_lowest: [f64; 2],
}

/// Ranges of `(a, b, c, d)` over the corners and centre of Table 2.3's rounding box.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RoundingScan {
    /// Half-width of the box in each velocity at `T⁻` \[m/s\].
    pub half_width: f64,
    /// BVPs solved.
    pub solved: usize,
    /// Smallest `(a, b, c, d)`.
    pub lo: [f64; 4],
    /// Largest `(a, b, c, d)`.
    pub hi: [f64; 4],
}

/// The foot the Froude-0.12 gait needs.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FootGrowth {
    /// Foot length that covers the biped's ZMP with the ankle where it is \[m\].
    pub biped_cover_length: f64,
    /// The same for the GCIPM's ZMP \[m\].
    pub gcipm_cover_length: f64,
    /// Ratio of the ZMP ranges, fast over reference, biped \[-\].
    pub biped_range_ratio: f64,
    /// The same, GCIPM \[-\].
    pub gcipm_range_ratio: f64,
}

/// Everything the checks found (`comparison.json`, without its stamp).
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// Eq. 2.23 through the impact map.
    pub impact_map: ImpactMapAttempt,
    /// Table 2.3's velocities at `T⁻` after the model's impact and relabelling.
    pub table_velocities_after_impact: [f64; NL],
    /// The rounding box of Table 2.3.
    pub rounding: RoundingScan,
    /// The reference gait's profiles.
    pub reference_profiles: gcipm::Profiles,
    /// The same on 100 intervals.
    pub profiles_n100: gcipm::Profiles,
    /// The reference gait's metrics.
    pub reference_metrics: PlanMetrics,
    /// The Froude-0.12 gait's metrics.
    pub fast_metrics: PlanMetrics,
    /// The Froude-0.12 gait's profiles.
    pub fast_profiles: gcipm::Profiles,
    /// The foot the Froude-0.12 gait needs.
    pub foot: FootGrowth,
    /// The NLP from the Sec. 7 guess, then from the framework gait.
    pub nlp: [NlpRun; 2],
}

/// Runs every check on the `reference` gait (planned from `spec`) and the Froude-0.12 gait
/// `fast`; the NLP is `nlp` solved with `settings`. `log` receives a line before each NLP
/// solve.
pub fn compare(
    spec: &FrameworkSpec,
    reference: Case<'_>,
    fast: Case<'_>,
    nlp: &GaitSpec,
    settings: &Settings,
    log: &dyn Fn(&str),
) -> Result<Comparison, ComparisonError> {
    let coarse = gcipm::plan(&FrameworkSpec {
        intervals: 100,
        ..spec.clone()
    })?;
    let impact_map = impact_map_attempt(spec)?;
    let rounding = rounding_scan(spec)?;
    let nlp = nlp_runs(nlp, settings, spec, log)?;
    Ok(Comparison {
        impact_map,
        table_velocities_after_impact: reference.gait.boundary.after_switch.velocity,
        rounding,
        reference_profiles: reference.gait.profiles,
        profiles_n100: coarse.profiles,
        reference_metrics: reference.metrics.clone(),
        fast_metrics: fast.metrics.clone(),
        fast_profiles: fast.gait.profiles,
        foot: foot_growth(reference, fast),
        nlp,
    })
}

/// The framework on the 3⁴ grid `v ± {0, 0.005}` of Table 2.3's four velocities at `T⁻` (100
/// intervals each).
pub fn rounding_scan(spec: &FrameworkSpec) -> Result<RoundingScan, ComparisonError> {
    let h = 0.5 * 10f64.powi(-DECIMALS);
    let base = spec
        .pre_impact_velocity
        .unwrap_or(gcipm::THESIS_PRE_IMPACT_VELOCITY);
    let mut scan = RoundingScan {
        half_width: h,
        solved: 0,
        lo: [f64::INFINITY; 4],
        hi: [f64::NEG_INFINITY; 4],
    };
    for corner in 0..81 {
        let mut v = base;
        let mut c = corner;
        for vi in v.iter_mut().take(4) {
            *vi += h * ((c % 3) as f64 - 1.0);
            c /= 3;
        }
        let gait = gcipm::plan(&FrameworkSpec {
            pre_impact_velocity: Some(v),
            intervals: 100,
            ..spec.clone()
        });
        if let Ok(g) = gait {
            let p = g.profiles.coefficients();
            for (i, v) in p.iter().enumerate() {
                scan.lo[i] = scan.lo[i].min(*v);
                scan.hi[i] = scan.hi[i].max(*v);
            }
            scan.solved += 1;
        }
    }
    if scan.solved == 0 {
        return Err(ComparisonError::Rounding);
    }
    Ok(scan)
}

/// Eq. 2.23 through the model's impact map, and the BVP from it.
pub fn impact_map_attempt(spec: &FrameworkSpec) -> Result<ImpactMapAttempt, ComparisonError> {
    let g = &spec.gait;
    let bc = boundary::boundary_conditions(
        &g.model,
        g.step_length,
        g.hip_height,
        &spec.initial_velocity,
        None,
    )?;
    let outcome = match gcipm::plan(&FrameworkSpec {
        pre_impact_velocity: None,
        ..spec.clone()
    }) {
        Ok(gait) => {
            let [a, b, c, d] = gait.profiles.coefficients();
            format!("the BVP converged: X_zmp = {a:.4} t {b:+.4}, Ḣ = {c:.4} t {d:+.4}")
        }
        Err(e) => e.to_string(),
    };
    let (start, end) = (&bc.start.velocity, &bc.before_impact.velocity);
    let path = AnklePath::new(
        g.step_length,
        g.clearance,
        start[3] / start[2],
        end[3] / end[2],
    )
    .ok_or(ComparisonError::AnklePath)?;
    let ankle_path_lowest = (0..=1000)
        .map(|k| {
            let x = g.step_length * (2.0 * k as f64 / 1000.0 - 1.0);
            [x, path.height(x)]
        })
        .fold([0.0, f64::INFINITY], |a, b| if b[1] < a[1] { b } else { a });
    Ok(ImpactMapAttempt {
        pre_impact_velocity: bc.before_impact.velocity,
        pre_impact_rates: bc.joint_before_impact.rates,
        outcome,
        ankle_path_lowest,
    })
}

/// The NLP of `spec` from the Sec. 7 guess and from the framework gait of `framework`.
pub fn nlp_runs(
    spec: &GaitSpec,
    settings: &Settings,
    framework: &FrameworkSpec,
    log: &dyn Fn(&str),
) -> Result<[NlpRun; 2], ComparisonError> {
    let prepared = prepare(spec)?;
    let from_framework = gcipm::nlp_start(&prepared.nlp, framework)?;
    let run = |start: &'static str, x0: &[f64]| {
        log(&format!(
            "gcipm-report: NLP ({}, N = {}) from {start}",
            spec.scheme.name(),
            spec.intervals
        ));
        let outcome = prepared.solve_from(x0, settings);
        let sol = outcome.solution.summary();
        let m = metrics::points(&prepared.nlp, sol.x)
            .ok()
            .and_then(|p| metrics::metrics(spec, &p).ok());
        NlpRun {
            start,
            status: outcome.solution.status(),
            iterations: sol.iterations,
            solve_time_s: sol.wall_time_s,
            objective: sol.objective,
            metrics: m,
        }
    };
    Ok([
        run("the Sec. 7 guess", &prepared.initial_guess),
        run("the framework gait", &from_framework),
    ])
}

/// Foot lengths and ZMP ranges of the Froude-0.12 case `fast` against the `reference`.
pub fn foot_growth(reference: Case<'_>, fast: Case<'_>) -> FootGrowth {
    let (rg, rm, fg, fm) = (reference.gait, reference.metrics, fast.gait, fast.metrics);
    let model = &rg.spec.gait.model;
    let cover = |lo: f64, hi: f64| model.heel.max(-lo) + model.toe.max(hi);
    let gcipm_range = |g: &FrameworkGait| {
        let (a, b) = (
            g.profiles.zmp_at(0.0),
            g.profiles.zmp_at(g.spec.gait.period),
        );
        (a.min(b), a.max(b))
    };
    let (rlo, rhi) = gcipm_range(rg);
    let (flo, fhi) = gcipm_range(fg);
    FootGrowth {
        biped_cover_length: cover(fm.zmp_min, fm.zmp_max),
        gcipm_cover_length: cover(flo, fhi),
        biped_range_ratio: (fm.zmp_max - fm.zmp_min) / (rm.zmp_max - rm.zmp_min),
        gcipm_range_ratio: (fhi - flo) / (rhi - rlo),
    }
}
