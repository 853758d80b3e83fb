//! Figures of a parameter study (Figs. 3.5/3.6 of the thesis and the heel-off study): one
//! quantity against the continuation parameter, a line per branch, the thesis's Table 3.3/3.4
//! values as hollow squares in the branch's colour, and every point without a cycle marked by
//! what it is.
//!
//! Markers: filled circles on the line are cycles; a filled dot in a separate series marks
//! single-support heel-off, an open circle an unstable cycle (markers in black: the shape says
//! what, the line's colour which branch). A point without a cycle is drawn at the value of the
//! last cycle before it (the cell has no value of its own), at the parameter where its family
//! stops: ▲ a fold (the family turns back), ▼ a flip, ◆ running, ■ contact loss or a fall; a
//! point arclength continuation did not settle by its failure: + a posture change, × no
//! convergence.

use super::figures::{Series, SeriesStyle};
use crate::gait::GaitMetrics;
use crate::problem::parameters::{axis_label, lookup, value_label};
use crate::studies::census::FailureKind;
use crate::studies::family::Settlement;
use crate::studies::sweep::PointResult;
use crate::studies::thesis_tables;
use std::collections::BTreeMap;

/// A quantity of the study figures: its name (as in [`crate::problem::parameters::QUANTITIES`]
/// and the tables), the thesis figure that plots it, and how to read it from a cycle's metrics.
pub type Quantity = (&'static str, &'static str, fn(&GaitMetrics) -> f64);

/// The quantities of Figs. 3.5 a–c and 3.6 a–b, in file order.
pub const QUANTITIES: [Quantity; 5] = [
    ("step_length", "Fig. 3.5a", |m| m.step_length),
    ("step_period", "Fig. 3.5b", |m| m.step_period),
    ("froude", "Fig. 3.5c", |m| m.froude),
    ("w_act", "Fig. 3.6a", |m| m.w_act),
    ("cot", "Fig. 3.6b", |m| m.cot),
];

/// Legend label of the thesis overlay.
pub const THESIS_LABEL: &str = "thesis (Tables 3.3/3.4)";

/// Title, x label and y label of the figure of `quantity` against `x_name`; the title names
/// the thesis figure when the study `reproduces` it.
pub fn labels(quantity: &Quantity, x_name: &str, reproduces: bool) -> (String, String, String) {
    let meaning = lookup(quantity.0).map_or(quantity.0, |m| m.meaning);
    let x_symbol = lookup(x_name).map_or(x_name, |m| m.symbol);
    let mut title = format!("{meaning} versus {x_symbol}");
    if reproduces {
        title += &format!(" ({})", quantity.1);
    }
    if let Some(first) = title.get(..1) {
        title = first.to_uppercase() + &title[1..];
    }
    (title, axis_label(x_name), axis_label(quantity.0))
}

/// The marker style of one kind of mark and where it goes.
type Marks = (SeriesStyle, Vec<(f64, f64)>);

fn last_value(r: &PointResult) -> f64 {
    r.parameters.last().map_or(f64::NAN, |p| p.1)
}

