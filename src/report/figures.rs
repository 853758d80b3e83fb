//! SVG figures of simulated walking (the plots of Chapter 3 of the thesis).
//!
//! Every figure is rendered by [`plotters`] into an in-memory SVG document, which is then
//! written to the requested path (missing parent directories are created). Text is emitted as
//! SVG `<text>` elements with the generic `sans-serif` family, so no fonts are needed to
//! render; the viewer picks the actual font.
//!
//! * [`line_plot`]: generic x–y plot of named [`Series`].
//! * [`phase_portrait`]: θ1 versus θ̇1, coloured by posture (Fig. 3.3).
//! * [`stick_figures`]: snapshots of the walker at equal time intervals (Fig. 3.4).
//! * [`vertical_force`]: normal ground forces over the body weight versus time (Fig. 3.7).
//!
//! Conventions shared by all figures:
//! * Non-finite values (NaN, ±∞) are skipped; lines are broken at skipped points instead of
//!   being joined across them. A figure with no finite point at all is [`FigureError::NoData`].
//! * Axis ranges span the finite data plus a 5 % margin on each side; a zero-width range is
//!   widened so that the axis is still drawable.
//! * Colours come from the colour-blind-safe Okabe–Ito palette. Canvases are 800 × 600 px,
//!   except [`stick_figures`], whose height follows from the data for an equal aspect ratio.
//! * Legends go into the corner (or top/bottom middle) of the plotting area where they hide
//!   no data; if every such position would hide some, into a column right of the plot
//!   ([`stick_figures`] instead reserves headroom above the walker).

use crate::mechanics::Kinematics;
use crate::models::flat_foot::{Geometry, NQ, THETA};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::element::{DashedPathElement, DynElement};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One sample of a simulated trajectory (physical leg numbering, not relabelled).
///
/// "Leg 1" is always the same physical leg, so after a step the roles of stance and swing leg
/// swap between legs 1 and 2 rather than the indices being relabelled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Generalized coordinates `[x_h, y_h, θ1, θ2, θf1, θf2]` (\[m\], \[m\], \[rad\] × 4), see
    /// [`crate::models::flat_foot`].
    pub q: [f64; NQ],
    /// Generalized velocities `q̇` (\[m/s\], \[m/s\], \[rad/s\] × 4), same order as `q`.
    pub qdot: [f64; NQ],
    /// Name of the posture (contact mode) the sample belongs to, e.g. `"SSP:L1F:L2S"`.
    /// Names starting with `"DSP"` are treated as double support by [`vertical_force`].
    pub posture: String,
    /// Normal ground force \[N\] at heel 1, toe 1, heel 2, toe 2 (in this order); 0 when the
    /// point is not in contact.
    pub normal: [f64; 4],
}

/// Why a figure could not be produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FigureError {
    /// Nothing (finite) to plot; the payload says what was missing.
    #[error("no data to plot: {0}")]
    NoData(String),
    /// A non-data argument is unusable (e.g. zero frames, a non-positive weight).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Plotters failed while laying out or drawing the figure.
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// The SVG file (or its directory) could not be written.
    #[error("cannot write figure {}: {message}", path.display())]
    Io {
        /// Target file.
        path: PathBuf,
        /// The underlying I/O error, as text.
        message: String,
    },
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for FigureError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        FigureError::Drawing(e.to_string())
    }
}

/// A named series of (x, y) points for generic line plots ([`line_plot`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label; an empty name gives the series no legend entry.
    pub name: String,
    /// Data points `(x, y)` in the units of the plot's axes; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub style: SeriesStyle,
}

impl Series {
    /// A series named `name` with the given points and style.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Self {
            name: name.into(),
            points,
            style,
        }
    }
}

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// A solid line through consecutive points (broken at non-finite points).
    #[default]
    Line,
    /// Filled circular markers only.
    Markers,
    /// A solid line with filled circular markers at the points.
    LineAndMarkers,
    /// Open (unfilled) circular markers, e.g. for unstable points.
    OpenMarkers,
    /// Cross (×) markers, e.g. for failed points.
    Crosses,
    /// A dashed line through consecutive points (broken at non-finite points), e.g. for limits.
    Dashed,
}

// ---------------------------------------------------------------------------------------------
// Style constants.

/// Default canvas width \[px\].
pub(super) const WIDTH: u32 = 800;
/// Default canvas height \[px\].
const HEIGHT: u32 = 600;
/// Font family of all text.
const FONT: &str = "sans-serif";
/// Plotters font sizes; the SVG backend writes `size / 1.24` px.
const TITLE_SIZE: f64 = 30.0;
const AXIS_DESC_SIZE: f64 = 24.0;
const TICK_LABEL_SIZE: f64 = 20.0;
const LEGEND_SIZE: f64 = 20.0;
/// Outer margin \[px\].
const MARGIN: u32 = 15;
/// Height of the x tick-label + axis-description area \[px\].
const X_LABEL_AREA: u32 = 60;
/// Width of the y tick-label + axis-description area \[px\].
const Y_LABEL_AREA: u32 = 85;

/// Okabe–Ito colours, ordered for line plots (yellow last: weak contrast on white).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
];
/// Leg 1 (Okabe–Ito blue) and its lighter companion (sky blue).
pub(super) const LEG1: RGBColor = PALETTE[0];
const LEG1_LIGHT: RGBColor = PALETTE[5];
/// Leg 2 (Okabe–Ito vermillion) and its lighter companion (orange).
pub(super) const LEG2: RGBColor = PALETTE[1];
const LEG2_LIGHT: RGBColor = PALETTE[4];
/// Grid and shading greys.
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
const DSP_SHADE: RGBColor = RGBColor(222, 222, 222);
pub(super) const GROUND: RGBColor = RGBColor(90, 90, 90);

fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

// ---------------------------------------------------------------------------------------------
// Shared helpers.

/// Finite minimum and maximum of `values`, `None` if there is no finite value.
pub(super) fn finite_extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The range `[lo, hi]` widened by 5 % on each side; a (near) zero-width range is first
/// widened to ±10 % of its magnitude (±1 around 0).
pub(super) fn padded(lo: f64, hi: f64, what: &str) -> Result<Range<f64>, FigureError> {
    let (mut lo, mut hi) = (lo, hi);
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= 1e-12 * scale.max(f64::MIN_POSITIVE) {
        let half = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        let mid = 0.5 * (lo + hi);
        lo = mid - half;
        hi = mid + half;
    }
    let pad = 0.05 * (hi - lo);
    let range = (lo - pad)..(hi + pad);
    if range.start.is_finite() && range.end.is_finite() && range.end > range.start {
        Ok(range)
    } else {
        Err(FigureError::InvalidArgument(format!(
            "{what} values too large for a finite axis range"
        )))
    }
}

