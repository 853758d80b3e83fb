//! The figure style shared by every family: canvas size, fonts, the Okabe–Ito palette,
//! axis ranges and tick labels, titles, and rendering to an SVG file.

use super::*;

// ---------------------------------------------------------------------------------------------
// Style constants.

/// Default canvas width \[px\].
pub(in crate::report) const WIDTH: u32 = 800;
/// Default canvas height \[px\].
pub(super) const HEIGHT: u32 = 600;
/// Font family of all text.
pub(super) const FONT: &str = "sans-serif";
/// Plotters font sizes; the SVG backend writes `size / 1.24` px.
pub(super) const TITLE_SIZE: f64 = 30.0;
pub(super) const AXIS_DESC_SIZE: f64 = 24.0;
pub(super) const TICK_LABEL_SIZE: f64 = 20.0;
pub(super) const LEGEND_SIZE: f64 = 20.0;
/// Outer margin \[px\].
pub(super) const MARGIN: u32 = 15;
/// Height of the x tick-label + axis-description area \[px\].
pub(super) const X_LABEL_AREA: u32 = 60;
/// Width of the y tick-label + axis-description area \[px\].
pub(super) const Y_LABEL_AREA: u32 = 100;

/// Okabe–Ito colours, ordered for line plots (yellow last: weak contrast on white).
pub(super) const PALETTE: [RGBColor; 8] = [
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
pub(in crate::report) const LEG1: RGBColor = PALETTE[0];
pub(super) const LEG1_LIGHT: RGBColor = PALETTE[5];
/// Leg 2 (Okabe–Ito vermillion) and its lighter companion (orange).
pub(in crate::report) const LEG2: RGBColor = PALETTE[1];
pub(super) const LEG2_LIGHT: RGBColor = PALETTE[4];
/// Grid and shading greys.
pub(super) const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
pub(super) const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
pub(super) const DSP_SHADE: RGBColor = RGBColor(222, 222, 222);
pub(in crate::report) const GROUND: RGBColor = RGBColor(90, 90, 90);

pub(super) fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

// ---------------------------------------------------------------------------------------------
// Shared helpers.

/// Finite minimum and maximum of `values`, `None` if there is no finite value.
pub(in crate::report) fn finite_extent(
    values: impl IntoIterator<Item = f64>,
) -> Option<(f64, f64)> {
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
pub(in crate::report) fn padded(lo: f64, hi: f64, what: &str) -> Result<Range<f64>, FigureError> {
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
pub(super) fn finite_runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn render_svg<F, R>(size: (u32, u32), draw: F) -> Result<(String, R), FigureError>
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

/// Renders with `draw`, then writes the SVG to `path` (named as made by `made`).
pub(in crate::report) fn render<F>(
    path: &Path,
    made: &Provenance,
    size: (u32, u32),
    draw: F,
) -> Result<(), FigureError>
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), FigureError>,
{
    let (svg, ()) = render_svg(size, draw)?;
    write_figure(path, made, &svg)
}

/// What made a figure: the command line (e.g. `stride sweep problems/stiffness_ratio.toml`)
/// that every SVG names in its `<desc>`, so that the results gallery can say how to regenerate
/// it. Figures made through the library, not a command, say so ([`Provenance::library`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    command: String,
}

impl Provenance {
    /// Figures made by the command line `command`.
    pub fn command(command: impl Into<String>) -> Self {
        Provenance {
            command: command.into(),
        }
    }

    /// Figures made by a program that uses the library.
    pub fn library() -> Self {
        Provenance::command("(the stride library)")
    }

    /// The command line, as the `<desc>` names it.
    pub fn as_str(&self) -> &str {
        &self.command
    }
}

/// `svg` with a `<desc>` naming the program and the command that made it, right after the
/// root element's start tag.
pub(in crate::report) fn with_provenance(svg: &str, made: &Provenance) -> String {
    let escaped = made
        .as_str()
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    let desc = format!(
        "<desc>Made by stride {} with: {escaped}</desc>",
        env!("CARGO_PKG_VERSION")
    );
    match svg
        .find("<svg")
        .and_then(|i| svg[i..].find('>').map(|j| i + j + 1))
    {
        Some(k) => format!("{}\n{desc}{}", &svg[..k], &svg[k..]),
        None => svg.to_string(),
    }
}

/// Resolution of the PNG beside each SVG: pixels per SVG px.
pub(in crate::report) const PNG_SCALE: f32 = 1.5;

/// Writes a finished figure: the SVG (with its provenance) to `path` and, for an `.svg` path,
/// its rasterisation at [`PNG_SCALE`] beside it (same name, `.png`).
pub(in crate::report) fn write_figure(
    path: &Path,
    made: &Provenance,
    svg: &str,
) -> Result<(), FigureError> {
    let svg = with_provenance(svg, made);
    write_file(path, &svg)?;
    if path.extension().is_some_and(|e| e == "svg") {
        write_png(&svg, &path.with_extension("png"), PNG_SCALE)?;
    }
    Ok(())
}

/// Writes `contents` to `path`, creating missing parent directories; errors name `path`.
pub(super) fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), FigureError> {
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
pub(in crate::report) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, FigureError> {
    if title.is_empty() {
        return Ok(root.clone());
    }
    // Shrink a long title until it fits the width with a margin on each side.
    let room = f64::from(root.dim_in_pixel().0) - 4.0 * f64::from(MARGIN);
    let size = (TITLE_SIZE * room / text_width_px(title, TITLE_SIZE)).clamp(12.0, TITLE_SIZE);
    Ok(root.margin(10, 0, 0, 0).titled(title, (FONT, size))?)
}

/// A chart builder with the common margins and label areas.
pub(in crate::report) fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

pub(super) type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Tick-label formatter for an axis spanning `range`: plain decimals with just enough digits
/// for the tick spacing (which plotters picks as 1, 2 or 5 × 10^k, at most ~10 ticks), or
/// scientific notation for very large or very small magnitudes; never prints `-0`.
pub(super) fn tick_formatter(range: &Range<f64>) -> impl Fn(&f64) -> String {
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

/// How many x tick labels fit side by side on an axis `width` px long: the widest label (of
/// the formatter at the ends and the middle of `range`, one decimal longer for the finer
/// ticks) plus a gap of two characters, at least two and at most ten labels.
pub(super) fn x_tick_count(range: &Range<f64>, width: u32, fmt: &impl Fn(&f64) -> String) -> usize {
    let mid = 0.5 * (range.start + range.end);
    let chars = [range.start, mid, range.end]
        .iter()
        .map(|v| fmt(v).chars().count())
        .max()
        .unwrap_or(1)
        + 3;
    let label = chars as f64 * 0.62 * TICK_LABEL_SIZE / 1.24;
    ((f64::from(width) / label).floor() as usize).clamp(2, 10)
}

/// How many y tick labels fit on an axis `height` px tall (two and a half text heights each,
/// at least two, at most ten).
pub(super) fn y_tick_count(height: u32) -> usize {
    ((f64::from(height) / (2.5 * TICK_LABEL_SIZE / 1.24)).floor() as usize).clamp(2, 10)
}

/// Draws grid, axes, tick labels and axis descriptions; an axis description without a unit
/// (`"… [unit]"`, `[–]` for dimensionless) is an [`FigureError::InvalidArgument`].
pub(in crate::report) fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    x_label: &str,
    y_label: &str,
) -> Result<(), FigureError> {
    for label in [x_label, y_label] {
        if !(label.ends_with(']') && label.contains('[')) {
            return Err(FigureError::InvalidArgument(format!(
                "axis label {label:?} has no unit: end it with [unit] ([–] if dimensionless)"
            )));
        }
    }
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let x_fmt = tick_formatter(&xr);
    let y_fmt = tick_formatter(&yr);
    let (width, height) = chart.plotting_area().dim_in_pixel();
    chart
        .configure_mesh()
        .x_labels(x_tick_count(&xr, width, &x_fmt))
        .y_labels(y_tick_count(height))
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
