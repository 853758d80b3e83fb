//! The grid of a sweep: the validated axes with the continuation axis last, and its branches.

use super::spec::{check_parameter, check_values, AxisSpec, SweepSpec};
use crate::check::FieldError;
use crate::studies::boundary_curve::CurveKind;
use crate::studies::spec::FlatFootSpec;

/// Largest grid a sweep may have, in points (all axes together, and so also per axis): a
/// larger grid would take days and its values alone could exhaust memory, so a tiny `step` is
/// rejected before any value is built.
pub const MAX_GRID_POINTS: usize = 100_000;

/// A validated grid.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Axis names, continuation axis last.
    pub names: Vec<String>,
    /// Values per axis, in the same order.
    pub values: Vec<Vec<f64>>,
    /// Smallest continuation step fraction.
    pub min_step_fraction: f64,
    /// Published data to compare with, if any.
    pub compare: Option<String>,
    /// Boundaries to trace as curves in the plane (two-axis grids).
    pub curves: Vec<CurveKind>,
}

/// A validation failure: `(dotted field, message)`.
type Invalid = FieldError;

impl Grid {
    /// Validates a sweep table against the known parameters; errors name the field.
    pub fn new(spec: &SweepSpec) -> Result<Grid, FieldError> {
        if spec.axes.is_empty() {
            return Err(FieldError::new(
                "sweep.axes".into(),
                "must list at least one axis".into(),
            ));
        }
        let mut names = Vec::new();
        let mut values = Vec::new();
        for (i, a) in spec.axes.iter().enumerate() {
            let field = format!("sweep.axes[{i}]");
            check_parameter(&format!("{field}.parameter"), &a.parameter)?;
            if names.contains(&a.parameter) {
                return Err(FieldError::new(
                    format!("{field}.parameter"),
                    format!("`{}` appears twice", a.parameter),
                ));
            }
            values.push(axis_values(&field, a)?);
            names.push(a.parameter.clone());
        }
        check_size(&values)?;
        let Some(ci) = names.iter().position(|n| *n == spec.continuation) else {
            return Err(FieldError::new(
                "sweep.continuation".into(),
                format!("`{}` is not one of the axes {:?}", spec.continuation, names),
            ));
        };
        let c = names.remove(ci);
        let cv = values.remove(ci);
        names.push(c);
        values.push(cv);
        if !(spec.min_step_fraction > 0.0 && spec.min_step_fraction <= 1.0) {
            return Err(FieldError::new(
                "sweep.min_step_fraction".into(),
                format!("must lie in (0, 1], got {}", spec.min_step_fraction),
            ));
        }
        if let Some(c) = &spec.compare {
            check_compare(c, &names)?;
        }
        if !spec.curves.is_empty() {
            check_curves(&names)?;
        }
        Ok(Grid {
            names,
            values,
            min_step_fraction: spec.min_step_fraction,
            compare: spec.compare.clone(),
            curves: spec.curves.clone(),
        })
    }