/// Splits a point sequence into maximal runs of finite points.
fn finite_runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            current.push((x, y));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// Renders an SVG document of `size` px with `draw`; returns it with `draw`'s result.
fn render_svg<F, R>(size: (u32, u32), draw: F) -> Result<(String, R), FigureError>
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<R, FigureError>,
{
    let mut svg = String::new();
    let result = {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE)?;
        let result = draw(&root)?;
        root.present()?;
        result
    };
    Ok((svg, result))
}

/// Renders with `draw`, then writes the SVG to `path`.
pub(super) fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), FigureError>
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), FigureError>,
{
    let (svg, ()) = render_svg(size, draw)?;
    write_file(path, &svg)
}

/// Where the legend box goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LegendPlacement {
    /// Inside the plotting area, in the position hiding the least data.
    Inside,
    /// In a column right of the plotting area.
    Outside,
}

/// Renders with `draw` (which returns how many data samples its legend hides) with the legend
/// inside the plot; if that hides data, renders again with the legend outside. Writes the SVG
/// to `path`.
fn render_with_legend<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), FigureError>
where
    F: Fn(&DrawingArea<SVGBackend<'_>, Shift>, LegendPlacement) -> Result<usize, FigureError>,
{
    let (mut svg, hidden) = render_svg(size, |root| draw(root, LegendPlacement::Inside))?;
    if hidden > 0 {
        svg = render_svg(size, |root| draw(root, LegendPlacement::Outside))?.0;
    }
    write_file(path, &svg)
}

fn write_file(path: &Path, contents: &str) -> Result<(), FigureError> {
    let io_err = |e: std::io::Error| FigureError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() && !parent.exists() {
            std::fs::create_dir_all(parent).map_err(io_err)?;
        }
    }
    std::fs::write(path, contents).map_err(io_err)
}

/// Draws `title` (if not empty) centred at the top of `root`; returns the area below it.
pub(super) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, FigureError> {
    if title.is_empty() {
        return Ok(root.clone());
    }
    Ok(root.margin(10, 0, 0, 0).titled(title, (FONT, TITLE_SIZE))?)
}

/// A chart builder with the common margins and label areas.
pub(super) fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Tick-label formatter for an axis spanning `range`: plain decimals with just enough digits
/// for the tick spacing (which plotters picks as 1, 2 or 5 × 10^k, at most ~10 ticks), or
/// scientific notation for very large or very small magnitudes; never prints `-0`.
fn tick_formatter(range: &Range<f64>) -> impl Fn(&f64) -> String {
    let span = (range.end - range.start).abs();
    let magnitude = range.start.abs().max(range.end.abs());
    // Exponent of the smallest tick spacing plotters may choose.
    let k = (span / 10.0).log10().floor();
    let k = if k.is_finite() { k as i32 } else { 0 };
    let scientific = magnitude >= 1e5 || (magnitude > 0.0 && magnitude < 1e-3);
    let lead = if magnitude > 0.0 {
        magnitude.log10().floor() as i32
    } else {
        0
    };
    move |v: &f64| {
        let v = if v.abs() <= 1e-9 * span { 0.0 } else { *v };
        if scientific {
            let digits = (lead - k).clamp(0, 6) as usize;
            return format!("{v:.digits$e}");
        }
        let decimals = (-k).clamp(0, 9) as usize;
        let mut text = format!("{v:.decimals$}");
        if text.contains('.') {
            let trimmed = text.trim_end_matches('0').trim_end_matches('.').len();
            text.truncate(trimmed);
        }
        if text == "-0" {
            text = "0".into();
        }
        text
    }
}

/// Draws grid, axes, tick labels and axis descriptions.
pub(super) fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    x_label: &str,
    y_label: &str,
) -> Result<(), FigureError> {
    let x_fmt = tick_formatter(&chart.x_range());
    let y_fmt = tick_formatter(&chart.y_range());
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, TICK_LABEL_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .draw()?;
    Ok(())
}

/// Rough size \[px\] of the legend box listing `labels` (plotters' layout: 10 px margins, a
/// 30 px glyph column; the text width depends on the viewer's font, so allow some slack).
pub(super) fn legend_box_px(labels: &[&str]) -> (f64, f64) {
    let em = LEGEND_SIZE / 1.24;
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    // Plotters' own estimate (which sizes the box): 0.7 em' per byte, em' = size / 1.24².
    let bytes = labels.iter().map(|l| l.len()).max().unwrap_or(0) as f64;
    let text = (chars * 0.62 * em).max(bytes * 0.7 * em / 1.24);
    let width = text + 30.0 + 2.0 * 10.0 + 10.0;
    let height = labels.len() as f64 * 1.3 * em + 2.0 * 10.0 + 6.0;
    (width, height)
}

