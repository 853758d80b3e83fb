//! Generic x–y line plots of named series.

use super::*;

/// The elements drawing `points` in `style` and `colour`, and the legend glyph maker.
pub(super) fn series_elements<DB: DrawingBackend>(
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
/// [module docs](super)). The axis ranges cover all finite points of all series plus 5 %.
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
