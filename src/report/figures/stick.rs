//! Stick figures of the walker (Fig. 3.4).

use super::*;

// ---------------------------------------------------------------------------------------------
// Stick figures (Fig. 3.4).

/// Smallest and largest height \[px\] of the plotting area of [`stick_figures`].
pub(super) const STICK_MIN_PLOT_H: f64 = 160.0;
pub(super) const STICK_MAX_PLOT_H: f64 = 1000.0;

/// The positions needed to draw one snapshot.
pub(super) struct Pose {
    /// [`Kinematics::points`] (hip, leg masses, foot masses, heel/toe 1, heel/toe 2) \[m\].
    points: [[f64; 2]; 9],
    /// Ankle 1 and ankle 2 \[m\].
    ankles: [[f64; 2]; 2],
}

pub(super) fn pose(geometry: &Geometry, q: &[f64; NQ]) -> Option<Pose> {
    if !q.iter().all(|v| v.is_finite()) {
        return None;
    }
    let points: [[f64; 2]; 9] = geometry.points(q);
    let l = geometry.leg_length;
    let ankle = |i: usize| [q[0] + l * q[THETA + i].sin(), q[1] - l * q[THETA + i].cos()];
    let ankles = [ankle(0), ankle(1)];
    let all_finite = points
        .iter()
        .chain(ankles.iter())
        .all(|p| p[0].is_finite() && p[1].is_finite());
    all_finite.then_some(Pose { points, ankles })
}

/// Indices of the samples closest to `frames` times evenly spaced over the finite time span
/// of the usable samples (`usable[i]`), ascending and without repetitions.
pub(super) fn frame_indices(samples: &[Sample], usable: &[bool], frames: usize) -> Vec<usize> {
    let candidates: Vec<usize> = (0..samples.len())
        .filter(|&i| usable[i] && samples[i].t.is_finite())
        .collect();
    let Some((t0, t1)) = finite_extent(candidates.iter().map(|&i| samples[i].t)) else {
        return Vec::new();
    };
    let mut chosen: Vec<usize> = (0..frames)
        .filter_map(|k| {
            let target = if frames > 1 {
                t0 + (t1 - t0) * k as f64 / (frames - 1) as f64
            } else {
                t0
            };
            candidates.iter().copied().min_by(|&a, &b| {
                let da = (samples[a].t - target).abs();
                let db = (samples[b].t - target).abs();
                da.total_cmp(&db)
            })
        })
        .collect();
    chosen.sort_unstable();
    chosen.dedup();
    chosen
}

/// Axis ranges and canvas height for an equal-aspect chart 800 px wide.
#[derive(Clone, Debug, PartialEq)]
pub(in crate::report) struct EqualAspect {
    /// x range \[m\].
    pub(in crate::report) x: Range<f64>,
    /// y range \[m\].
    pub(in crate::report) y: Range<f64>,
    /// Canvas height \[px\].
    pub(in crate::report) canvas_height: u32,
    /// Size of the plotting area \[px\].
    pub(super) plot: (u32, u32),
}