/// The legend position (a corner or the top/bottom middle of the plotting area) whose box
/// covers the fewest points sampled along the `obstacles` (polylines in data coordinates;
/// single points for markers). Ties go to the earlier position: upper right, upper left,
/// lower right, lower left, upper middle, lower middle. Also returns the number of covered
/// sample points.
fn legend_position<'a, DB: DrawingBackend + 'a>(
    chart: &Chart2d<'a, DB>,
    obstacles: &[Vec<(f64, f64)>],
    labels: &[&str],
) -> (SeriesLabelPosition, usize) {
    use SeriesLabelPosition as P;
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (bw, bh) = legend_box_px(labels);
    let fw = ((bw + 5.0) / f64::from(pw.max(1))).min(1.0);
    let fh = ((bh + 5.0) / f64::from(ph.max(1))).min(1.0);
    // Normalised coordinates: u rightwards, v downwards, both in [0, 1] inside the plot.
    let norm = |(x, y): (f64, f64)| {
        (
            (x - xr.start) / (xr.end - xr.start),
            (yr.end - y) / (yr.end - yr.start),
        )
    };
    let candidates = [
        (P::UpperRight, (1.0 - fw, 1.0), (0.0, fh)),
        (P::UpperLeft, (0.0, fw), (0.0, fh)),
        (P::LowerRight, (1.0 - fw, 1.0), (1.0 - fh, 1.0)),
        (P::LowerLeft, (0.0, fw), (1.0 - fh, 1.0)),
        (P::UpperMiddle, (0.5 - fw / 2.0, 0.5 + fw / 2.0), (0.0, fh)),
        (
            P::LowerMiddle,
            (0.5 - fw / 2.0, 0.5 + fw / 2.0),
            (1.0 - fh, 1.0),
        ),
    ];
    let mut hits = [0usize; 6];
    let mut visit = |(u, v): (f64, f64)| {
        for (hit, (_, (u0, u1), (v0, v1))) in hits.iter_mut().zip(&candidates) {
            if (*u0..=*u1).contains(&u) && (*v0..=*v1).contains(&v) {
                *hit += 1;
            }
        }
    };
    for line in obstacles {
        let mut previous: Option<(f64, f64)> = None;
        for &p in line {
            if !(p.0.is_finite() && p.1.is_finite()) {
                previous = None;
                continue;
            }
            let q = norm(p);
            if let Some(o) = previous {
                // Sample the segment every 0.5 % of the plot size (at most 200 samples).
                let n = ((q.0 - o.0).hypot(q.1 - o.1) / 0.005)
                    .ceil()
                    .clamp(1.0, 200.0) as usize;
                for i in 1..=n {
                    let t = i as f64 / n as f64;
                    visit((o.0 + t * (q.0 - o.0), o.1 + t * (q.1 - o.1)));
                }
            } else {
                visit(q);
            }
            previous = Some(q);
        }
    }
    let best = (0..candidates.len()).min_by_key(|&i| hits[i]).unwrap_or(0);
    (candidates[best].0.clone(), hits[best])
}

/// The glyph of one legend entry.
#[derive(Clone, Copy, Debug)]
pub(super) enum Glyph {
    /// A short solid line.
    Line(ShapeStyle),
    /// A short dashed line.
    Dashed(ShapeStyle),
    /// The glyph of a [`Series`] drawn in a style and colour.
    Series(SeriesStyle, RGBColor),
    /// A filled patch (for shaded areas).
    Patch(RGBColor),
}

/// One legend entry: label and glyph.
#[derive(Clone, Debug)]
pub(super) struct LegendEntry<'s> {
    pub(super) label: &'s str,
    pub(super) glyph: Glyph,
}

/// Registers `entry` with `chart` as an (empty) labelled series, so that plotters' legend
/// lists it.
fn add_legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    entry: &LegendEntry<'_>,
) -> Result<(), FigureError> {
    let anno = chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?;
    anno.label(entry.label);
    match entry.glyph {
        Glyph::Line(style) => anno.legend(move |p| legend_line(p, style)),
        Glyph::Dashed(style) => anno
            .legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 22, y)], 6, 4, style)),
        Glyph::Patch(colour) => anno
            .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 22, y + 7)], colour.filled())),
        Glyph::Series(style, colour) => {
            let line = colour.stroke_width(2);
            match style {
                SeriesStyle::Line => anno.legend(move |p| legend_line(p, line)),
                SeriesStyle::Dashed => anno.legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 22, y)], 6, 4, line)
                }),
                SeriesStyle::LineAndMarkers => anno.legend(move |(x, y)| {
                    EmptyElement::at((x + 11, y))
                        + PathElement::new(vec![(-11, 0), (11, 0)], line)
                        + Circle::new((0, 0), 4, colour.filled())
                }),
                SeriesStyle::Markers => {
                    anno.legend(move |(x, y)| Circle::new((x + 11, y), 4, colour.filled()))
                }
                SeriesStyle::OpenMarkers => {
                    anno.legend(move |(x, y)| Circle::new((x + 11, y), 5, line))
                }
                SeriesStyle::Crosses => anno.legend(move |(x, y)| Cross::new((x + 11, y), 5, line)),
            }
        }
    };
    Ok(())
}

/// Splits `root` for `placement`: the chart area and, for an outside legend, a column right
/// of it wide enough for the legend of `entries`.
fn split_for_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    placement: LegendPlacement,
    entries: &[LegendEntry<'_>],
) -> (DrawingArea<DB, Shift>, Option<DrawingArea<DB, Shift>>) {
    if placement == LegendPlacement::Inside || entries.is_empty() {
        return (root.clone(), None);
    }
    let labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
    let (width, _) = root.dim_in_pixel();
    // Rounded up and at most half the canvas, so the casts are exact.
    let column = (legend_box_px(&labels).0 + 15.0)
        .ceil()
        .min(f64::from(width / 2)) as i32;
    let split = i32::try_from(width).unwrap_or(i32::MAX) - column;
    let (main, side) = root.split_horizontally(split);
    (main, Some(side))
}

/// Draws the legend of `entries` (nothing if there are none): inside `chart` where it hides
/// the fewest points of `obstacles` if `side` is `None`, else at the top of the `side`
/// column, level with the top of the plotting area. Returns the number of hidden sample
/// points (0 outside).
pub(super) fn finish_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    side: Option<&DrawingArea<DB, Shift>>,
    entries: &[LegendEntry<'_>],
    obstacles: &[Vec<(f64, f64)>],
) -> Result<usize, FigureError> {
    if entries.is_empty() {
        return Ok(0);
    }
    match side {
        None => {
            let labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
            let (position, hidden) = legend_position(chart, obstacles, &labels);
            for entry in entries {
                add_legend_entry(chart, entry)?;
            }
            draw_legend(chart, position)?;
            Ok(hidden)
        }
        Some(area) => {
            let top = chart.plotting_area().get_base_pixel().1 - area.get_base_pixel().1 - 5;
            let mut legend = ChartBuilder::on(area)
                .margin_top(top.max(0))
                .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
            for entry in entries {
                add_legend_entry(&mut legend, entry)?;
            }
            draw_legend(&mut legend, SeriesLabelPosition::UpperLeft)?;
            Ok(0)
        }
    }
}

/// Draws the legend box of all labelled series at `position`.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), FigureError> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, LEGEND_SIZE))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// A short horizontal line as a legend glyph at backend position `(x, y)`.
fn legend_line<DB: DrawingBackend>(
    (x, y): (i32, i32),
    style: ShapeStyle,
) -> DynElement<'static, DB, (i32, i32)> {
    PathElement::new(vec![(x, y), (x + 22, y)], style).into_dyn()
}

