//! Reports of the framework planner (`stride plan --method gcipm`, `stride gcipm-report`): the
//! thesis's own checks of Sec. 2.3.1 as figures, its printed numbers beside ours as Markdown
//! tables, the files of one framework gait, and `results/five_link/gcipm.md`, the framework
//! beside the NLP optimum ([`write_report`]).
//!
//! * `gcipm_zmp.svg`: the ZMP of the GCIPM (the linear profile of Eq. 2.26) against the ZMP of
//!   the full biped under the inverse-dynamics torques, with the heel and toe (Fig. 2.8a);
//! * `gcipm_momentum.svg`: `Ḣ_Gy` of the GCIPM against the biped's (Fig. 2.8b).
//!
//! Figs. 2.9 (CMP and ZMP on the biped) and 2.10 (normalized ground force and the friction
//! needed) are the planner's `zmp_cmp.svg` and `grf.svg` ([`super::plan_figures`]).

use super::figures::{line_plot, FigureError, Provenance, Series, SeriesStyle};
use crate::models::five_link::NL;
use crate::planning::gcipm::FrameworkGait;
use crate::planning::metrics::PlanMetrics;
use crate::studies::thesis_ch2::{self, Row};
use std::fmt::Write;
use std::path::Path;

mod case;
mod comparison;

pub use case::{failure_json, framework_csv, summary_json, text, write_case, FrameworkRun};
pub use comparison::{markdown, write_report, FrameworkSource};

/// The figures [`write_figures`] adds to the planner's.
pub const FILES: [&str; 2] = ["gcipm_zmp.svg", "gcipm_momentum.svg"];

/// Writes [`FILES`] into `dir`.
pub fn write_figures(
    dir: &Path,
    made: &Provenance,
    gait: &FrameworkGait,
) -> Result<(), FigureError> {
    let model = &gait.spec.gait.model;
    let pts = &gait.points;
    let (t0, t1) = (0.0, gait.spec.gait.period);
    let level = |v: f64| vec![(t0, v), (t1, v)];
    line_plot(
        &dir.join(FILES[0]),
        made,
        "ZMP on the GCIPM and on the biped (cf. Fig. 2.8a)",
        "time t [s]",
        "x from the stance ankle [m]",
        &[
            Series::new(
                "GCIPM (Eq. 2.15)",
                pts.iter()
                    .map(|p| (p.t, gait.profiles.zmp_at(p.t)))
                    .collect(),
                SeriesStyle::Line,
            ),
            Series::new(
                "biped (inverse dynamics)",
                pts.iter().map(|p| (p.t, p.out.zmp())).collect(),
                SeriesStyle::Line,
            ),
            Series::new("heel", level(-model.heel), SeriesStyle::Dashed),
            Series::new("toe", level(model.toe), SeriesStyle::Dashed),
        ],
    )?;
    line_plot(
        &dir.join(FILES[1]),
        made,
        "Rate of centroidal angular momentum (cf. Fig. 2.8b)",
        "time t [s]",
        "Ḣ_Gy [N·m]",
        &[
            Series::new(
                "GCIPM (Eq. 2.17)",
                pts.iter()
                    .map(|p| (p.t, gait.profiles.momentum_rate_at(p.t)))
                    .collect(),
                SeriesStyle::Line,
            ),
            Series::new(
                "biped (inverse dynamics)",
                pts.iter().map(|p| (p.t, p.out.hdot)).collect(),
                SeriesStyle::Line,
            ),
        ],
    )
}

/// A Markdown table of thesis-versus-ours rows.
pub fn rows_table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| quantity | thesis | ours | ours − thesis | verdict |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        let verdict = if r.imposed {
            "input".to_string()
        } else if r.reproduced {
            "reproduced".to_string()
        } else {
            format!("missed by {:.3}", r.difference.abs())
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:+.4} | {verdict} |",
            r.quantity, r.thesis, r.ours, r.difference
        );
    }
    s
}

