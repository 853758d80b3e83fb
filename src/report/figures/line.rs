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
        SeriesStyle::HollowSquares => {
            let open = colour.stroke_width(2);
            elements.extend(finite.map(|p| Marker::new(p, Shape::Square, 6, open).into_dyn()));
        }
        SeriesStyle::Triangles => {
            elements.extend(
                finite.map(|p| TriangleMarker::new(p, RADIUS + 3, colour.filled()).into_dyn()),
            );
        }
        SeriesStyle::Diamonds
        | SeriesStyle::Squares
        | SeriesStyle::TrianglesDown
        | SeriesStyle::Pluses => {
            let (shape, style) = match style {
                SeriesStyle::Diamonds => (Shape::Diamond, colour.filled()),
                SeriesStyle::Squares => (Shape::Square, colour.filled()),
                SeriesStyle::TrianglesDown => (Shape::TriangleDown, colour.filled()),
                _ => (Shape::Plus, colour.stroke_width(2)),
            };
            elements.extend(finite.map(|p| Marker::new(p, shape, RADIUS + 2, style).into_dyn()));
        }
    }
    elements
}

/// Marker shapes plotters lacks.
#[derive(Clone, Copy, Debug)]
pub(super) enum Shape {
    /// A square of half-side `r` (hollow or filled as the style says).
    Square,
    /// A filled diamond of half-diagonal `r`.
    Diamond,
    /// A filled triangle pointing down, `r` from centre to each vertex's level.
    TriangleDown,
    /// A plus sign of half-length `r`.
    Plus,
    /// A legend glyph: a 22 px line with a filled circle of radius `r` in its middle (the point
    /// is the line's left end).
    LineAndDot,
}

/// A marker of [`Shape`] at one point (data or backend coordinates), `r` px in size.
pub(super) struct Marker<C> {
    at: C,
    shape: Shape,
    r: i32,
    style: ShapeStyle,
}

impl<C> Marker<C> {
    pub(super) fn new(at: C, shape: Shape, r: i32, style: ShapeStyle) -> Self {
        Self {
            at,
            shape,
            r,
            style,
        }
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a Marker<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Marker<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else {
            return Ok(());
        };
        let r = self.r;
        match self.shape {
            Shape::Square => backend.draw_rect(
                (x - r, y - r),
                (x + r, y + r),
                &self.style,
                self.style.filled,
            ),
            Shape::Diamond => backend.fill_polygon(
                vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)],
                &self.style.color,
            ),
            Shape::TriangleDown => backend.fill_polygon(
                vec![(x - r, y - r), (x + r, y - r), (x, y + r)],
                &self.style.color,
            ),
            Shape::Plus => {
                backend.draw_line((x - r, y), (x + r, y), &self.style)?;
                backend.draw_line((x, y - r), (x, y + r), &self.style)
            }
            Shape::LineAndDot => {
                backend.draw_line((x, y), (x + 22, y), &self.style)?;
                backend.draw_circle(
                    (x + 11, y),
                    r.unsigned_abs(),
                    &self.style.color.filled(),
                    true,
                )
            }
        }
    }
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
    made: &Provenance,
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
            glyph: Glyph::Series(s.style, palette(s.colour.unwrap_or(i))),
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
    render_with_legend(path, made, (WIDTH, HEIGHT), &entries, |root, placement| {
        let body = titled(root, title)?;
        let (main, side) = split_for_legend(&body, placement, &entries);
        let mut chart = chart_builder(&main).build_cartesian_2d(xr.clone(), yr.clone())?;
        draw_mesh(&mut chart, x_label, y_label)?;
        for (i, s) in series.iter().enumerate() {
            let colour = palette(s.colour.unwrap_or(i));
            chart.draw_series(series_elements(&s.points, s.style, colour))?;
        }
        finish_legend(&mut chart, side.as_ref(), &entries, &obstacles)
    })
}
