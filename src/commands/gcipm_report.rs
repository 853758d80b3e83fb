//! `stride gcipm-report [--out DIR]`: regenerates `results/five_link/gcipm.md` and the folders
//! beside it. It runs the framework planner on the reference case (Eq. 2.25) and on the
//! Froude-0.12 case (Sec. 2.3.1.1), derives Eq. 2.23's pre-impact velocities through the
//! model's impact map and tries the BVP with them, and solves the NLP of `stride plan` twice,
//! from the Sec. 7 guess and from the framework gait (about a minute in release mode).

use super::plan_gcipm::{metrics_of, write_outputs};
use super::{command_line, write_file, CommandError};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use stride::models::five_link::{NL, TORQUE_NAMES};
use stride::planning::gcipm::paths::AnklePath;
use stride::planning::gcipm::{self, boundary, FrameworkGait, FrameworkSpec};
use stride::planning::metrics::{self, PlanMetrics};
use stride::planning::prepare;
use stride::problem::{PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::figures::Provenance;
use stride::report::gcipm as report;
use stride::studies::thesis_ch2;

/// The fast case's problem file, relative to the project root.
const FAST_CASE: &str = "problems/five_link_fast.toml";

/// One NLP solve for the comparison.
#[derive(Clone, Debug, Serialize)]
struct NlpRun {
    start: &'static str,
    status: String,
    iterations: usize,
    solve_time_s: f64,
    objective: f64,
    metrics: Option<PlanMetrics>,
}

/// The BVP with Eq. 2.23's velocities derived through the impact map.
#[derive(Clone, Debug, Serialize)]
struct ImpactMapAttempt {
    pre_impact_velocity: [f64; NL],
    pre_impact_rates: [f64; NL],
    outcome: String,
    /// Lowest point `(x, z)` of the swing-ankle quartic through these end slopes \[m\].
    ankle_path_lowest: [f64; 2],
}

/// Everything `comparison.json` holds.
#[derive(Clone, Debug, Serialize)]
struct Comparison {
    impact_map: ImpactMapAttempt,
    table_velocities_after_impact: [f64; NL],
    rounding: RoundingScan,
    reference_profiles: gcipm::Profiles,
    profiles_n100: gcipm::Profiles,
    reference_metrics: PlanMetrics,
    fast_metrics: PlanMetrics,
    fast_profiles: gcipm::Profiles,
    foot: FootGrowth,
    nlp: [NlpRun; 2],
    generated_by: String,
}

/// Ranges of `(a, b, c, d)` over the corners and centre of Table 2.3's rounding box.
#[derive(Clone, Copy, Debug, Serialize)]
struct RoundingScan {
    /// Half-width of the box in each velocity at `T⁻` \[m/s\].
    half_width: f64,
    /// BVPs solved.
    solved: usize,
    /// Smallest `(a, b, c, d)`.
    lo: [f64; 4],
    /// Largest `(a, b, c, d)`.
    hi: [f64; 4],
}

/// The framework on the 3⁴ grid `v ± {0, 0.005}` of Table 2.3's four velocities at `T⁻` (100
/// intervals each).
fn rounding_scan(spec: &FrameworkSpec) -> Result<RoundingScan, CommandError> {
    let h = 0.5 * 10f64.powi(-thesis_ch2::DECIMALS);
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
        return Err(CommandError::Failed(
            "no BVP of the rounding scan converged".into(),
        ));
    }
    Ok(scan)
}

/// The foot the Froude-0.12 gait needs.
#[derive(Clone, Copy, Debug, Serialize)]
struct FootGrowth {
    /// Foot length that covers the biped's ZMP with the ankle where it is \[m\].
    biped_cover_length: f64,
    /// The same for the GCIPM's ZMP \[m\].
    gcipm_cover_length: f64,
    /// Ratio of the ZMP ranges, fast over reference, biped \[-\].
    biped_range_ratio: f64,
    /// The same, GCIPM \[-\].
    gcipm_range_ratio: f64,
}

