//! SVG figures of a planned five-link gait (the plots of Chapter 2 of the thesis).
//!
//! All figures are drawn from the collocation points of a solution ([`Point`]: the nodes and,
//! for Hermite–Simpson, the interval midpoints, in time order) in the stance-ankle frame of the
//! model (x forward, z up, origin at the stance ankle), in the style of [`super::figures`].
//! [`write_all`] writes the files of [`FILES`]:
//!
//! * `paths.svg`: hip and swing-ankle paths (Fig. 2.4);
//! * `joint_angles.svg`: link angles over time (Fig. 2.5);
//! * `phase_portraits_stance.svg`, `phase_portraits_swing.svg`: link angle against rate for
//!   the stance and the swing leg (Fig. 2.6; the torso is held upright);
//! * `torques.svg`: joint torques over time;
//! * `zmp_cmp.svg`: ZMP and CMP over time within the foot, with the heel and toe limits and the
//!   CMP band `ZMP ± c L_f` (Figs. 2.8–2.9);
//! * `grf.svg`: normalized vertical force `F_z/W` and friction ratio `F_x/F_z` with `±μ`
//!   (Fig. 2.10);
//! * `stick_figure.svg`: the biped at evenly spaced nodes, overlaid, later frames darker.

use super::figures::{
    chart_builder, draw_mesh, equal_aspect_layout, finish_legend, finite_extent, legend_box_px,
    line_plot, padded, render, titled, FigureError, Glyph, LegendEntry, Provenance, Series,
    SeriesStyle, GROUND, LEG1, LEG2, WIDTH,
};
use crate::models::five_link::{FiveLink, ANGLE_NAMES, LINK_NAMES, NL, TORQUE_NAMES};
use crate::planning::metrics::Point;
use crate::planning::GaitSpec;
use plotters::prelude::*;
use std::path::Path;

/// The files [`write_all`] writes.
pub const FILES: [&str; 8] = [
    "paths.svg",
    "joint_angles.svg",
    "phase_portraits_stance.svg",
    "phase_portraits_swing.svg",
    "torques.svg",
    "zmp_cmp.svg",
    "grf.svg",
    "stick_figure.svg",
];

/// Number of frames of `stick_figure.svg` (fewer if there are fewer nodes).
pub const STICK_FRAMES: usize = 9;

/// Time axis label.
const TIME: &str = "time t [s]";

/// `f` at every point.
fn curve(points: &[Point], f: impl Fn(&Point) -> (f64, f64)) -> Vec<(f64, f64)> {
    points.iter().map(f).collect()
}

/// Horizontal lines at `levels` across the time span of `points`, as one series broken
/// between the levels.
fn levels(points: &[Point], levels: &[f64]) -> Vec<(f64, f64)> {
    let (t0, t1) = finite_extent(points.iter().map(|p| p.t)).unwrap_or((0.0, 0.0));
    let mut out = Vec::new();
    for &v in levels {
        out.extend([(t0, v), (t1, v), (f64::NAN, f64::NAN)]);
    }
    out
}

/// `f` of each link of `links` (indices 0..5), one line per link, labelled by its angle.
fn per_link(
    points: &[Point],
    links: &[usize],
    f: impl Fn(&Point, usize) -> (f64, f64),
) -> Vec<Series> {
    links
        .iter()
        .map(|&i| {
            Series::new(
                format!("{} {}", ANGLE_NAMES[i], LINK_NAMES[i]),
                curve(points, |p| f(p, i)),
                SeriesStyle::Line,
            )
        })
        .collect()
}

/// Writes every figure of [`FILES`] into `dir` for the solution with collocation points
/// `points` of problem `spec`.
///
/// # Errors
/// [`FigureError::NoData`] if `points` holds no finite data; drawing and I/O errors.
pub fn write_all(
    dir: &Path,
    made: &Provenance,
    spec: &GaitSpec,
    points: &[Point],
) -> Result<(), FigureError> {
    motion_figures(dir, made, points)?;
    torque_figure(dir, made, points)?;
    ground_figures(dir, made, spec, points)?;
    stick_frames(dir, made, spec, points)
}

/// The paths of hip and swing ankle, the link angles, and the phase portraits of both legs
/// ([`FILES`] 0–3).
fn motion_figures(dir: &Path, made: &Provenance, points: &[Point]) -> Result<(), FigureError> {
    line_plot(
        &dir.join(FILES[0]),
        made,
        "Hip and swing-ankle paths (cf. Fig. 2.4)",
        "x from the stance ankle [m]",
        "z [m]",
        &[
            Series::new(
                "hip",
                curve(points, |p| (p.out.hip[0], p.out.hip[1])),
                SeriesStyle::LineAndMarkers,
            ),
            Series::new(
                "swing ankle",
                curve(points, |p| (p.out.swing_ankle[0], p.out.swing_ankle[1])),
                SeriesStyle::LineAndMarkers,
            ),
        ],
    )?;
    line_plot(
        &dir.join(FILES[1]),
        made,
        "Link angles from the upward vertical (cf. Fig. 2.5)",
        TIME,
        "θ [rad]",
        &per_link(points, &[0, 1, 2, 3, 4], |p, i| (p.t, p.theta[i])),
    )?;
    for (file, leg, links) in [(FILES[2], "stance", [0, 1]), (FILES[3], "swing", [3, 4])] {
        line_plot(
            &dir.join(file),
            made,
            &format!("Phase portraits of the {leg} leg (cf. Fig. 2.6)"),
            "θ [rad]",
            "dθ/dt [rad/s]",
            &per_link(points, &links, |p, i| (p.theta[i], p.omega[i])),
        )?;
    }
    Ok(())
}