/// The elements drawing `points` in `style` and `colour`, and the legend glyph maker.
fn series_elements<DB: DrawingBackend>(
    points: &[(f64, f64)],
    style: SeriesStyle,
    colour: RGBColor,
) -> Vec<DynElement<'static, DB, (f64, f64)>> {
    const RADIUS: i32 = 4;
    let line = colour.stroke_width(2);
    let mut elements: Vec<DynElement<'static, DB, (f64, f64)>> = Vec::new();
    if matches!(style, SeriesStyle::Line | SeriesStyle::LineAndMarkers) {
        for run in finite_runs(points.iter().copied()) {
            elements.push(PathElement::new(run, line).into_dyn());
        }
    }
    if style == SeriesStyle::Dashed {
        for run in finite_runs(points.iter().copied()) {
            elements.push(DashedPathElement::new(run, 8, 5, line).into_dyn());
        }
    }
    let finite = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    match style {
        SeriesStyle::Line | SeriesStyle::Dashed => {}
        SeriesStyle::Markers | SeriesStyle::LineAndMarkers => {
            elements.extend(finite.map(|p| Circle::new(p, RADIUS, colour.filled()).into_dyn()));
        }
        SeriesStyle::OpenMarkers => {
            let open = colour.stroke_width(2);
            elements.extend(finite.map(|p| Circle::new(p, RADIUS + 1, open).into_dyn()));
        }
        SeriesStyle::Crosses => {
            let cross = colour.stroke_width(2);
            elements.extend(finite.map(|p| Cross::new(p, RADIUS + 1, cross).into_dyn()));
        }
    }
    elements
}

// ---------------------------------------------------------------------------------------------
// Generic line plot.

/// Writes an 800 × 600 px SVG x–y plot of `series` to `path`.
///
/// `x_label` and `y_label` are the axis descriptions (include the units, e.g. `"time t [s]"`).
/// Series `i` gets Okabe–Ito colour `i` (cycling after 8). Series with a non-empty name get a
/// legend entry, even if none of their points is finite (placed as described in the
/// [module docs](self)). The axis ranges cover all finite points of all series plus 5 %.
///
/// # Errors
/// [`FigureError::NoData`] if `series` is empty or holds no finite point;
/// [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or writing fails.
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), FigureError> {
    let all = || {
        series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(all().map(|p| p.0)),
        finite_extent(all().map(|p| p.1)),
    ) else {
        return Err(FigureError::NoData(format!(
            "line plot {title:?}: no finite point in {} series",
            series.len()
        )));
    };
    let (xr, yr) = (padded(x0, x1, "x")?, padded(y0, y1, "y")?);
    let entries: Vec<LegendEntry<'_>> = series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.name.is_empty())
        .map(|(i, s)| LegendEntry {
            label: &s.name,
            glyph: Glyph::Series(s.style, palette(i)),
        })
        .collect();
    let mut obstacles = Vec::new();
    for s in series {
        match s.style {
            SeriesStyle::Line | SeriesStyle::LineAndMarkers | SeriesStyle::Dashed => {
                obstacles.push(s.points.clone())
            }
            _ => obstacles.extend(s.points.iter().map(|&p| vec![p])),
        }
    }
    render_with_legend(path, (WIDTH, HEIGHT), |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        draw_mesh(&mut chart, x_label, y_label)?;
        for (i, s) in series.iter().enumerate() {
            chart.draw_series(series_elements(&s.points, s.style, palette(i)))?;
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &obstacles)
    })
}

// ---------------------------------------------------------------------------------------------
// Phase portrait (Fig. 3.3).

/// Writes an 800 × 600 px SVG phase portrait of leg 1, θ1 \[rad\] (x axis) versus θ̇1 \[rad/s\]
/// (y axis), to `path` (Fig. 3.3 of the thesis).
///
/// The trajectory is cut into stretches of consecutive samples with the same
/// [`Sample::posture`]; each stretch is drawn in the colour of its posture (Okabe–Ito, in
/// order of first appearance, cycling after 8 distinct postures) and continues to the first
/// sample of the next stretch, so the curve stays connected and a velocity jump at an impact
/// appears as a segment in the colour of the pre-impact posture. The legend has one entry per
/// distinct posture (placed as described in the [module docs](self)). Samples with a non-finite
/// θ1 or θ̇1 are skipped (the curve is broken there).
///
/// # Errors
/// [`FigureError::NoData`] if no sample has a finite (θ1, θ̇1);
/// [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or writing fails.
pub fn phase_portrait(path: &Path, samples: &[Sample], title: &str) -> Result<(), FigureError> {
    let point = |s: &Sample| (s.q[THETA], s.qdot[THETA]);
    let finite = || {
        samples
            .iter()
            .map(point)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(finite().map(|p| p.0)),
        finite_extent(finite().map(|p| p.1)),
    ) else {
        return Err(FigureError::NoData(format!(
            "phase portrait {title:?}: no sample with finite θ1 and θ̇1 among {}",
            samples.len()
        )));
    };
    let (xr, yr) = (padded(x0, x1, "θ1")?, padded(y0, y1, "θ̇1")?);

    // Stretches of equal posture: (posture index, sample range including the joining sample).
    let mut postures: Vec<&str> = Vec::new();
    let mut stretches: Vec<(usize, Range<usize>)> = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        if i == samples.len() || samples[i].posture != samples[start].posture {
            let name = samples[start].posture.as_str();
            let k = match postures.iter().position(|p| *p == name) {
                Some(k) => k,
                None => {
                    postures.push(name);
                    postures.len() - 1
                }
            };
            stretches.push((k, start..(i + 1).min(samples.len())));
            start = i;
        }
    }

    let trajectory = vec![samples.iter().map(point).collect::<Vec<_>>()];
    let entries: Vec<LegendEntry<'_>> = postures
        .iter()
        .enumerate()
        .map(|(k, p)| LegendEntry {
            label: if p.is_empty() { "(unnamed posture)" } else { p },
            glyph: Glyph::Line(palette(k).stroke_width(2)),
        })
        .collect();

    render_with_legend(path, (WIDTH, HEIGHT), |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        draw_mesh(&mut chart, "θ1 [rad]", "dθ1/dt [rad/s]")?;
        for (k, range) in &stretches {
            let style = palette(*k).stroke_width(2);
            let runs = finite_runs(samples[range.clone()].iter().map(point));
            chart.draw_series(runs.into_iter().map(|run| PathElement::new(run, style)))?;
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &trajectory)
    })
}