/// How many of the computed (not imposed) `rows` are reproduced, as "k of n computed values
/// reproduced".
pub fn tally(rows: &[Row]) -> String {
    let computed: Vec<&Row> = rows.iter().filter(|r| !r.imposed).collect();
    if computed.is_empty() {
        return "every value an input".into();
    }
    format!(
        "{} of {} computed values reproduced",
        computed.iter().filter(|r| r.reproduced).count(),
        computed.len()
    )
}

/// The thesis's numbers of one framework gait beside ours: Tables 2.3 and 2.4, Eq. 2.26 with
/// the ranges, CoT and Froude of Sec. 2.3.1, and the CMP–ZMP and friction checks.
pub fn thesis_tables(gait: &FrameworkGait, metrics: &PlanMetrics) -> String {
    let mut s = String::new();
    let t23 = thesis_ch2::table_2_3(gait);
    let t24 = thesis_ch2::table_2_4(gait);
    let numbers = thesis_ch2::gait_numbers(gait, metrics);
    let _ = writeln!(
        s,
        "### Table 2.3: boundary conditions ({})\n\n{}",
        tally(&t23),
        rows_table(&t23)
    );
    let _ = writeln!(
        s,
        "### Table 2.4: joint states at A (t = 0) and B (t = T⁻) ({})\n\n{}",
        tally(&t24),
        rows_table(&t24)
    );
    let half = thesis_ch2::rate_rounding_halfwidths(gait);
    let _ = writeln!(
        s,
        "The rates at B follow from Table 2.3's velocities at T⁻ through J*⁻¹. Those velocities are printed with two decimals; that rounding alone allows ±{:.3}, ±{:.3}, ±{:.3}, ±{:.3} rad/s in θ̇1, θ̇2, θ̇4, θ̇5 at B. Rates at B within that allowance of the thesis: {} of 4.\n",
        half[0],
        half[1],
        half[2],
        half[3],
        t24[12..]
            .iter()
            .zip(half)
            .filter(|(r, h)| r.difference.abs() <= *h)
            .count()
    );
    let _ = writeln!(
        s,
        "### Eq. 2.26 and the gait's numbers ({})\n\n{}",
        tally(&numbers),
        rows_table(&numbers)
    );
    let gcipm_ratio = thesis_ch2::gcipm_cmp_zmp_ratio(gait);
    let verdict = |ok: bool| if ok { "holds" } else { "does not hold" };
    let _ = writeln!(
        s,
        "Bounds the thesis states:\n\n\
         * CMP–ZMP separation on the GCIPM below {:.0} %: ours at most {:.2} % ({}).\n\
         * CMP–ZMP separation on the biped below {:.0} %: ours at most {:.2} % ({}).\n\
         * Friction needed: the thesis says the biped does not slip for μ above {}; ours needs μ ≥ {:.3} (the largest |F_x/F_z|), so the claim {}.\n\
         * Cost of transport per hip distance S_L (the body's real advance): {:.3}; positive work only (per 2 S_L): {:.3}.",
        100.0 * thesis_ch2::CMP_ZMP_BOUND[0],
        100.0 * gcipm_ratio,
        verdict(gcipm_ratio < thesis_ch2::CMP_ZMP_BOUND[0]),
        100.0 * thesis_ch2::CMP_ZMP_BOUND[1],
        100.0 * metrics.cmp_zmp_ratio_max,
        verdict(metrics.cmp_zmp_ratio_max < thesis_ch2::CMP_ZMP_BOUND[1]),
        thesis_ch2::FRICTION_NEEDED,
        metrics.friction_ratio_max,
        verdict(metrics.friction_ratio_max <= thesis_ch2::FRICTION_NEEDED),
        metrics.cot_mech_hipdist,
        metrics.cot_positive_work,
    );
    s
}

/// A five-vector with four decimals: `(a, b, c, d, e)`.
fn v5(v: &[f64; NL]) -> String {
    format!(
        "({:.4}, {:.4}, {:.4}, {:.4}, {:.4})",
        v[0], v[1], v[2], v[3], v[4]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_five_vector_has_four_decimals() {
        assert_eq!(
            v5(&[0.01, -0.02, 0.05, 0.0, 1.23456]),
            "(0.0100, -0.0200, 0.0500, 0.0000, 1.2346)"
        );
    }
}
