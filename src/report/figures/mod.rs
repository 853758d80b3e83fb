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
//! * [`png_from_svg`], [`write_png`], [`layout_problems`]: PNG rasters of a figure's SVG and
//!   checks of its text layout, with an embedded font (DejaVu Sans) instead of the viewer's.
//!
//! Conventions shared by all figures:
//! * Non-finite values (NaN, ±∞) are skipped; lines are broken at skipped points instead of
//!   being joined across them. A figure with no finite point at all is [`FigureError::NoData`].
//! * Axis ranges span the finite data plus a 5 % margin on each side; a zero-width range is
//!   widened so that the axis is still drawable.
//! * Colours come from the colour-blind-safe Okabe–Ito palette. Canvases are 800 × 600 px
//!   (taller with a legend below), except [`stick_figures`], whose height follows from the data
//!   for an equal aspect ratio.
//! * Legends go into the corner (or top/bottom middle) of the plotting area where they hide
//!   no data; if every such position would hide some, into rows below the plot on a canvas
//!   made taller for them, so the plot keeps its size ([`stick_figures`] instead reserves
//!   headroom above the walker).
//! * Axis labels name symbol and unit (`"K_ft [N·m/rad]"`, `[–]` if dimensionless; the
//!   parameter table [`crate::problem::parameters`]); a label without a unit is refused. The
//!   number of x tick labels follows the axis length, and a long title is set smaller to fit.
//! * Every SVG names, in its `<desc>`, the command that made it (a [`Provenance`], passed in by
//!   the caller).

use crate::mechanics::Kinematics;
use crate::models::flat_foot::{Geometry, FIRST_CONTACT_POINT, NQ, THETA};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::element::{DashedPathElement, DynElement};
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendCoord, DrawingErrorKind};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

mod force;
mod legend;
mod line;
mod phase;
mod raster;
mod stick;
mod style;
#[cfg(test)]
mod tests;

pub use force::*;
pub(in crate::report) use legend::*;
pub use line::*;
pub use phase::*;
pub use raster::*;
pub use stick::*;
pub use style::Provenance;
pub(in crate::report) use style::*;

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
    /// Palette index of the colour; `None`: the series' own index in the plot.
    pub colour: Option<usize>,
}

impl Series {
    /// A series named `name` with the given points and style.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            colour: None,
        }
    }

    /// The same series in palette colour `index` (e.g. a reference overlay in its branch's
    /// colour).
    pub fn coloured(self, index: usize) -> Self {
        Self {
            colour: Some(index),
            ..self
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
    /// Hollow square markers: published reference values (the thesis's tables).
    HollowSquares,
    /// Filled triangle markers: where a family of cycles turns back (a fold).
    Triangles,
    /// Filled diamond markers: where a family ends by running.
    Diamonds,
    /// Filled square markers: where a family ends by contact loss or a fall.
    Squares,
    /// Downward filled triangles: a flip (period doubling).
    TrianglesDown,
    /// Plus (+) markers: a posture change.
    Pluses,
}