/// Runs everything and writes the report; lists the files written.
pub fn run(out: &Path, made: &Provenance) -> Result<String, CommandError> {
    let start = Instant::now();
    let failed = |e: gcipm::FrameworkError| CommandError::Failed(e.to_string());
    let reference = PlanProblem::load(None)?;
    let fast = PlanProblem::load(Some(Path::new(FAST_CASE)))?;
    let ref_spec = reference.framework_spec();
    let ref_gait = gcipm::plan(&ref_spec).map_err(failed)?;
    let ref_metrics = metrics_of(&ref_gait)?;
    let fast_gait = gcipm::plan(&fast.framework_spec()).map_err(failed)?;
    let fast_metrics = metrics_of(&fast_gait)?;
    let dir = out.join("gcipm");
    write_outputs(
        &dir.join("ref_T1.5"),
        made,
        &ref_gait,
        &ref_metrics,
        &reference,
        FIVE_LINK_CH2_ORIGIN,
        start,
    )?;
    write_outputs(
        &dir.join("fast_T1.0"),
        made,
        &fast_gait,
        &fast_metrics,
        &fast,
        FAST_CASE,
        start,
    )?;
    let coarse = gcipm::plan(&FrameworkSpec {
        intervals: 100,
        ..ref_spec.clone()
    })
    .map_err(failed)?;
    let impact_map = impact_map_attempt(&ref_spec)?;
    let rounding = rounding_scan(&ref_spec)?;
    let nlp = nlp_runs(&reference)?;
    let comparison = Comparison {
        impact_map,
        table_velocities_after_impact: ref_gait.boundary.after_switch.velocity,
        rounding,
        reference_profiles: ref_gait.profiles,
        profiles_n100: coarse.profiles,
        reference_metrics: ref_metrics.clone(),
        fast_metrics: fast_metrics.clone(),
        fast_profiles: fast_gait.profiles,
        foot: foot_growth(&ref_gait, &ref_metrics, &fast_gait, &fast_metrics),
        nlp,
        generated_by: command_line(),
    };
    let json = serde_json::to_string_pretty(&comparison).expect("serializes") + "\n";
    write_file(&dir.join("comparison.json"), &json)?;
    let md = markdown(&comparison, &ref_gait);
    write_file(&out.join("gcipm.md"), &md)?;
    Ok(format!(
        "wrote {}\nwrote {}/ref_T1.5/, {}/fast_T1.0/, {}/comparison.json\n",
        out.join("gcipm.md").display(),
        dir.display(),
        dir.display(),
        dir.display()
    ))
}