    /// [`Grid::new`], and every value of every axis checked against `base`: set alone into
    /// the base problem, each must give a valid problem ([`check_values`]). Every check of
    /// [`FlatFootSpec::validate`] on a sweepable parameter is an interval on that one
    /// parameter (the others fixed), so then every grid point, and every point on the
    /// continuation paths between them and the base, is a valid problem too.
    pub fn for_problem(spec: &SweepSpec, base: &FlatFootSpec) -> Result<Grid, FieldError> {
        let grid = Grid::new(spec)?;
        for (i, axis) in spec.axes.iter().enumerate() {
            let k = grid
                .names
                .iter()
                .position(|n| *n == axis.parameter)
                .expect("Grid::new keeps every axis");
            check_values(
                base,
                &format!("sweep.axes[{i}]"),
                &axis.parameter,
                &grid.values[k],
            )?;
        }
        Ok(grid)
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.values.iter().map(Vec::len).product()
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The branches: every combination of the non-continuation axes.
    pub fn branches(&self) -> Vec<Vec<f64>> {
        let fixed = &self.values[..self.values.len() - 1];
        let mut out = vec![Vec::new()];
        for axis in fixed {
            out = out
                .into_iter()
                .flat_map(|prefix| {
                    axis.iter().map(move |v| {
                        let mut p = prefix.clone();
                        p.push(*v);
                        p
                    })
                })
                .collect();
        }
        out
    }

    /// Values of the continuation axis.
    pub fn continuation_values(&self) -> &[f64] {
        self.values.last().map(Vec::as_slice).unwrap_or(&[])
    }

    /// The name of the continuation axis.
    pub(super) fn continuation_name(&self) -> &String {
        self.names.last().expect("grid has a continuation axis")
    }

    /// The parameter values (grid order) of point `i` of the branch with the values `fixed`
    /// of the other axes.
    pub(super) fn branch_point(&self, fixed: &[f64], i: usize) -> Vec<f64> {
        let mut v = fixed.to_vec();
        v.push(self.continuation_values()[i]);
        v
    }

    /// `values` (grid order) with their axis names.
    pub(super) fn named(&self, values: &[f64]) -> Vec<(String, f64)> {
        self.names
            .iter()
            .cloned()
            .zip(values.iter().copied())
            .collect()
    }
}

/// The values of axis `a` (at `field`): its list, or its range rounded to 12 decimals.
fn axis_values(field: &str, a: &AxisSpec) -> Result<Vec<f64>, Invalid> {
    let vals = match (&a.values, a.from, a.to, a.step) {
        (Some(v), None, None, None) => v.clone(),
        (None, Some(from), Some(to), Some(step)) => range_values(field, from, to, step)?,
        _ => {
            return Err(FieldError::new(
                field.to_string(),
                "give either `values` or all of `from`, `to`, `step`".into(),
            ))
        }
    };
    if vals.is_empty() {
        return Err(FieldError::new(
            format!("{field}.values"),
            "empty list of values".into(),
        ));
    }
    if vals.len() > MAX_GRID_POINTS {
        return Err(FieldError::new(
            format!("{field}.values"),
            format!(
                "{} values, more than the limit of {MAX_GRID_POINTS} grid points",
                vals.len()
            ),
        ));
    }
    if let Some(v) = vals.iter().find(|v| !v.is_finite() || **v < 0.0) {
        let end = if a.values.is_some() { "values" } else { "from" };
        return Err(FieldError::new(
            format!("{field}.{end}"),
            format!("values must be finite and ≥ 0, got {v}"),
        ));
    }
    Ok(vals)
}

/// `from, from + step, …` up to `to` (inclusive up to rounding).
fn range_values(field: &str, from: f64, to: f64, step: f64) -> Result<Vec<f64>, Invalid> {
    if !(step.is_finite() && step > 0.0) {
        return Err(FieldError::new(
            format!("{field}.step"),
            format!("must be > 0, got {step}"),
        ));
    }
    if !(from.is_finite() && to.is_finite()) || to < from {
        return Err(FieldError::new(
            format!("{field}.to"),
            format!("empty range from {from} to {to}"),
        ));
    }
    // Count in floating point first (finite or +inf: from, to, step are finite and step > 0):
    // a tiny step must not reach the allocator.
    let n = ((to - from) / step + 1e-9).floor();
    if n >= MAX_GRID_POINTS as f64 {
        return Err(FieldError::new(
            format!("{field}.step"),
            format!(
                "step {step} from {from} to {to} gives {} values, more than the limit of {MAX_GRID_POINTS} grid points",
                n + 1.0
            ),
        ));
    }
    Ok((0..=n as usize)
        .map(|k| round12(from + k as f64 * step))
        .collect())
}

/// At most [`MAX_GRID_POINTS`] points in all.
fn check_size(values: &[Vec<f64>]) -> Result<(), Invalid> {
    let points = values
        .iter()
        .try_fold(1_usize, |acc, v| acc.checked_mul(v.len()))
        .filter(|&n| n <= MAX_GRID_POINTS);
    if points.is_none() {
        let sizes: Vec<String> = values.iter().map(|v| v.len().to_string()).collect();
        return Err(FieldError::new(
            "sweep.axes".into(),
            format!(
                "the grid has {} points, more than the limit of {MAX_GRID_POINTS}",
                sizes.join(" × ")
            ),
        ));
    }
    Ok(())
}

/// `sweep.compare` names known published data whose axes the grid has.
fn check_compare(c: &str, names: &[String]) -> Result<(), Invalid> {
    let has = |n: &str| names.iter().any(|x| x == n);
    if c != "tables_3_3_3_4" {
        return Err(FieldError::new(
            "sweep.compare".into(),
            format!("unknown reference `{c}` (known: \"tables_3_3_3_4\")"),
        ));
    }
    if !(has("actuation.ratio") && has("actuation.k_ft")) {
        return Err(FieldError::new(
            "sweep.compare".into(),
            "tables_3_3_3_4 needs the axes actuation.ratio and actuation.k_ft".into(),
        ));
    }
    Ok(())
}

/// `sweep.curves` needs a plane of two differentiable parameters.
fn check_curves(names: &[String]) -> Result<(), Invalid> {
    let differentiable =
        |n: &String| crate::studies::sensitivity::DIFFERENTIABLE.contains(&n.as_str());
    if names.len() != 2 || !names.iter().all(differentiable) {
        return Err(FieldError::new(
            "sweep.curves".into(),
            format!(
                "needs exactly two axes, both among {}",
                crate::studies::sensitivity::DIFFERENTIABLE.join(", ")
            ),
        ));
    }
    Ok(())
}

fn round12(x: f64) -> f64 {
    (x * 1e12).round() / 1e12
}