/// The series of one study figure: a line per branch (named by its fixed parameters), the
/// thesis overlay where the study is the stiffness-ratio grid (`actuation.ratio` fixed per
/// branch, `actuation.k_ft` continued) and the markers of the module docs.
pub fn study_series(results: &[PointResult], quantity: &Quantity) -> Vec<Series> {
    let (name, _, get) = *quantity;
    let xy =
        |r: &PointResult| -> Option<(f64, f64)> { Some((last_value(r), get(r.metrics.as_ref()?))) };
    let mut by_branch: BTreeMap<usize, Vec<&PointResult>> = BTreeMap::new();
    for r in results {
        by_branch.entry(r.branch).or_default().push(r);
    }
    let mut series = Vec::new();
    let mut overlay = Vec::new();
    let mut marks: BTreeMap<&'static str, Marks> = BTreeMap::new();
    let mut mark = |label: &'static str, style: SeriesStyle, p: (f64, f64)| {
        let list = &mut marks.entry(label).or_insert((style, Vec::new())).1;
        if !list.contains(&p) {
            list.push(p);
        }
    };
    for (k, pts) in by_branch.values_mut().enumerate() {
        pts.sort_by(|a, b| last_value(a).total_cmp(&last_value(b)));
        let fixed = &pts[0].parameters[..pts[0].parameters.len().saturating_sub(1)];
        let label = fixed
            .iter()
            .map(|(n, v)| value_label(n, *v))
            .collect::<Vec<_>>()
            .join(", ");
        let line = pts
            .iter()
            .map(|r| {
                r.converged
                    .then(|| xy(r))
                    .flatten()
                    .unwrap_or((f64::NAN, f64::NAN))
            })
            .collect();
        series.push(Series::new(label, line, SeriesStyle::LineAndMarkers));
        if let Some(points) = thesis_points(fixed, pts, name) {
            overlay.push(Series::new("", points, SeriesStyle::HollowSquares).coloured(k));
        }
        let value_at = |x: f64| {
            pts.iter()
                .filter(|r| r.converged)
                .find(|r| last_value(r) == x)
                .and_then(|r| xy(r))
                .map(|p| p.1)
        };
        let mut last = None;
        for r in pts.iter() {
            if r.converged {
                let Some(p) = xy(r) else { continue };
                last = Some(p.1);
                if r.heel_off {
                    mark("single-support heel-off", SeriesStyle::Markers, p);
                }
                if !r.stable {
                    mark("unstable", SeriesStyle::OpenMarkers, p);
                }
                if r.period == 2 {
                    mark("period two", SeriesStyle::Markers, p);
                }
            } else if !r.settled.is_empty() {
                for s in &r.settled {
                    let (label, style, from, at) = match s {
                        Settlement::Fold { from, at } => (
                            "fold: the family turns back",
                            SeriesStyle::Triangles,
                            *from,
                            *at,
                        ),
                        Settlement::TurningPoint { from, at, .. } => (
                            "turning point of unknown type",
                            SeriesStyle::Triangles,
                            *from,
                            *at,
                        ),
                        Settlement::Flip { from, at, .. } => (
                            "flip: period doubling",
                            SeriesStyle::TrianglesDown,
                            *from,
                            *at,
                        ),
                        Settlement::Ends { from, at, reason } => {
                            let (label, style) = if FailureKind::of(reason) == FailureKind::Running
                            {
                                ("the family ends: running", SeriesStyle::Diamonds)
                            } else {
                                (
                                    "the family ends: contact loss or fall",
                                    SeriesStyle::Squares,
                                )
                            };
                            (label, style, *from, *at)
                        }
                        Settlement::Found { .. } => continue,
                    };
                    if let Some(y) = value_at(from) {
                        mark(label, style, (at, y));
                    }
                }
            } else if let Some(y) = last {
                let (label, style) = match FailureKind::of(&r.status) {
                    FailureKind::PostureChange => ("no cycle: posture change", SeriesStyle::Pluses),
                    FailureKind::Running => ("no cycle: running", SeriesStyle::Diamonds),
                    FailureKind::Fold => ("no cycle: fold", SeriesStyle::Triangles),
                    _ => ("no cycle: Newton did not converge", SeriesStyle::Crosses),
                };
                mark(label, style, (last_value(r), y));
            }
        }
    }
    if !overlay.is_empty() {
        series.extend(overlay);
        // One legend entry for the overlay, in black.
        series.push(Series::new(THESIS_LABEL, Vec::new(), SeriesStyle::HollowSquares).coloured(6));
    }
    // Markers in black: their shape says what they are, the line's colour which branch.
    for (label, (style, points)) in marks {
        series.push(Series::new(label, points, style).coloured(6));
    }
    series
}