/// Widens `xr` or `yr` (about their centres) and picks the canvas height so that a chart built
/// by [`chart_builder`] below [`titled`] `title` on an 800 px wide canvas has the same metres per pixel on
/// both axes, with `headroom` \[px\] added above `yr` and the plotting-area height kept within
/// [`STICK_MIN_PLOT_H`, `STICK_MAX_PLOT_H`].
pub(in crate::report) fn equal_aspect_layout(
    xr: Range<f64>,
    mut yr: Range<f64>,
    headroom: f64,
    title: &str,
) -> Result<EqualAspect, FigureError> {
    // Plot-area overhead (caption, label areas, margins) is independent of the canvas size:
    // measure it on a dry run.
    let (plot_w, overhead_h) = {
        let mut scratch = String::new();
        let root = SVGBackend::with_string(&mut scratch, (WIDTH, HEIGHT)).into_drawing_area();
        let body = titled(&root, title)?;
        let chart = chart_builder(&body).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
        let (w, h) = chart.plotting_area().dim_in_pixel();
        (w, HEIGHT.saturating_sub(h))
    };
    if plot_w == 0 {
        return Err(FigureError::Drawing("no room for the plotting area".into()));
    }
    let metres_per_px = (xr.end - xr.start) / f64::from(plot_w);
    yr.end += headroom * metres_per_px;
    let plot_h = ((yr.end - yr.start) / metres_per_px)
        .clamp(STICK_MIN_PLOT_H, STICK_MAX_PLOT_H)
        .round();
    // Make both scales equal exactly, widening whichever range is short.
    let scale = ((xr.end - xr.start) / f64::from(plot_w)).max((yr.end - yr.start) / plot_h);
    let widen = |r: Range<f64>, span: f64| {
        let mid = 0.5 * (r.start + r.end);
        (mid - 0.5 * span)..(mid + 0.5 * span)
    };
    // `plot_h` is within [STICK_MIN_PLOT_H, STICK_MAX_PLOT_H], so the cast is exact.
    let plot_h_px = plot_h as u32;
    Ok(EqualAspect {
        x: widen(xr, scale * f64::from(plot_w)),
        y: widen(yr, scale * plot_h),
        canvas_height: overhead_h + plot_h_px,
        plot: (plot_w, plot_h_px),
    })
}

/// Writes stick figures of the walker (Fig. 3.4 of the thesis) to `path`: `frames` snapshots
/// at times evenly spaced over the trajectory (each the sample nearest to its target time;
/// repeated picks are drawn once), each drawn at its true x position.
///
/// Each snapshot shows the legs hip → ankle, each foot as the closed outline
/// heel – ankle – toe – heel (so the sole heel–toe is included), the hip as a black dot and
/// the leg and foot masses as small dots; leg 1 is blue and leg 2 vermillion (Okabe–Ito). The
/// ground line y = 0 is drawn in grey. Both axes are in metres with the same scale
/// (metres per pixel): the canvas is 800 px wide and its height follows from the data extent
/// (the plotting area is kept between 160 px and 1000 px high by widening the shorter range).
/// Samples with non-finite coordinates are never chosen.
///
/// # Errors
/// [`FigureError::InvalidArgument`] if `frames == 0`; [`FigureError::NoData`] if no sample has
/// finite coordinates and time; [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or
/// writing fails.
pub fn stick_figures(
    path: &Path,
    made: &Provenance,
    samples: &[Sample],
    geometry: &Geometry,
    frames: usize,
    title: &str,
) -> Result<(), FigureError> {
    if frames == 0 {
        return Err(FigureError::InvalidArgument(
            "stick figures need at least one frame".into(),
        ));
    }
    let poses: Vec<Option<Pose>> = samples.iter().map(|s| pose(geometry, &s.q)).collect();
    let usable: Vec<bool> = poses.iter().map(Option::is_some).collect();
    let chosen: Vec<StickPose> = frame_indices(samples, &usable, frames)
        .into_iter()
        .filter_map(|i| poses[i].as_ref())
        .map(|p| {
            let at = |k: usize| p.points[k];
            let leg = |l: usize| StickLeg {
                lines: vec![
                    vec![at(0), p.ankles[l]],
                    vec![at(5 + 2 * l), p.ankles[l], at(6 + 2 * l), at(5 + 2 * l)],
                ],
                dots: vec![(at(1 + l), 4), (at(3 + l), 3)],
            };
            StickPose {
                hip: at(0),
                legs: [leg(0), leg(1)],
            }
        })
        .collect();
    if chosen.is_empty() {
        return Err(FigureError::NoData(format!(
            "stick figures {title:?}: no sample with finite time and coordinates among {}",
            samples.len()
        )));
    }
    let marks = event_marks(samples, geometry, |p| (p[0], 0.0));
    stick_poses(path, made, &chosen, &[], &marks, title)
}

/// A contact event of a simulated walk, from the normal forces of consecutive samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ContactEvent {
    /// A heel lands.
    HeelStrike,
    /// A heel leaves the ground while its toe stays (single- or double-support heel-off).
    HeelOff,
    /// A foot leaves the ground (its last point lifts).
    ToeOff,
}