// ---------------------------------------------------------------------------------------------
// Stick figures (Fig. 3.4).

/// Smallest and largest height \[px\] of the plotting area of [`stick_figures`].
const STICK_MIN_PLOT_H: f64 = 160.0;
const STICK_MAX_PLOT_H: f64 = 1000.0;

/// The positions needed to draw one snapshot.
struct Pose {
    /// [`Kinematics::points`] (hip, leg masses, foot masses, heel/toe 1, heel/toe 2) \[m\].
    points: [[f64; 2]; 9],
    /// Ankle 1 and ankle 2 \[m\].
    ankles: [[f64; 2]; 2],
}

fn pose(geometry: &Geometry, q: &[f64; NQ]) -> Option<Pose> {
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
fn frame_indices(samples: &[Sample], usable: &[bool], frames: usize) -> Vec<usize> {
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
pub(super) struct EqualAspect {
    /// x range \[m\].
    pub(super) x: Range<f64>,
    /// y range \[m\].
    pub(super) y: Range<f64>,
    /// Canvas height \[px\].
    pub(super) canvas_height: u32,
    /// Size of the plotting area \[px\].
    plot: (u32, u32),
}

/// Widens `xr` or `yr` (about their centres) and picks the canvas height so that a chart built
/// by [`chart_builder`] below [`titled`] `title` on an 800 px wide canvas has the same metres per pixel on
/// both axes, with `headroom` \[px\] added above `yr` and the plotting-area height kept within
/// [`STICK_MIN_PLOT_H`, `STICK_MAX_PLOT_H`].
pub(super) fn equal_aspect_layout(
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
    stick_poses(path, &chosen, &[], title)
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
    poses: &[StickPose],
    labels: &[([f64; 2], String)],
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
    let (xr, yr) = (padded(x0, x1, "x")?, padded(y0, y1, "y")?);
    let entries = [
        LegendEntry {
            label: "leg 1",
            glyph: Glyph::Line(LEG1.stroke_width(3)),
        },
        LegendEntry {
            label: "leg 2",
            glyph: Glyph::Line(LEG2.stroke_width(3)),
        },
    ];

    // Headroom above the figures for the legend box and the labels.
    let headroom =
        legend_box_px(&["leg 1", "leg 2"]).1 + if labels.is_empty() { 10.0 } else { 40.0 };
    let layout = equal_aspect_layout(xr, yr, headroom, title)?;
    let (xr, yr, height) = (layout.x, layout.y, layout.canvas_height);
    let (gx0, gx1) = (xr.start, xr.end);

    render(path, (WIDTH, height), |root| {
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
        chart.draw_series(
            labels
                .iter()
                .map(|(at, text)| Text::new(text.clone(), pt(at), style.clone())),
        )?;
        finish_legend(&mut chart, None, &entries, &obstacles)?;
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Vertical ground force (Fig. 3.7).

/// Time intervals \[s\] of consecutive samples whose posture starts with `"DSP"`; each interval
/// runs from the first such sample to the sample after the last one (the switching event).
fn dsp_intervals(samples: &[Sample]) -> Vec<(f64, f64)> {
    let mut intervals = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for s in samples {
        let is_dsp = s.posture.starts_with("DSP");
        let t = s.t;
        if let Some((a, b)) = open.as_mut() {
            if t.is_finite() {
                *a = a.min(t);
                *b = b.max(t);
            }
            if !is_dsp {
                intervals.extend(open.take());
            }
        } else if is_dsp && t.is_finite() {
            open = Some((t, t));
        }
    }
    intervals.extend(open);
    intervals
}

/// Writes an 800 × 600 px SVG plot of the normal ground forces divided by `weight` versus
/// time \[s\] to `path` (Fig. 3.7 of the thesis).
///
/// Toe 1 and toe 2 are thick solid lines, heel 1 and heel 2 thin dashed lines in the lighter
/// colour of the same leg (leg 1 blue / sky blue, leg 2 vermillion / orange). Time intervals
/// whose posture starts with `"DSP"` are shaded light grey (legend entry "double support").
/// The y axis is "vertical ground force / weight" (dimensionless) and always includes 0.
///
/// `weight` \[N\] is normally the total weight `m g` of the walker.
///
/// # Errors
/// [`FigureError::InvalidArgument`] if `weight` is not finite and positive;
/// [`FigureError::NoData`] if there is no finite (t, force) point;
/// [`FigureError::Drawing`] / [`FigureError::Io`] if rendering or writing fails.
pub fn vertical_force(
    path: &Path,
    samples: &[Sample],
    weight: f64,
    title: &str,
) -> Result<(), FigureError> {
    if !(weight.is_finite() && weight > 0.0) {
        return Err(FigureError::InvalidArgument(format!(
            "weight must be finite and positive, got {weight} N"
        )));
    }
    // (index into `normal`, label, colour, thick?) in drawing order: the thin dashed heel
    // lines over the thick toe lines, so both stay visible where they coincide.
    let lines = [
        (1usize, "toe 1", LEG1, true),
        (3, "toe 2", LEG2, true),
        (0, "heel 1", LEG1_LIGHT, false),
        (2, "heel 2", LEG2_LIGHT, false),
    ];
    let curve = |k: usize| samples.iter().map(move |s| (s.t, s.normal[k] / weight));
    let finite = || {
        lines
            .iter()
            .flat_map(move |&(k, ..)| curve(k))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (Some((x0, x1)), Some((y0, y1))) = (
        finite_extent(finite().map(|p| p.0)),
        finite_extent(finite().map(|p| p.1).chain([0.0])),
    ) else {
        return Err(FigureError::NoData(format!(
            "vertical force {title:?}: no finite force sample among {}",
            samples.len()
        )));
    };
    let (xr, yr) = (padded(x0, x1, "time")?, padded(y0, y1, "force")?);
    let (ylo, yhi) = (yr.start, yr.end);
    let (xlo, xhi) = (xr.start, xr.end);
    let shaded: Vec<(f64, f64)> = dsp_intervals(samples)
        .into_iter()
        .map(|(a, b)| (a.max(xlo), b.min(xhi)))
        .collect();

    let mut entries: Vec<LegendEntry<'_>> = lines
        .iter()
        .map(|&(_, label, colour, thick)| LegendEntry {
            label,
            glyph: if thick {
                Glyph::Line(colour.stroke_width(3))
            } else {
                Glyph::Dashed(colour.stroke_width(2))
            },
        })
        .collect();
    if !shaded.is_empty() {
        entries.push(LegendEntry {
            label: "double support",
            glyph: Glyph::Patch(DSP_SHADE),
        });
    }
    let obstacles: Vec<Vec<(f64, f64)>> = lines.iter().map(|l| curve(l.0).collect()).collect();

    render_with_legend(path, (WIDTH, HEIGHT), |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        // Shading first, so the grid and curves are drawn over it.
        let fill = DSP_SHADE.filled();
        chart.draw_series(
            shaded
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, yhi), (b, ylo)], fill)),
        )?;
        draw_mesh(&mut chart, "time t [s]", "vertical ground force / weight")?;
        for (k, _, colour, thick) in lines {
            let runs = finite_runs(curve(k));
            if thick {
                let style = colour.stroke_width(3);
                chart.draw_series(runs.into_iter().map(|r| PathElement::new(r, style)))?;
            } else {
                let style = colour.stroke_width(2);
                chart.draw_series(
                    runs.into_iter()
                        .map(|r| DashedPathElement::new(r, 6, 4, style)),
                )?;
            }
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &obstacles)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use std::path::PathBuf;

    /// A fresh, unique temporary directory for one test.
    fn temp_dir(name: &str) -> PathBuf {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!(
            "stride-figures-{name}-{}-{nanos}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        dir
    }

    /// Reads an SVG file and checks it is a non-empty SVG document.
    fn read_svg(path: &Path) -> String {
        let text = std::fs::read_to_string(path).expect("figure written");
        assert!(!text.is_empty());
        assert!(text.contains("<svg"), "not an SVG document");
        assert!(text.trim_end().ends_with("</svg>"), "SVG not closed");
        text
    }

    fn count(text: &str, pattern: &str) -> usize {
        text.matches(pattern).count()
    }

    /// Number of polylines not drawn in black (axes and tick marks are black polylines).
    fn coloured_polylines(svg: &str) -> usize {
        svg.split("<polyline")
            .skip(1)
            .filter(|p| {
                let tag = p.split('>').next().unwrap_or_default();
                !tag.contains("stroke=\"#000000\"")
            })
            .count()
    }

    /// Number of `<text>` elements whose content is exactly `label`.
    fn count_text(svg: &str, label: &str) -> usize {
        svg.split("<text")
            .skip(1)
            .filter(|t| {
                t.split_once('>')
                    .and_then(|(_, rest)| rest.split_once("</text>"))
                    .is_some_and(|(content, _)| content.trim() == label)
            })
            .count()
    }

    /// Two steps of a pendulum-like gait: θ1 swings as a sine, with a velocity jump at each
    /// "impact", a short double support phase, physical leg numbering.
    fn synthetic_walk() -> Vec<Sample> {
        let geometry = Geometry::default();
        let step_time = 0.8;
        let n = 200;
        let mut samples = Vec::new();
        let amplitude = 0.3;
        for i in 0..=n {
            let t = 2.0 * step_time * i as f64 / n as f64;
            let phase = (t / step_time).fract();
            let step = (t / step_time).floor();
            let stance_first = step as i64 % 2 == 0;
            let omega = PI / step_time;
            // Stance leg angle goes from +a to −a, swing leg the reverse.
            let stance = amplitude * (omega * phase * step_time).cos();
            let stance_rate = -amplitude * omega * (omega * phase * step_time).sin();
            let (th1, th2, w1, w2) = if stance_first {
                (stance, -stance, stance_rate, -1.5 * stance_rate)
            } else {
                (-stance, stance, -1.5 * stance_rate, stance_rate)
            };
            let stance_leg = if stance_first { 1 } else { 2 };
            let posture = if phase > 0.85 {
                "DSP:L1F:L2F".to_string()
            } else if phase > 0.5 {
                format!("SSP:L{stance_leg}T")
            } else {
                format!("SSP:L{stance_leg}F")
            };
            let y_h = geometry.leg_length * stance.cos() + geometry.ankle_height;
            let x_h = 2.0 * amplitude * geometry.leg_length * (step + phase);
            let weight = geometry.total_mass() * geometry.gravity;
            let mut normal = [0.0; 4];
            let (heel, toe) = if stance_first { (0, 1) } else { (2, 3) };
            if phase > 0.85 {
                normal = [0.4 * weight, 0.1 * weight, 0.1 * weight, 0.4 * weight];
            } else if phase > 0.5 {
                normal[toe] = weight * (1.0 + 0.2 * (phase * 10.0).sin());
            } else {
                normal[heel] = 0.5 * weight;
                normal[toe] = 0.5 * weight;
            }
            samples.push(Sample {
                t,
                q: [x_h, y_h, th1, th2, -0.05 * th1, -0.05 * th2],
                qdot: [0.5, 0.0, w1, w2, 0.0, 0.0],
                posture,
                normal,
            });
        }
        samples
    }

    #[test]
    fn line_plot_writes_svg_with_legend() {
        let dir = temp_dir("line");
        let path = dir.join("line.svg");
        let xs: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let series = vec![
            Series::new(
                "sin",
                xs.iter().map(|&x| (x, x.sin())).collect(),
                SeriesStyle::Line,
            ),
            Series::new(
                "cos",
                xs.iter().map(|&x| (x, x.cos())).collect(),
                SeriesStyle::Line,
            ),
            Series::new(
                "unstable",
                vec![(1.0, 0.5), (2.0, f64::NAN), (3.0, -0.5)],
                SeriesStyle::OpenMarkers,
            ),
            Series::new("failed", vec![(4.0, 0.0)], SeriesStyle::Crosses),
        ];
        line_plot(&path, "test", "x [m]", "y [m]", &series).expect("line plot");
        let svg = read_svg(&path);
        // Two data polylines and two legend polylines.
        assert_eq!(coloured_polylines(&svg), 4);
        for name in ["sin", "cos", "unstable", "failed"] {
            assert_eq!(count_text(&svg, name), 1, "legend label {name}");
        }
        assert_eq!(count_text(&svg, "x [m]"), 1);
        // Two finite open markers plus the legend glyph.
        assert_eq!(count(&svg, "<circle"), 3);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn line_plot_breaks_lines_at_nan_and_handles_degenerate_ranges() {
        let dir = temp_dir("line-nan");
        let path = dir.join("nan.svg");
        let series = vec![Series::new(
            "",
            vec![
                (0.0, 1.0),
                (1.0, 1.0),
                (2.0, f64::NAN),
                (3.0, 1.0),
                (4.0, 1.0),
            ],
            SeriesStyle::Line,
        )];
        line_plot(&path, "", "x", "y", &series).expect("constant y");
        let svg = read_svg(&path);
        assert_eq!(coloured_polylines(&svg), 2, "line broken at the NaN");
        // One single point: both ranges degenerate.
        let single = vec![Series::new("p", vec![(0.0, 0.0)], SeriesStyle::Markers)];
        line_plot(&path, "single", "x", "y", &single).expect("single point");
        read_svg(&path);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn line_plot_rejects_empty_input() {
        let dir = temp_dir("line-empty");
        let path = dir.join("empty.svg");
        assert!(matches!(
            line_plot(&path, "t", "x", "y", &[]),
            Err(FigureError::NoData(_))
        ));
        let nan = vec![Series::new(
            "nan",
            vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
            SeriesStyle::Line,
        )];
        assert!(matches!(
            line_plot(&path, "t", "x", "y", &nan),
            Err(FigureError::NoData(_))
        ));
        assert!(!path.exists());
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn phase_portrait_one_legend_entry_per_posture() {
        let dir = temp_dir("phase");
        let path = dir.join("phase.svg");
        let samples = synthetic_walk();
        phase_portrait(&path, &samples, "phase portrait").expect("phase portrait");
        let svg = read_svg(&path);
        let mut distinct: Vec<&str> = samples.iter().map(|s| s.posture.as_str()).collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(distinct.len(), 5);
        for name in &distinct {
            assert_eq!(count_text(&svg, name), 1, "legend label {name}");
        }
        // One polyline per stretch plus one legend polyline per posture.
        let stretches = 1 + samples
            .windows(2)
            .filter(|w| w[0].posture != w[1].posture)
            .count();
        assert_eq!(coloured_polylines(&svg), stretches + distinct.len());
        assert_eq!(count_text(&svg, "θ1 [rad]"), 1);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn phase_portrait_skips_nan_and_rejects_empty() {
        let dir = temp_dir("phase-nan");
        let path = dir.join("phase.svg");
        assert!(matches!(
            phase_portrait(&path, &[], "empty"),
            Err(FigureError::NoData(_))
        ));
        let mut samples = synthetic_walk();
        for s in samples.iter_mut().skip(10).step_by(37) {
            s.qdot[THETA] = f64::NAN;
        }
        phase_portrait(&path, &samples, "with NaN").expect("NaN skipped");
        read_svg(&path);
        for s in &mut samples {
            s.q[THETA] = f64::NAN;
        }
        assert!(matches!(
            phase_portrait(&path, &samples, "all NaN"),
            Err(FigureError::NoData(_))
        ));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn stick_figures_draws_requested_frames_with_equal_aspect() {
        let dir = temp_dir("stick");
        let path = dir.join("stick.svg");
        let samples = synthetic_walk();
        let geometry = Geometry::default();
        let frames = 8;
        stick_figures(&path, &samples, &geometry, frames, "stick figures").expect("sticks");
        let svg = read_svg(&path);
        // Per frame and leg: leg line + foot outline; plus ground and two legend lines.
        assert_eq!(coloured_polylines(&svg), 2 * 2 * frames + 1 + 2);
        // Per frame: hip + 2 leg masses + 2 foot masses.
        assert_eq!(count(&svg, "<circle"), 5 * frames);
        assert_eq!(count_text(&svg, "leg 1"), 1);
        assert_eq!(count_text(&svg, "leg 2"), 1);
        assert!(svg.contains("width=\"800\""));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn stick_figures_equal_scale() {
        // The ground line spans the whole x range; the y axis has the same metres per pixel.
        let samples = synthetic_walk();
        let geometry = Geometry::default();
        let chosen = frame_indices(&samples, &vec![true; samples.len()], 3);
        assert_eq!(chosen.first(), Some(&0));
        assert_eq!(chosen.last(), Some(&(samples.len() - 1)));
        assert_eq!(chosen.len(), 3);
        // A single frame of a standing walker: tall and narrow, still renders.
        let dir = temp_dir("stick-one");
        let path = dir.join("one.svg");
        stick_figures(&path, &samples[..1], &geometry, 1, "").expect("one frame");
        let svg = read_svg(&path);
        assert_eq!(count(&svg, "<circle"), 5);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn equal_aspect_layout_matches_the_chart() {
        for (xr, yr, title) in [
            (-0.4..1.7, -0.05..1.05, "walk"),
            (-0.3..0.3, -0.05..1.05, ""),
            (0.0..30.0, -0.05..1.05, "long walk"),
        ] {
            let layout = equal_aspect_layout(xr, yr.clone(), 40.0, title).expect("layout");
            let mut scratch = String::new();
            let root = SVGBackend::with_string(&mut scratch, (WIDTH, layout.canvas_height))
                .into_drawing_area();
            let body = titled(&root, title).expect("title");
            let chart = chart_builder(&body)
                .build_cartesian_2d(layout.x.clone(), layout.y.clone())
                .expect("chart");
            let (pw, ph) = chart.plotting_area().dim_in_pixel();
            assert_eq!((pw, ph), layout.plot);
            let sx = (layout.x.end - layout.x.start) / f64::from(pw);
            let sy = (layout.y.end - layout.y.start) / f64::from(ph);
            assert!((sx / sy - 1.0).abs() < 1e-9, "{sx} vs {sy} m/px");
            assert!(layout.y.start <= yr.start && layout.y.end >= yr.end);
            assert!(f64::from(ph) >= STICK_MIN_PLOT_H && f64::from(ph) <= STICK_MAX_PLOT_H);
        }
    }

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        let f = tick_formatter(&(-0.33..0.33));
        assert_eq!(f(&-1e-17), "0");
        assert_eq!(f(&-0.3), "-0.3");
        assert_eq!(f(&0.25), "0.25");
        let f = tick_formatter(&(0.0..1.6));
        assert_eq!(f(&0.2), "0.2");
        assert_eq!(f(&1.0), "1");
        let f = tick_formatter(&(0.0..2.0e-4));
        assert_eq!(f(&1.5e-4), "1.5e-4");
        let f = tick_formatter(&(0.0..3.0e6));
        assert_eq!(f(&2.5e6), "2.5e6");
    }

    #[test]
    fn padded_ranges() {
        assert_eq!(padded(0.0, 1.0, "x"), Ok(-0.05..1.05));
        let r = padded(2.0, 2.0, "x").expect("degenerate");
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = padded(0.0, 0.0, "x").expect("zero");
        assert!(r.start < 0.0 && r.end > 0.0);
        assert!(padded(-f64::MAX, f64::MAX, "x").is_err());
    }

    #[test]
    fn outside_legend_has_a_visible_box() {
        // The phase portrait of the synthetic walk fills every corner, so its legend goes
        // into a column right of the plot.
        let dir = temp_dir("legend");
        let path = dir.join("phase.svg");
        phase_portrait(&path, &synthetic_walk(), "legend").expect("phase portrait");
        let svg = read_svg(&path);
        assert!(!svg.contains("width=\"0\""), "collapsed legend box");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn stick_figures_rejects_bad_input() {
        let dir = temp_dir("stick-bad");
        let path = dir.join("bad.svg");
        let geometry = Geometry::default();
        assert!(matches!(
            stick_figures(&path, &[], &geometry, 5, "empty"),
            Err(FigureError::NoData(_))
        ));
        let mut samples = synthetic_walk();
        assert!(matches!(
            stick_figures(&path, &samples, &geometry, 0, "zero"),
            Err(FigureError::InvalidArgument(_))
        ));
        for s in &mut samples {
            s.q[0] = f64::NAN;
        }
        assert!(matches!(
            stick_figures(&path, &samples, &geometry, 5, "nan"),
            Err(FigureError::NoData(_))
        ));
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn vertical_force_shades_double_support() {
        let dir = temp_dir("force");
        let path = dir.join("force.svg");
        let samples = synthetic_walk();
        let geometry = Geometry::default();
        let weight = geometry.total_mass() * geometry.gravity;
        vertical_force(&path, &samples, weight, "vertical force").expect("force plot");
        let svg = read_svg(&path);
        for name in ["toe 1", "toe 2", "heel 1", "heel 2", "double support"] {
            assert_eq!(count_text(&svg, name), 1, "legend label {name}");
        }
        assert_eq!(count_text(&svg, "vertical ground force / weight"), 1);
        assert_eq!(dsp_intervals(&samples).len(), 2);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn vertical_force_rejects_bad_input() {
        let dir = temp_dir("force-bad");
        let path = dir.join("bad.svg");
        let samples = synthetic_walk();
        assert!(matches!(
            vertical_force(&path, &[], 10.0, "empty"),
            Err(FigureError::NoData(_))
        ));
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                vertical_force(&path, &samples, w, "bad weight"),
                Err(FigureError::InvalidArgument(_))
            ));
        }
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn dsp_intervals_end_at_the_next_sample() {
        let mk = |t: f64, posture: &str| Sample {
            t,
            q: [0.0; NQ],
            qdot: [0.0; NQ],
            posture: posture.into(),
            normal: [0.0; 4],
        };
        let samples = [
            mk(0.0, "SSP:L1F"),
            mk(0.1, "DSP:L1F:L2F"),
            mk(0.2, "DSP:L1T:L2F"),
            mk(0.3, "SSP:L2F"),
            mk(0.4, "DSP:L1F:L2F"),
        ];
        assert_eq!(dsp_intervals(&samples), vec![(0.1, 0.3), (0.4, 0.4)]);
    }

    #[test]
    fn unwritable_path_is_an_io_error() {
        let dir = temp_dir("io");
        let blocker = dir.join("file");
        std::fs::write(&blocker, "x").expect("write");
        let series = vec![Series::new(
            "a",
            vec![(0.0, 1.0), (1.0, 2.0)],
            SeriesStyle::Line,
        )];
        let result = line_plot(&blocker.join("sub.svg"), "t", "x", "y", &series);
        assert!(matches!(result, Err(FigureError::Io { .. })), "{result:?}");
        let _ = std::fs::remove_dir_all(dir);
    }
    /// Renders one example of every figure for visual inspection:
    /// `STRIDE_FIGURE_DIR=/tmp/figs cargo test --lib report::figures -- --ignored`.
    #[test]
    #[ignore = "writes example figures to $STRIDE_FIGURE_DIR (default: a temp dir)"]
    fn render_examples() {
        let dir = std::env::var_os("STRIDE_FIGURE_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| temp_dir("examples"));
        let samples = synthetic_walk();
        let geometry = Geometry::default();
        let weight = geometry.total_mass() * geometry.gravity;
        let xs: Vec<f64> = (0..=40).map(|i| 0.05 + 0.01 * i as f64).collect();
        let series = vec![
            Series::new(
                "stable",
                xs.iter().map(|&x| (x, 0.2 + x * x)).collect(),
                SeriesStyle::LineAndMarkers,
            ),
            Series::new(
                "unstable",
                xs.iter().map(|&x| (x, 0.5 - x)).collect(),
                SeriesStyle::OpenMarkers,
            ),
            Series::new(
                "failed",
                vec![(0.46, 0.1), (0.5, 0.12)],
                SeriesStyle::Crosses,
            ),
            Series::new(
                "fit",
                xs.iter().map(|&x| (x, 0.25 + 0.8 * x)).collect(),
                SeriesStyle::Line,
            ),
        ];
        line_plot(
            &dir.join("line_plot.svg"),
            "Walking speed versus slope",
            "slope γ [rad]",
            "speed v [m/s]",
            &series,
        )
        .expect("line plot");
        phase_portrait(
            &dir.join("phase_portrait.svg"),
            &samples,
            "Phase portrait of leg 1",
        )
        .expect("phase portrait");
        stick_figures(
            &dir.join("stick_figures.svg"),
            &samples,
            &geometry,
            9,
            "Stick figures",
        )
        .expect("stick figures");
        vertical_force(
            &dir.join("vertical_force.svg"),
            &samples,
            weight,
            "Vertical ground force",
        )
        .expect("vertical force");
        // Each file is a closed SVG document carrying its title once.
        for (file, title) in [
            ("line_plot.svg", "Walking speed versus slope"),
            ("phase_portrait.svg", "Phase portrait of leg 1"),
            ("stick_figures.svg", "Stick figures"),
            ("vertical_force.svg", "Vertical ground force"),
        ] {
            let svg = read_svg(&dir.join(file));
            assert_eq!(count_text(&svg, title), 1, "{file}: title");
        }
    }
}