/// The joint torques ([`FILES`] 4).
fn torque_figure(dir: &Path, made: &Provenance, points: &[Point]) -> Result<(), FigureError> {
    let torques: Vec<Series> = (0..NL)
        .map(|j| {
            Series::new(
                format!("τ{} {}", j + 1, TORQUE_NAMES[j].replace('_', " ")),
                curve(points, |p| (p.t, p.tau[j])),
                SeriesStyle::Line,
            )
        })
        .collect();
    line_plot(
        &dir.join(FILES[4]),
        made,
        "Joint torques",
        TIME,
        "τ [N·m]",
        &torques,
    )
}

/// ZMP and CMP in the stance foot, and the ground reaction against the friction cone
/// ([`FILES`] 5–6).
fn ground_figures(
    dir: &Path,
    made: &Provenance,
    spec: &GaitSpec,
    points: &[Point],
) -> Result<(), FigureError> {
    let model = &spec.model;
    let band = spec.cmp_ratio * model.foot_length();
    let band_edges: Vec<(f64, f64)> = curve(points, |p| (p.t, p.out.zmp() + band))
        .into_iter()
        .chain([(f64::NAN, f64::NAN)])
        .chain(curve(points, |p| (p.t, p.out.zmp() - band)))
        .collect();
    line_plot(
        &dir.join(FILES[5]),
        made,
        "ZMP and CMP in the stance foot (cf. Figs. 2.8–2.9)",
        TIME,
        "x from the stance ankle [m]",
        &[
            Series::new(
                "ZMP",
                curve(points, |p| (p.t, p.out.zmp())),
                SeriesStyle::Line,
            ),
            Series::new(
                "CMP",
                curve(points, |p| (p.t, p.out.cmp())),
                SeriesStyle::Line,
            ),
            Series::new(
                "heel and toe",
                levels(points, &[-model.heel, model.toe]),
                SeriesStyle::Dashed,
            ),
            Series::new(
                format!("ZMP ± {:.0} % of the foot", 100.0 * spec.cmp_ratio),
                band_edges,
                SeriesStyle::Dashed,
            ),
        ],
    )?;
    let weight = model.weight();
    line_plot(
        &dir.join(FILES[6]),
        made,
        "Ground reaction (cf. Fig. 2.10)",
        TIME,
        "ratio [–]",
        &[
            Series::new(
                "Fz / W",
                curve(points, |p| (p.t, p.out.grf[1] / weight)),
                SeriesStyle::Line,
            ),
            Series::new(
                "Fx / Fz",
                curve(points, |p| (p.t, p.friction_ratio())),
                SeriesStyle::Line,
            ),
            Series::new(
                format!("±μ = ±{}", spec.friction),
                levels(points, &[-spec.friction, spec.friction]),
                SeriesStyle::Dashed,
            ),
        ],
    )
}

/// [`STICK_FRAMES`] postures at nodes spread evenly over the step ([`FILES`] 7).
fn stick_frames(
    dir: &Path,
    made: &Provenance,
    spec: &GaitSpec,
    points: &[Point],
) -> Result<(), FigureError> {
    let nodes: Vec<&Point> = points.iter().filter(|p| !p.midpoint).collect();
    let frames = STICK_FRAMES.min(nodes.len());
    let chosen: Vec<[f64; NL]> = (0..frames)
        .map(|i| {
            let k = if frames > 1 {
                (i * (nodes.len() - 1) + (frames - 1) / 2) / (frames - 1)
            } else {
                0
            };
            nodes[k].theta
        })
        .collect();
    stick_figure(
        &dir.join(FILES[7]),
        made,
        &spec.model,
        &chosen,
        "Stick figures over one step (stance-ankle frame)",
    )
}