impl ContactEvent {
    /// Legend label.
    pub fn label(self) -> &'static str {
        match self {
            ContactEvent::HeelStrike => "heel strike",
            ContactEvent::HeelOff => "heel-off",
            ContactEvent::ToeOff => "toe-off",
        }
    }

    pub(super) fn style(self) -> SeriesStyle {
        match self {
            ContactEvent::HeelStrike => SeriesStyle::TrianglesDown,
            ContactEvent::HeelOff => SeriesStyle::Triangles,
            ContactEvent::ToeOff => SeriesStyle::Diamonds,
        }
    }
}

/// Legend label of the swing-foot-below-ground marker.
pub const SCUFFING_LABEL: &str = "swing foot below ground (scuffing: no knees, Ch. 3 assumption b)";

/// Contact events `(sample index, physical contact point 0–3, event)`: a point whose normal
/// force turns positive (a heel: heel strike) or returns to zero (a heel with its toe still
/// down: heel-off; the foot's last point: toe-off).
pub fn contact_events(samples: &[Sample]) -> Vec<(usize, usize, ContactEvent)> {
    let on = |s: &Sample, k: usize| s.normal[k] > 0.0;
    let mut events = Vec::new();
    for (i, w) in samples.windows(2).enumerate() {
        let (a, b) = (&w[0], &w[1]);
        for foot in 0..2 {
            let (heel, toe) = (2 * foot, 2 * foot + 1);
            if !on(a, heel) && on(b, heel) {
                events.push((i + 1, heel, ContactEvent::HeelStrike));
            }
            let was_down = on(a, heel) || on(a, toe);
            let is_down = on(b, heel) || on(b, toe);
            if was_down && !is_down {
                let last = if on(a, toe) { toe } else { heel };
                events.push((i + 1, last, ContactEvent::ToeOff));
            } else if on(a, heel) && !on(b, heel) && on(b, toe) {
                events.push((i + 1, heel, ContactEvent::HeelOff));
            }
        }
    }
    events
}

/// Marker series of a walk's contact events (at `place` of the contact point's position, e.g.
/// its foot on the ground line) and of its swing-foot scuffing (the deepest point of each
/// stretch where a foot off the ground has a heel or toe more than 1 mm below it), black.
pub(super) fn event_marks(
    samples: &[Sample],
    geometry: &Geometry,
    place: impl Fn(&[f64; 2]) -> (f64, f64),
) -> Vec<Series> {
    let contact = |i: usize, k: usize| -> Option<[f64; 2]> {
        let q = &samples[i].q;
        q.iter()
            .all(|v| v.is_finite())
            .then(|| geometry.points(q)[FIRST_CONTACT_POINT + k])
    };
    let mut by_kind: BTreeMap<ContactEvent, Vec<(f64, f64)>> = BTreeMap::new();
    for (i, k, event) in contact_events(samples) {
        if let Some(p) = contact(i, k) {
            by_kind.entry(event).or_default().push(place(&p));
        }
    }
    let mut marks: Vec<Series> = by_kind
        .into_iter()
        .map(|(e, pts)| Series::new(e.label(), pts, e.style()).coloured(6))
        .collect();
    let mut scuffs = Vec::new();
    for foot in 0..2 {
        let mut deepest: Option<(f64, [f64; 2])> = None;
        for (i, s) in samples.iter().enumerate() {
            let swinging = s.normal[2 * foot] <= 0.0 && s.normal[2 * foot + 1] <= 0.0;
            let low = [2 * foot, 2 * foot + 1]
                .into_iter()
                .filter_map(|k| contact(i, k))
                .min_by(|a, b| a[1].total_cmp(&b[1]));
            match low {
                Some(p) if swinging && p[1] < -1e-3 => {
                    if deepest.is_none_or(|(d, _)| p[1] < d) {
                        deepest = Some((p[1], p));
                    }
                }
                _ => {
                    if let Some((_, p)) = deepest.take() {
                        scuffs.push((p[0], p[1]));
                    }
                }
            }
        }
        if let Some((_, p)) = deepest {
            scuffs.push((p[0], p[1]));
        }
    }
    if !scuffs.is_empty() {
        marks.push(Series::new(SCUFFING_LABEL, scuffs, SeriesStyle::Crosses).coloured(1));
    }
    marks
}