/// Eq. 2.23 through the model's impact map, and the BVP from it.
fn impact_map_attempt(spec: &FrameworkSpec) -> Result<ImpactMapAttempt, CommandError> {
    let g = &spec.gait;
    let bc = boundary::boundary_conditions(
        &g.model,
        g.step_length,
        g.hip_height,
        &spec.initial_velocity,
        None,
    )
    .map_err(|e| CommandError::Failed(e.to_string()))?;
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
    .ok_or_else(|| CommandError::Failed("the ankle path is undefined".into()))?;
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

/// The NLP from the Sec. 7 guess and from the framework gait.
fn nlp_runs(problem: &PlanProblem) -> Result<[NlpRun; 2], CommandError> {
    let spec = problem.spec();
    let prepared = prepare(&spec).map_err(|e| CommandError::Input(e.to_string()))?;
    let settings = problem.settings();
    let from_framework =
        gcipm::nlp_start(&prepared.nlp, &problem.framework_spec()).map_err(CommandError::Failed)?;
    let run = |start: &'static str, x0: &[f64]| {
        eprintln!(
            "gcipm-report: NLP ({}, N = {}) from {start}",
            spec.scheme.name(),
            spec.intervals
        );
        let outcome = prepared.solve_from(x0, &settings);
        let sol = outcome.solution.summary();
        let m = metrics::points(&prepared.nlp, sol.x)
            .ok()
            .and_then(|p| metrics::metrics(&spec, &p).ok());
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

/// Foot lengths and ZMP ranges of the Froude-0.12 case against the reference.
fn foot_growth(
    rg: &FrameworkGait,
    rm: &PlanMetrics,
    fg: &FrameworkGait,
    fm: &PlanMetrics,
) -> FootGrowth {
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

/// `results/five_link/gcipm.md`.
fn markdown(c: &Comparison, rg: &FrameworkGait) -> String {
    let mut s = String::new();
    let v5 = |v: &[f64; NL]| {
        format!(
            "({:.4}, {:.4}, {:.4}, {:.4}, {:.4})",
            v[0], v[1], v[2], v[3], v[4]
        )
    };
    let rm = &c.reference_metrics;
    let _ = writeln!(
        s,
        "# The thesis's framework gait (GCIPM, Sec. 2.2) beside the NLP optimum\n"
    );
    let _ = writeln!(
        s,
        "Generated by `{}` from the data in `gcipm/` (`comparison.json`; each case folder holds the outputs of `stride plan --method gcipm`). Model and conventions: `docs/five_link_nlp.md` (angles from the upward vertical, origin at the stance ankle); CoT per distance 2 S_L and Froude with leg 0.7 m as there (Sec. 9.1).\n",
        c.generated_by
    );
    let _ = writeln!(s, "The framework (Sec. 2.2.6.2), as `stride plan --method gcipm` runs it: Table 2.1's postures by knee-forward inverse kinematics; the velocity boundary conditions (below); the hip cubic and swing-ankle quartic through their end points and end slopes Ż/Ẋ (Eqs. 2.11–2.14; Eq. 2.14's D' is misprinted, the conditions give −(σ₀+σ₁)/4); the GCIPM's balance and momentum residuals (Eqs. 2.16, 2.18) with M*, C*, G* by automatic differentiation (Appendix B, four entries misprinted, is the test oracle); the BVP of Eq. 2.20 with the eight conditions of Eq. 2.24 and the four profile coefficients as unknowns, collocated by Hermite–Simpson on {} intervals and solved by Newton with a sparse LU; then joint angles, rates and accelerations through J*, and inverse-dynamics torques on the five-link model.\n", rg.spec.intervals);

    let _ = writeln!(s, "## Eq. 2.23: the velocities right before touchdown\n");
    let im = &c.impact_map;
    let _ = writeln!(
        s,
        "Eq. 2.23 maps 𝕏̇(0) = {} back through the impact and the relabelling. With the model's plastic impact (benchmark Sec. 2.4; the map is invertible at the touchdown posture) the unique pre-impact state is 𝕏̇(T⁻) = {} (Ẋ_hip, Ż_hip, ẋ_ankle, ż_ankle, θ̇₃), i.e. joint rates {} rad/s. Its torso rate θ̇₃ = {:.3} rad/s contradicts the upright torso of Eq. 2.10, and the swing ankle would land at {:.3} m/s downwards. Its end slope ż/ẋ = {:.1} bends the swing-ankle quartic (Eq. 2.13) down to z = {:.3} m at x = {:.3} m, {} the ground and {} of a {:.1} m leg, so no framework gait can follow these conditions whatever the BVP does. The BVP from them: {}.\n",
        v5(&rg.boundary.start.velocity),
        v5(&im.pre_impact_velocity),
        v5(&im.pre_impact_rates),
        im.pre_impact_velocity[4],
        -im.pre_impact_velocity[3],
        im.pre_impact_velocity[3] / im.pre_impact_velocity[2],
        im.ankle_path_lowest[1],
        im.ankle_path_lowest[0],
        if im.ankle_path_lowest[1] < 0.0 { "below" } else { "above" },
        if rg.spec.gait.model.posture([0.0, rg.spec.gait.hip_height], im.ankle_path_lowest).is_none() { "out of reach" } else { "within reach" },
        rg.spec.gait.model.leg_length(),
        im.outcome
    );
    let _ = writeln!(
        s,
        "| task velocity | Table 2.3 at T⁻ | ours at T⁻ by Eq. 2.23 (impact map) | difference | Table 2.3's T⁻ after impact and relabelling | 𝕏̇(0) (Eq. 2.25) | difference |\n|---|---|---|---|---|---|---|"
    );
    for (i, name) in boundary::TASK_RATE_NAMES.iter().enumerate() {
        let (t, d) = (
            gcipm::THESIS_PRE_IMPACT_VELOCITY[i],
            im.pre_impact_velocity[i],
        );
        let (a, z) = (
            c.table_velocities_after_impact[i],
            rg.boundary.start.velocity[i],
        );
        let _ = writeln!(
            s,
            "| {name} | {t:.3} | {d:.4} | {:+.4} | {a:.4} | {z:.3} | {:+.4} |",
            d - t,
            a - z
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Table 2.3 prints 𝕏̇(T⁻) = {}. Through the model's impact and relabelling these become {}, not 𝕏̇(0): the swing foot lands almost at rest (impulse ({:.2e}, {:.2e}) N·s), so the hip keeps moving backwards and the new swing ankle starts at rest. **The thesis's gait is therefore not periodic through a plastic impact of this model; its matrix A of Eq. 2.22 is not this impact.** To reproduce the thesis's planner we impose Table 2.3's velocities at T⁻ (`[framework] pre_impact_velocity` in the problem files; `\"impact_map\"` selects the derivation above).\n",
        v5(&gcipm::THESIS_PRE_IMPACT_VELOCITY),
        v5(&c.table_velocities_after_impact),
        rg.boundary.impulse[0],
        rg.boundary.impulse[1]
    );

    let _ = writeln!(
        s,
        "## The reference gait (Eq. 2.25: S_L 0.15 m, Z_hip* 0.65 m, H_m 0.1 m, T 1.5 s)\n"
    );
    let _ = writeln!(s, "{}", report::thesis_tables(rg, rm));
    let p = &c.reference_profiles;
    let q = &c.profiles_n100;
    let _ = writeln!(
        s,
        "\nBVP: {} Newton iterations to a residual of {:.1e} ({} unknowns), {:.1} ms; inverse kinematics and dynamics {:.1} ms. Halving the grid (100 intervals) changes (a, b, c, d) by at most {:.1e}, so the misses above are not discretisation error.\n",
        rg.bvp.iterations,
        rg.bvp.residual,
        rg.bvp.unknowns,
        1e3 * rg.bvp.solve_time_s,
        1e3 * rg.bvp.joint_space_time_s,
        p.coefficients()
            .iter()
            .zip(q.coefficients())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    );
    let r = &c.rounding;
    let names = ["a", "b", "c", "d"];
    let ours = p.coefficients();
    let half = 0.5 * 10f64.powi(-thesis_ch2::DECIMALS);
    let missed: Vec<usize> = (0..4)
        .filter(|&i| (ours[i] - thesis_ch2::EQ_2_26[i]).abs() > half)
        .collect();
    // A missed coefficient is explained by rounding if the thesis's printed interval
    // [value − half, value + half] meets the range the rounding of Table 2.3 allows.
    let list = |idx: &[usize]| {
        if idx.is_empty() {
            "none".to_string()
        } else {
            idx.iter().map(|&i| names[i]).collect::<Vec<_>>().join(", ")
        }
    };
    let (explained, unexplained): (Vec<usize>, Vec<usize>) = missed
        .iter()
        .partition(|&&i| (r.lo[i] - half..=r.hi[i] + half).contains(&thesis_ch2::EQ_2_26[i]));
    let _ = writeln!(
        s,
        "Eq. 2.26 at its printed precision: {} reproduced, {} missed. Table 2.3's velocities at T⁻ are printed with two decimals; over the 3⁴ grid of the ±{} m/s box around them ({} BVPs on 100 intervals) the coefficients range over {}. A missed coefficient is explained by that rounding if its printed interval (±{half}) meets its range: explained {}; not explained {}. The GCIPM masses (torso at the hip, each leg at its ankle, as Fig. 2.3 says) are our reading.\n",
        (0..4).filter(|i| !missed.contains(i)).map(|i| names[i]).collect::<Vec<_>>().join(", "),
        if missed.is_empty() { "none".to_string() } else { missed.iter().map(|&i| names[i]).collect::<Vec<_>>().join(", ") },
        r.half_width,
        r.solved,
        (0..4).map(|i| format!("{} ∈ [{:.4}, {:.4}]", names[i], r.lo[i], r.hi[i])).collect::<Vec<_>>().join(", "),
        list(&explained),
        list(&unexplained),
    );
    let cot_counts = [rm.cot_mech, rm.cot_mech_hipdist, rm.cot_positive_work];
    let _ = writeln!(
        s,
        "The thesis does not define its cost of transport precisely (benchmark Sec. 9.9). Its \"about 0.50\" against ours counted three ways: {:.3} per 2 S_L, {:.3} per S_L, {:.3} positive work only per 2 S_L; {} of them rounds to 0.50.\n",
        cot_counts[0],
        cot_counts[1],
        cot_counts[2],
        match cot_counts.iter().filter(|v| (**v - thesis_ch2::COT).abs() <= 0.005).count() {
            0 => "none".to_string(),
            k => k.to_string(),
        }
    );

    let fm = &c.fast_metrics;
    let f = &c.foot;
    let base = rg.spec.gait.model.foot_length();
    let _ = writeln!(
        s,
        "## The Froude-0.12 case (Sec. 2.3.1.1: T = 1.0 s, the same step)\n"
    );
    let _ = writeln!(
        s,
        "Same file choices (Table 2.3's velocities at T⁻, which the thesis gives only for T = 1.5 s). Froude {:.3} (0.119 with leg 0.65 m); CoT {:.3} per 2 S_L. GCIPM ZMP {:.4} t {:+.4} m; biped ZMP [{:.4}, {:.4}] m against [{:.4}, {:.4}] m at T = 1.5 s.\n",
        fm.froude,
        fm.cot_mech,
        c.fast_profiles.zmp[0],
        c.fast_profiles.zmp[1],
        fm.zmp_min,
        fm.zmp_max,
        rm.zmp_min,
        rm.zmp_max
    );
    let growth = |l: f64| 100.0 * (l / base - 1.0);
    let _ = writeln!(s, "| measure of the foot the faster gait needs | biped ZMP | GCIPM ZMP | thesis |\n|---|---|---|---|");
    let _ = writeln!(
        s,
        "| foot covering the ZMP with the ankle in place [m] | {:.3} ({:+.0} %) | {:.3} ({:+.0} %) | 0.30 (+20 %) |",
        f.biped_cover_length,
        growth(f.biped_cover_length),
        f.gcipm_cover_length,
        growth(f.gcipm_cover_length)
    );
    let _ = writeln!(
        s,
        "| ZMP range, fast over reference | {:.2} ({:+.0} %) | {:.2} ({:+.0} %) | \"increases\", foot +20 % |\n",
        f.biped_range_ratio,
        100.0 * (f.biped_range_ratio - 1.0),
        f.gcipm_range_ratio,
        100.0 * (f.gcipm_range_ratio - 1.0)
    );
    let verdict = |pct: f64| {
        if (pct - 20.0).abs() <= 5.0 {
            "agrees with"
        } else {
            "does not agree with"
        }
    };
    let _ = writeln!(s, "The biped's covering foot grows by {:.0} %, which {} the thesis's \"about 20 %\" (read as 15–25 %).\n", growth(f.biped_cover_length), verdict(growth(f.biped_cover_length)));

    let _ = writeln!(
        s,
        "## The framework gait beside the NLP optimum (same model, same limits)\n"
    );
    let [cold, warm] = &c.nlp;
    let Some(nm) = cold.metrics.as_ref() else {
        let _ = writeln!(
            s,
            "The NLP from the Sec. 7 guess ended {} without metrics.",
            cold.status
        );
        return s;
    };
    let _ = writeln!(s, "NLP: `stride plan` (trap N = 40, minimum mechanical CoT with the benchmark's regularisation), {} after {} iterations.\n", cold.status, cold.iterations);
    let _ = writeln!(
        s,
        "| | framework (GCIPM) | NLP optimum | NLP limit |\n|---|---|---|---|"
    );
    let spec = &rg.spec.gait;
    let rows: [(&str, f64, f64, String); 8] = [
        (
            "mechanical CoT (per 2 S_L)",
            rm.cot_mech,
            nm.cot_mech,
            "minimised".into(),
        ),
        (
            "positive-work CoT",
            rm.cot_positive_work,
            nm.cot_positive_work,
            "—".into(),
        ),
        ("Froude", rm.froude, nm.froude, "fixed by S_L, T".into()),
        (
            "ZMP smallest [m]",
            rm.zmp_min,
            nm.zmp_min,
            format!("≥ {}", -spec.model.heel),
        ),
        (
            "ZMP largest [m]",
            rm.zmp_max,
            nm.zmp_max,
            format!("≤ {}", spec.model.toe),
        ),
        (
            "max CMP–ZMP / L_f",
            rm.cmp_zmp_ratio_max,
            nm.cmp_zmp_ratio_max,
            format!("≤ {}", spec.cmp_ratio),
        ),
        (
            "max friction ratio \\|F_x/F_z\\|",
            rm.friction_ratio_max,
            nm.friction_ratio_max,
            format!("≤ {}", spec.friction),
        ),
        (
            "min F_z / W",
            rm.min_fz_over_weight,
            nm.min_fz_over_weight,
            "> 0".into(),
        ),
    ];
    for (name, a, b, limit) in rows {
        let _ = writeln!(s, "| {name} | {a:.4} | {b:.4} | {limit} |");
    }
    for (j, name) in TORQUE_NAMES.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} \\|work\\| [J] / peak \\|τ\\| [N·m] | {:.4} / {:.3} | {:.4} / {:.3} | — |",
            name.replace('_', " "),
            rm.joint_abs_work[j],
            rm.joint_torque_peak[j],
            nm.joint_abs_work[j],
            nm.joint_torque_peak[j]
        );
    }
    let mid = rg.points[rg.points.len() / 2].out.swing_ankle[1];
    let knees =
        |p: &stride::planning::metrics::Point| [p.theta[0] - p.theta[1], p.theta[4] - p.theta[3]];
    let knee_ok = rg
        .points
        .iter()
        .all(|p| knees(p).iter().all(|k| (0.0..=spec.knee_max).contains(k)));
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    let _ = writeln!(
        s,
        "\nThe framework gait against the NLP's other rows: torso upright by construction; knees within [0, {}] rad: {}; swing ankle at t = T/2 {:.4} m, so the NLP's row ≥ H_m = {} m is met: {} (the framework puts H_m at x_ankle = 0, not at T/2); periodic through the impact: {} (after impact and relabelling {} against 𝕏̇(0)). The framework gait costs {:.1}× the optimum's mechanical CoT.\n",
        spec.knee_max,
        yes_no(knee_ok),
        mid,
        spec.clearance,
        yes_no(mid >= spec.clearance),
        yes_no(
            c.table_velocities_after_impact
                .iter()
                .zip(&rg.boundary.start.velocity)
                .all(|(a, b)| (a - b).abs() < 1e-6)
        ),
        v5(&c.table_velocities_after_impact),
        rm.cot_mech / nm.cot_mech
    );
    let _ = writeln!(s, "### Warm start\n\n| NLP start | status | SQP iterations | solve time [s] | objective |\n|---|---|---|---|---|");
    for r in [cold, warm] {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.6} |",
            r.start, r.status, r.iterations, r.solve_time_s, r.objective
        );
    }
    let _ = writeln!(
        s,
        "\nFrom the framework gait the SQP takes {} iterations against {} from the Sec. 7 guess ({:.2} s against {:.2} s); {}.",
        warm.iterations,
        cold.iterations,
        warm.solve_time_s,
        cold.solve_time_s,
        if (warm.objective - cold.objective).abs() <= 1e-6 * cold.objective.abs().max(1.0) {
            "both reach the same optimum"
        } else {
            "the optima differ"
        }
    );
    s
}