/// The thesis's values of `quantity` on a branch whose fixed parameter is `actuation.ratio`
/// = one of the table's ratios and whose continuation parameter is `actuation.k_ft`.
fn thesis_points(
    fixed: &[(String, f64)],
    pts: &[&PointResult],
    quantity: &str,
) -> Option<Vec<(f64, f64)>> {
    let [(fixed_name, r)] = fixed else {
        return None;
    };
    let continued = pts[0].parameters.last().map(|p| p.0.as_str());
    if fixed_name != "actuation.ratio" || continued != Some("actuation.k_ft") {
        return None;
    }
    let row = thesis_tables::RATIOS
        .iter()
        .position(|t| (t - r).abs() < 1e-9)?;
    let table = thesis_tables::tables()
        .into_iter()
        .find(|t| t.name == quantity)?;
    Some(
        thesis_tables::STIFFNESSES
            .iter()
            .zip(table.values[row])
            .map(|(&k, v)| (k, v))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figures::line_plot;

    /// The points of the committed stiffness-ratio study (105 points, 12 without a cycle).
    fn study() -> Vec<PointResult> {
        let text = include_str!("../../results/stiffness_ratio/points.json");
        let v: serde_json::Value = serde_json::from_str(text).expect("points.json");
        serde_json::from_value(v["points"].clone()).expect("points")
    }

    #[test]
    fn thesis_overlay_sits_at_the_table_values_in_the_branch_colour() {
        let froude = QUANTITIES.iter().find(|q| q.0 == "froude").expect("froude");
        let series = study_series(&study(), froude);
        let overlay: Vec<&Series> = series
            .iter()
            .filter(|s| s.style == SeriesStyle::HollowSquares && s.name.is_empty())
            .collect();
        assert_eq!(overlay.len(), 5, "one overlay per ratio of the tables");
        // Froude numbers of Table 3.3 as printed (r = 1 and r = 10), typed here independently.
        let expect = [
            (0, [(0.1, 0.52), (0.2, 0.42), (0.3, 0.33)]),
            (4, [(0.1, 0.62), (0.2, 0.68), (0.3, 0.68)]),
        ];
        for (branch, points) in expect {
            let s = overlay[branch];
            assert_eq!(s.colour, Some(branch), "overlay in its branch's colour");
            assert_eq!(s.points, points.to_vec());
            assert_eq!(
                series[branch].name,
                ["r = 1", "r = 2.5", "r = 5", "r = 7.5", "r = 10"][branch]
            );
        }
        assert_eq!(
            series.iter().filter(|s| s.name == THESIS_LABEL).count(),
            1,
            "one legend entry for the overlay"
        );
    }

    #[test]
    fn failures_are_marked_by_kind() {
        let study = study();
        let cot = QUANTITIES.iter().find(|q| q.0 == "cot").expect("cot");
        let series = study_series(&study, cot);
        let named = |label: &str| series.iter().find(|s| s.name == label);
        // The census of this study (census.md): ten folds on four branches, marked once per
        // branch at the fold's K_ft, and no family that ends in running.
        let folds = named("fold: the family turns back").expect("folds marked");
        assert_eq!(folds.style, SeriesStyle::Triangles);
        assert_eq!(folds.points.len(), 4, "{:?}", folds.points);
        assert!(
            folds.points.iter().all(|p| p.0 > 0.1 && p.0 < 0.13),
            "{:?}",
            folds.points
        );
        assert!(named("the family ends: running").is_none());
        assert!(named("no cycle: Newton did not converge").is_none());
    }

    #[test]
    fn a_family_ending_in_running_is_marked_with_a_diamond() {
        // The study has no running end since the touchdown fix: turn one fold into one.
        let mut study = study();
        let failed = study
            .iter_mut()
            .find(|r| !r.settled.is_empty())
            .expect("a settled failure");
        let (from, at) = match failed.settled[0] {
            Settlement::Fold { from, at } => (from, at),
            ref other => panic!("expected a fold, got {other:?}"),
        };
        failed.settled = vec![Settlement::Ends {
            from,
            at,
            reason: "the family ends in running after SSP:L1TD:L2S".to_string(),
        }];
        let cot = QUANTITIES.iter().find(|q| q.0 == "cot").expect("cot");
        let series = study_series(&study, cot);
        let running = series
            .iter()
            .find(|s| s.name == "the family ends: running")
            .expect("running marked");
        assert_eq!(running.style, SeriesStyle::Diamonds);
        assert_eq!(running.points.len(), 1);
        assert!((running.points[0].0 - at).abs() < 1e-12);
    }

    #[test]
    fn the_study_figure_has_labels_with_units_and_fifteen_thesis_squares() {
        let dir = std::env::temp_dir().join(format!("stride-study-{}", std::process::id()));
        let path = dir.join("froude.svg");
        let froude = QUANTITIES.iter().find(|q| q.0 == "froude").expect("froude");
        let (title, x, y) = labels(froude, "actuation.k_ft", true);
        assert_eq!(x, "K_ft [N·m/rad]");
        assert!(y.ends_with("[–]"), "{y}");
        assert!(title.starts_with("Froude number"), "{title}");
        assert!(title.ends_with("(Fig. 3.5c)"), "{title}");
        line_plot(
            &path,
            &crate::report::figures::Provenance::library(),
            &title,
            &x,
            &y,
            &study_series(&study(), froude),
        )
        .expect("figure");
        let svg = std::fs::read_to_string(&path).expect("svg");
        // Hollow squares: 12 px rectangles with a stroke and no fill (the legend adds one).
        let hollow = svg
            .split("<rect")
            .skip(1)
            .filter(|r| r.contains("width=\"12\" height=\"12\"") && r.contains("fill=\"none\""))
            .count();
        assert_eq!(
            hollow,
            15 + 1,
            "three thesis values on each of five branches, one legend glyph"
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}