/// Writes the biped in the postures `frames` (link angles \[rad\]), overlaid in the stance-ankle
/// frame with equal scales on both axes: stance leg blue, swing leg vermillion, torso black,
/// earlier frames lighter; the stance foot from `−heel` to `toe` and the ground line in grey.
///
/// # Errors
/// [`FigureError::NoData`] if no frame has finite angles; drawing and I/O errors.
pub fn stick_figure(
    path: &Path,
    made: &Provenance,
    model: &FiveLink,
    frames: &[[f64; NL]],
    title: &str,
) -> Result<(), FigureError> {
    let joints: Vec<[[f64; 2]; 6]> = frames
        .iter()
        .filter(|th| th.iter().all(|v| v.is_finite()))
        .map(|th| model.joint_positions(th))
        .collect();
    let xs = joints
        .iter()
        .flatten()
        .map(|p| p[0])
        .chain([-model.heel, model.toe]);
    let zs = joints.iter().flatten().map(|p| p[1]).chain([0.0]);
    let (Some((x0, x1)), Some((z0, z1)), false) =
        (finite_extent(xs), finite_extent(zs), joints.is_empty())
    else {
        return Err(FigureError::NoData(format!(
            "stick figure {title:?}: no posture with finite angles among {}",
            frames.len()
        )));
    };
    let labels = ["stance leg", "swing leg", "torso", "stance foot"];
    let styles = [
        LEG1.stroke_width(3),
        LEG2.stroke_width(3),
        BLACK.stroke_width(3),
        GROUND.stroke_width(5),
    ];
    let entries: Vec<LegendEntry<'_>> = labels
        .iter()
        .zip(styles)
        .map(|(label, style)| LegendEntry {
            label,
            glyph: Glyph::Line(style),
        })
        .collect();
    let headroom = legend_box_px(&labels).1 + 10.0;
    let layout = equal_aspect_layout(padded(x0, x1, "x")?, padded(z0, z1, "z")?, headroom, title)?;
    let (xr, zr) = (layout.x.clone(), layout.y.clone());
    render(path, made, (WIDTH, layout.canvas_height), |root| {
        let body = titled(root, title)?;
        let mut chart = chart_builder(&body).build_cartesian_2d(xr.clone(), zr)?;
        draw_mesh(&mut chart, "x [m]", "z [m]")?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(xr.start, 0.0), (xr.end, 0.0)],
            GROUND.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(-model.heel, 0.0), (model.toe, 0.0)],
            styles[3],
        )))?;
        let mut obstacles = Vec::new();
        for (f, j) in joints.iter().enumerate() {
            let alpha = 0.3 + 0.7 * (f + 1) as f64 / joints.len() as f64;
            let at = |i: usize| (j[i][0], j[i][1]);
            // Joints: stance ankle, stance knee, hip, head, swing knee, swing ankle.
            let parts = [
                (vec![at(0), at(1), at(2)], LEG1),
                (vec![at(2), at(4), at(5)], LEG2),
                (vec![at(2), at(3)], BLACK),
            ];
            for (line, colour) in parts {
                obstacles.push(line.clone());
                chart.draw_series(std::iter::once(PathElement::new(
                    line,
                    colour.mix(alpha).stroke_width(3),
                )))?;
            }
            chart.draw_series(std::iter::once(Circle::new(
                at(2),
                4,
                BLACK.mix(alpha).filled(),
            )))?;
        }
        finish_legend(&mut chart, None, &entries, &obstacles)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::guess::initial_guess;
    use crate::planning::metrics::points;
    use crate::planning::nlp::GaitNlp;
    use crate::planning::Scheme;

    #[test]
    fn every_figure_is_written_for_both_schemes() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let spec = GaitSpec::reference(10, scheme);
            let nlp = GaitNlp::new(spec.clone()).unwrap();
            let w = initial_guess(&nlp).unwrap();
            let pts = points(&nlp, &w).unwrap();
            let dir = std::env::temp_dir().join(format!(
                "stride-plan-figures-{}-{}",
                std::process::id(),
                scheme.name()
            ));
            write_all(&dir, &Provenance::library(), &spec, &pts).unwrap();
            for f in FILES {
                let svg = std::fs::read_to_string(dir.join(f)).unwrap();
                assert!(
                    svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
                    "{f}"
                );
            }
            let zmp = std::fs::read_to_string(dir.join("zmp_cmp.svg")).unwrap();
            for label in ["ZMP", "CMP", "heel and toe", "ZMP ± 14 % of the foot"] {
                assert!(zmp.contains(label), "{label}");
            }
            let sticks = std::fs::read_to_string(dir.join("stick_figure.svg")).unwrap();
            // One hip dot per frame.
            assert_eq!(sticks.matches("<circle").count(), STICK_FRAMES);
            let _ = std::fs::remove_dir_all(dir);
        }
    }

    #[test]
    fn stick_figure_rejects_empty_input() {
        let path = std::env::temp_dir().join("stride-plan-sticks-empty.svg");
        let model = FiveLink::default();
        assert!(matches!(
            stick_figure(&path, &Provenance::library(), &model, &[], "empty"),
            Err(FigureError::NoData(_))
        ));
        assert!(matches!(
            stick_figure(
                &path,
                &Provenance::library(),
                &model,
                &[[f64::NAN; NL]],
                "nan"
            ),
            Err(FigureError::NoData(_))
        ));
    }
}