/// Vertical distance \[px\] between rows of stacked stick-figure labels.
const LABEL_ROW_PX: f64 = 22.0;

/// How many rows (of [`LABEL_ROW_PX`]) each label is raised above its point so that no two
/// overlap: labels in order of x, each raised until its box (estimated width, 22 px tall,
/// centred above its point; `px` maps metres to pixels, y down) clears every box placed before.
fn label_row_assignment(
    labels: &[([f64; 2], String)],
    px: impl Fn([f64; 2]) -> (f64, f64),
) -> Vec<usize> {
    let mut order: Vec<usize> = (0..labels.len()).collect();
    order.sort_by(|&a, &b| labels[a].0[0].total_cmp(&labels[b].0[0]));
    let mut placed: Vec<[f64; 4]> = Vec::new();
    let mut rows = vec![0; labels.len()];
    for i in order {
        let (at, text) = &labels[i];
        let half = text_width_px(text, LEGEND_SIZE) / 2.0 + 6.0;
        let (x, y) = px(*at);
        let mut row = 0;
        let boxed = |row: usize| {
            let bottom = y - LABEL_ROW_PX * row as f64;
            [x - half, bottom - LABEL_ROW_PX, x + half, bottom]
        };
        while placed.iter().any(|p| {
            let b = boxed(row);
            b[0] < p[2] && p[0] < b[2] && b[1] < p[3] && p[1] < b[3]
        }) {
            row += 1;
        }
        placed.push(boxed(row));
        rows[i] = row;
    }
    rows
}

/// One leg of a [`StickPose`]: polylines (the first drawn thick, the others thinner) and mass
/// dots with their radii \[px\], positions in metres.
#[derive(Clone, Debug, Default)]
pub struct StickLeg {
    /// Polylines `[x, y]` \[m\]: the leg, then feet or other outlines.
    pub lines: Vec<Vec<[f64; 2]>>,
    /// Mass dots: position \[m\] and radius \[px\].
    pub dots: Vec<([f64; 2], u32)>,
}

/// One snapshot of a planar biped: the hip and the two legs (leg 1 blue, leg 2 vermillion).
#[derive(Clone, Debug, Default)]
pub struct StickPose {
    /// Hip \[m\].
    pub hip: [f64; 2],
    /// Leg 1, leg 2.
    pub legs: [StickLeg; 2],
}

