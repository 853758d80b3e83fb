//! What the planner reports of a solver's last iterate, converged or not (`stride plan` and
//! the Python `stride.plan`): the collocation points, the Section 6 metrics, the step
//! re-integrated from the first node, and the most violated constraint rows.

use super::metrics::{self, MetricsError, PlanMetrics, Point};
use super::nlp::GaitNlp;
use super::reintegrate::{reintegrate, Reintegration, ReintegrationError};

/// How many of the most violated rows a report names.
pub const WORST_ROWS: usize = 10;

/// The evaluation of one iterate `x` of a gait NLP.
#[derive(Clone, Debug)]
pub struct LastIterate {
    /// Every collocation point (nodes and Hermite–Simpson midpoints), or why they could not be
    /// evaluated.
    pub points: Result<Vec<Point>, MetricsError>,
    /// The metrics of the points.
    pub metrics: Result<PlanMetrics, MetricsError>,
    /// The step simulated from the first node with the planned torques.
    pub replay: Result<Reintegration, ReintegrationError>,
    /// The `worst` most violated rows, `(name, violation)`, largest first.
    pub worst: Vec<(String, f64)>,
}

impl LastIterate {
    /// Evaluates `x` of `nlp`, listing the `worst` most violated rows.
    pub fn of(nlp: &GaitNlp, x: &[f64], worst: usize) -> Self {
        let points = metrics::points(nlp, x);
        let metrics = points
            .as_ref()
            .map_err(Clone::clone)
            .and_then(|p| metrics::metrics(nlp.spec(), p));
        LastIterate {
            points,
            metrics,
            replay: reintegrate(nlp, x),
            worst: nlp.worst_rows(x, worst),
        }
    }
}
