//! Legends that hide no data and never squash the plot: inside the plot where they cover no
//! data, else in rows below it on a canvas made taller for them.

use super::*;

/// Where the legend box goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LegendPlacement {
    /// Inside the plotting area, in the position hiding the least data.
    Inside,
    /// In rows below the plot, on a canvas grown by [`legend_rows_height`].
    Below,
}

/// Renders with `draw` (which returns how many data samples its legend hides) with the legend
/// inside the plot; if that hides data, renders again with the legend below the plot, the
/// canvas taller by the legend's rows (so the plot keeps its size). Writes the SVG to `path`.
pub(super) fn render_with_legend<F>(
    path: &Path,
    made: &Provenance,
    size: (u32, u32),
    entries: &[LegendEntry<'_>],
    draw: F,
) -> Result<(), FigureError>
where
    F: Fn(&DrawingArea<SVGBackend<'_>, Shift>, LegendPlacement) -> Result<usize, FigureError>,
{
    let (mut svg, hidden) = render_svg(size, |root| draw(root, LegendPlacement::Inside))?;
    if hidden > 0 {
        let labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
        let taller = (size.0, size.1 + legend_rows_height(&labels, size.0));
        svg = render_svg(taller, |root| draw(root, LegendPlacement::Below))?.0;
    }
    write_figure(path, made, &svg)
}

/// Estimated width \[px\] of `text` at plotters font size `size` (the SVG's px size is
/// `size / 1.24`; 0.62 em per character is DejaVu Sans's widest common average, so the estimate
/// errs on the wide side).
pub(in crate::report) fn text_width_px(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * 0.62 * size / 1.24
}

/// Row height \[px\] of a legend below the plot.
fn legend_row_px() -> f64 {
    1.5 * LEGEND_SIZE / 1.24
}

/// Column width \[px\] of a legend below the plot: glyph, gap, the widest label, gap.
fn legend_column_px(labels: &[&str]) -> f64 {
    let widest = labels
        .iter()
        .map(|l| text_width_px(l, LEGEND_SIZE))
        .fold(0.0, f64::max);
    30.0 + 8.0 + widest + 20.0
}

/// Columns of a legend below a plot `width` px wide.
fn legend_columns(labels: &[&str], width: u32) -> usize {
    let usable = f64::from(width) - 2.0 * f64::from(MARGIN);
    ((usable / legend_column_px(labels)).floor() as usize).clamp(1, labels.len().max(1))
}

/// Extra canvas height \[px\] for the legend of `labels` below a plot `width` px wide.
pub(super) fn legend_rows_height(labels: &[&str], width: u32) -> u32 {
    if labels.is_empty() {
        return 0;
    }
    let rows = labels.len().div_ceil(legend_columns(labels, width));
    (rows as f64 * legend_row_px() + 16.0).ceil() as u32
}

/// Rough size \[px\] of the legend box listing `labels` (plotters' layout: 10 px margins, a
/// 30 px glyph column; the text width depends on the viewer's font, so allow some slack).
pub(in crate::report) fn legend_box_px(labels: &[&str]) -> (f64, f64) {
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
pub(super) fn legend_position<'a, DB: DrawingBackend + 'a>(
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
pub(in crate::report) enum Glyph {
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
pub(in crate::report) struct LegendEntry<'s> {
    pub(in crate::report) label: &'s str,
    pub(in crate::report) glyph: Glyph,
}

/// Registers `entry` with `chart` as an (empty) labelled series, so that plotters' legend
/// lists it.
pub(super) fn add_legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    entry: &LegendEntry<'_>,
) -> Result<(), FigureError> {
    let anno = chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?;
    let glyph = entry.glyph;
    anno.label(entry.label)
        .legend(move |p| glyph_element(glyph, p));
    Ok(())
}

/// The legend glyph `glyph` with its left end at backend position `(x, y)` (22 px long).
pub(super) fn glyph_element<DB: DrawingBackend>(
    glyph: Glyph,
    (x, y): (i32, i32),
) -> DynElement<'static, DB, (i32, i32)> {
    let dashed = |style: ShapeStyle| DashedPathElement::new(vec![(x, y), (x + 22, y)], 6, 4, style);
    match glyph {
        Glyph::Line(style) => legend_line((x, y), style),
        Glyph::Dashed(style) => dashed(style).into_dyn(),
        Glyph::Patch(colour) => {
            Rectangle::new([(x, y - 7), (x + 22, y + 7)], colour.filled()).into_dyn()
        }
        Glyph::Series(style, colour) => {
            let line = colour.stroke_width(2);
            match style {
                SeriesStyle::Line => legend_line((x, y), line),
                SeriesStyle::Dashed => dashed(line).into_dyn(),
                SeriesStyle::LineAndMarkers => {
                    Marker::new((x, y), Shape::LineAndDot, 4, line).into_dyn()
                }
                SeriesStyle::Markers => Circle::new((x + 11, y), 4, colour.filled()).into_dyn(),
                SeriesStyle::OpenMarkers => Circle::new((x + 11, y), 5, line).into_dyn(),
                SeriesStyle::Crosses => Cross::new((x + 11, y), 5, line).into_dyn(),
                SeriesStyle::HollowSquares => {
                    Marker::new((x + 11, y), Shape::Square, 6, line).into_dyn()
                }
                SeriesStyle::Triangles => {
                    TriangleMarker::new((x + 11, y), 6, colour.filled()).into_dyn()
                }
                SeriesStyle::Diamonds => {
                    Marker::new((x + 11, y), Shape::Diamond, 6, colour.filled()).into_dyn()
                }
                SeriesStyle::Squares => {
                    Marker::new((x + 11, y), Shape::Square, 5, colour.filled()).into_dyn()
                }
                SeriesStyle::TrianglesDown => {
                    Marker::new((x + 11, y), Shape::TriangleDown, 5, colour.filled()).into_dyn()
                }
                SeriesStyle::Pluses => Marker::new((x + 11, y), Shape::Plus, 6, line).into_dyn(),
            }
        }
    }
}

/// Splits `root` for `placement`: the chart area and, for a legend below the plot, the rows
/// under it (as tall as [`legend_rows_height`] of `entries`).
pub(super) fn split_for_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    placement: LegendPlacement,
    entries: &[LegendEntry<'_>],
) -> (DrawingArea<DB, Shift>, Option<DrawingArea<DB, Shift>>) {
    if placement == LegendPlacement::Inside || entries.is_empty() {
        return (root.clone(), None);
    }
    let labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
    let (width, height) = root.dim_in_pixel();
    let rows = legend_rows_height(&labels, width).min(height / 2);
    let split = i32::try_from(height - rows).unwrap_or(i32::MAX);
    let (main, below) = root.split_vertically(split);
    (main, Some(below))
}

/// Draws the legend of `entries` (nothing if there are none): inside `chart` where it hides
/// the fewest points of `obstacles` if `below` is `None`, else in rows filling the `below`
/// area left to right. Returns the number of hidden sample points (0 below the plot).
pub(in crate::report) fn finish_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    below: Option<&DrawingArea<DB, Shift>>,
    entries: &[LegendEntry<'_>],
    obstacles: &[Vec<(f64, f64)>],
) -> Result<usize, FigureError> {
    if entries.is_empty() {
        return Ok(0);
    }
    match below {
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
            let labels: Vec<&str> = entries.iter().map(|e| e.label).collect();
            let (width, _) = area.dim_in_pixel();
            let columns = legend_columns(&labels, width);
            let column = legend_column_px(&labels);
            let row = legend_row_px();
            let font = (FONT, LEGEND_SIZE)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center));
            for (i, entry) in entries.iter().enumerate() {
                let x = f64::from(MARGIN) + (i % columns) as f64 * column;
                let y = 8.0 + ((i / columns) as f64 + 0.5) * row;
                let (x, y) = (x.round() as i32, y.round() as i32);
                area.draw(&glyph_element(entry.glyph, (x, y)))?;
                area.draw(&Text::new(
                    entry.label.to_string(),
                    (x + 38, y),
                    font.clone(),
                ))?;
            }
            Ok(0)
        }
    }
}

/// Draws the legend box of all labelled series at `position`.
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a>(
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
pub(super) fn legend_line<DB: DrawingBackend>(
    (x, y): (i32, i32),
    style: ShapeStyle,
) -> DynElement<'static, DB, (i32, i32)> {
    PathElement::new(vec![(x, y), (x + 22, y)], style).into_dyn()
}