/// Writes snapshots `poses` of a planar biped to `path` at their true positions, on equal axes
/// (metres per pixel the same on both), with the ground line y = 0, a legend for the two legs
/// and optional text labels `(position [m], text)` placed above the snapshots they name.
///
/// # Errors
/// [`FigureError::NoData`] if no pose has finite coordinates; [`FigureError::Drawing`] /
/// [`FigureError::Io`] if rendering or writing fails.
pub fn stick_poses(
    path: &Path,
    made: &Provenance,
    poses: &[StickPose],
    labels: &[([f64; 2], String)],
    marks: &[Series],
    title: &str,
) -> Result<(), FigureError> {
    let xy = || {
        poses.iter().flat_map(|p| {
            std::iter::once(p.hip).chain(p.legs.iter().flat_map(|l| {
                l.lines
                    .iter()
                    .flatten()
                    .copied()
                    .chain(l.dots.iter().map(|d| d.0))
            }))
        })
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(xy().map(|p| p[0])),
        finite_extent(xy().map(|p| p[1]).chain([0.0])),
    ) else {
        return Err(FigureError::NoData(format!(
            "stick figures {title:?}: no finite coordinates in {} poses",
            poses.len()
        )));
    };
    let marked = || marks.iter().flat_map(|m| m.points.iter().copied());
    let (x0, x1) = finite_extent(marked().map(|p| p.0).chain([x0, x1])).unwrap_or((x0, x1));
    let (y0, y1) = finite_extent(marked().map(|p| p.1).chain([y0, y1])).unwrap_or((y0, y1));
    let (xr, yr) = (padded(x0, x1, "x")?, padded(y0, y1, "y")?);
    let mut entries = vec![
        LegendEntry {
            label: "leg 1",
            glyph: Glyph::Line(LEG1.stroke_width(3)),
        },
        LegendEntry {
            label: "leg 2",
            glyph: Glyph::Line(LEG2.stroke_width(3)),
        },
    ];
    entries.extend(marks.iter().map(|m| LegendEntry {
        label: &m.name,
        glyph: Glyph::Series(m.style, palette(m.colour.unwrap_or(6))),
    }));

    // Headroom above the figures for the legend box and the labels, which are stacked in as
    // many rows as keep them apart (placed on a first layout's pixel scale, which the headroom
    // does not change).
    let legend_labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
    let headroom_for = |rows: usize| {
        legend_box_px(&legend_labels).1
            + if labels.is_empty() {
                10.0
            } else {
                40.0 + LABEL_ROW_PX * rows.saturating_sub(1) as f64
            }
    };
    let first = equal_aspect_layout(xr.clone(), yr.clone(), headroom_for(1), title)?;
    let scale = f64::from(first.plot.0) / (first.x.end - first.x.start);
    let label_rows = label_row_assignment(labels, |[x, y]| {
        ((x - first.x.start) * scale, (first.y.end - y) * scale)
    });
    let rows = label_rows.iter().max().map_or(0, |r| r + 1);
    let layout = equal_aspect_layout(xr, yr, headroom_for(rows), title)?;
    let (xr, yr, height) = (layout.x, layout.y, layout.canvas_height);
    let (gx0, gx1) = (xr.start, xr.end);

    render(path, made, (WIDTH, height), |root| {
        let body = titled(root, title)?;
        let mut chart = chart_builder(&body).build_cartesian_2d(xr, yr)?;
        draw_mesh(&mut chart, "x [m]", "y [m]")?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(gx0, 0.0), (gx1, 0.0)],
            GROUND.stroke_width(3),
        )))?;
        // Leg 2 below leg 1 (as if leg 1 were nearer to the viewer).
        let mut obstacles = Vec::new();
        let pt = |p: &[f64; 2]| (p[0], p[1]);
        for (leg, colour) in [(1usize, LEG2), (0usize, LEG1)] {
            let mut elements: Vec<DynElement<'static, _, (f64, f64)>> = Vec::new();
            for p in poses {
                for (k, line) in p.legs[leg].lines.iter().enumerate() {
                    let run: Vec<(f64, f64)> = line.iter().map(pt).collect();
                    obstacles.push(run.clone());
                    let width = if k == 0 { 3 } else { 2 };
                    elements.push(PathElement::new(run, colour.stroke_width(width)).into_dyn());
                }
                for (at, radius) in &p.legs[leg].dots {
                    elements.push(Circle::new(pt(at), *radius, colour.filled()).into_dyn());
                }
            }
            chart.draw_series(elements)?;
        }
        chart.draw_series(
            poses
                .iter()
                .map(|p| Circle::new(pt(&p.hip), 5, BLACK.filled())),
        )?;
        let style = TextStyle::from((FONT, LEGEND_SIZE).into_font())
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        // Labels centred above their point, stacked in rows so that none overlaps another, and
        // shifted to stay within the plotting area.
        let area = chart.plotting_area();
        let (left, right) = {
            let pixels = area.get_pixel_range().0;
            (pixels.start, pixels.end)
        };
        for ((at, text), row) in labels.iter().zip(&label_rows) {
            let (px, py) = area.map_coordinate(&pt(at));
            let half = (text_width_px(text, LEGEND_SIZE) / 2.0).ceil() as i32;
            let px = px.clamp(left + half, (right - half).max(left + half));
            let py = py - (LABEL_ROW_PX * *row as f64).round() as i32;
            root.draw(&Text::new(text.clone(), (px, py), style.clone()))?;
        }
        for m in marks {
            let colour = palette(m.colour.unwrap_or(6));
            chart.draw_series(series_elements(&m.points, m.style, colour))?;
        }
        finish_legend(&mut chart, None, &entries, &obstacles)?;
        Ok(())
    })
}
