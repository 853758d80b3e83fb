//! The `[sweep]` table of a problem file and the parameters a sweep may vary: read, set and
//! check them by dotted name, and build validated problem variants.

use crate::check::FieldError;
use crate::studies::boundary_curve::CurveKind;
use crate::studies::spec::FlatFootSpec;
use serde::{Deserialize, Serialize};

/// One axis of a sweep: either `from`/`to`/`step` or an explicit list of `values`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Dotted parameter name, e.g. `actuation.k_ft` (see [`PARAMETERS`]).
    pub parameter: String,
    /// First value of a range.
    pub from: Option<f64>,
    /// Last value of a range (inclusive, up to rounding).
    pub to: Option<f64>,
    /// Spacing of a range.
    pub step: Option<f64>,
    /// Explicit values (instead of a range).
    pub values: Option<Vec<f64>>,
}

/// The `[sweep]` table of a problem file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The parameter swept by continuation (one of the axes).
    pub continuation: String,
    /// The grid axes.
    pub axes: Vec<AxisSpec>,
    /// Smallest continuation step, as a fraction of the grid spacing, before a point is given
    /// up (default 1/4: two halvings).
    #[serde(default = "default_min_fraction")]
    pub min_step_fraction: f64,
    /// Also write `comparison.md` against published data: `"tables_3_3_3_4"` (needs axes
    /// `actuation.ratio` and `actuation.k_ft`).
    #[serde(default)]
    pub compare: Option<String>,
    /// Boundaries of a two-axis sweep to trace as curves in its plane by two-parameter
    /// continuation (`"fold"`, `"heel_off_onset"`; [`crate::studies::boundary_curve`]); both
    /// axes must be differentiable actuation parameters. A fold-curve point costs about 5 s
    /// of CPU, a heel-off point about 1 s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<CurveKind>,
}

fn default_min_fraction() -> f64 {
    0.25
}

/// Parameters a sweep may vary.
pub const PARAMETERS: [&str; 9] = [
    "actuation.k_ft",
    "actuation.ratio",
    "actuation.k_h",
    "actuation.b_a",
    "actuation.tau_hip",
    "geometry.ankle_to_toe",
    "geometry.ankle_to_heel",
    "geometry.foot_mass",
    "geometry.hip_mass",
];

/// Reads a parameter of a problem by its dotted name.
pub fn get_parameter(p: &FlatFootSpec, name: &str) -> Option<f64> {
    Some(match name {
        "actuation.k_ft" => p.actuation.k_ft,
        "actuation.ratio" => p.actuation.ratio,
        "actuation.k_h" => p.actuation.k_h,
        "actuation.b_a" => p.actuation.b_a,
        "actuation.tau_hip" => p.actuation.tau_hip,
        "geometry.ankle_to_toe" => p.geometry.ankle_to_toe,
        "geometry.ankle_to_heel" => p.geometry.ankle_to_heel,
        "geometry.foot_mass" => p.geometry.foot_mass,
        "geometry.hip_mass" => p.geometry.hip_mass,
        _ => return None,
    })
}

/// Sets a parameter of a problem by its dotted name.
pub fn set_parameter(p: &mut FlatFootSpec, name: &str, v: f64) -> Result<(), VariantError> {
    let slot = match name {
        "actuation.k_ft" => &mut p.actuation.k_ft,
        "actuation.ratio" => &mut p.actuation.ratio,
        "actuation.k_h" => &mut p.actuation.k_h,
        "actuation.b_a" => &mut p.actuation.b_a,
        "actuation.tau_hip" => &mut p.actuation.tau_hip,
        "geometry.ankle_to_toe" => &mut p.geometry.ankle_to_toe,
        "geometry.ankle_to_heel" => &mut p.geometry.ankle_to_heel,
        "geometry.foot_mass" => &mut p.geometry.foot_mass,
        "geometry.hip_mass" => &mut p.geometry.hip_mass,
        other => return Err(VariantError::UnknownParameter(other.to_string())),
    };
    *slot = v;
    Ok(())
}

/// `Err(FieldError)` unless `name` is one of [`PARAMETERS`].
pub fn check_parameter(field: &str, name: &str) -> Result<(), FieldError> {
    if PARAMETERS.contains(&name) {
        return Ok(());
    }
    Err(FieldError::new(
        field.to_string(),
        format!(
            "unknown parameter `{name}` (known: {})",
            PARAMETERS.join(", ")
        ),
    ))
}

/// Why a problem variant (a sweep grid point, an optimiser's trial design) is not a valid
/// problem: the same checks as a problem file ([`FlatFootSpec::validate`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VariantError {
    /// A parameter name that is not one of [`PARAMETERS`].
    #[error("unknown parameter `{0}` (known: {list})", list = PARAMETERS.join(", "))]
    UnknownParameter(String),
    /// The variant fails validation.
    #[error("{assignment} gives an invalid problem: {field} {message}")]
    Invalid {
        /// The values set, as `name = value, …`.
        assignment: String,
        /// Dotted field that fails.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

/// The problem `base` with parameters `names` set to `values`, validated like a problem file
/// ([`FlatFootSpec::validate`]; the study tables are not copied into the variant).
pub fn problem_at(
    base: &FlatFootSpec,
    names: &[String],
    values: &[f64],
) -> Result<FlatFootSpec, VariantError> {
    let mut p = base.clone();
    for (n, v) in names.iter().zip(values) {
        set_parameter(&mut p, n, *v)?;
    }
    p.validate()
        .map_err(|FieldError { field, message }| VariantError::Invalid {
            assignment: names
                .iter()
                .zip(values)
                .map(|(n, v)| format!("{n} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
            field,
            message,
        })?;
    Ok(p)
}

/// `Err(FieldError)` naming `field` (a grid axis or a design variable) when setting
/// parameter `name` of `base` to one of `values` gives an invalid problem.
pub fn check_values(
    base: &FlatFootSpec,
    field: &str,
    name: &str,
    values: &[f64],
) -> Result<(), FieldError> {
    let names = [name.to_string()];
    for v in values {
        problem_at(base, &names, std::slice::from_ref(v))
            .map_err(|e| FieldError::new(field.to_string(), format!("value {v}: {e}")))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_are_validated_like_files() {
        let crate::problem::Problem::FlatFoot(base) = crate::problem::Problem::load(None).unwrap()
        else {
            unreachable!("the embedded reference gait is a flat-foot problem")
        };
        let names = ["actuation.k_ft".to_string()];
        let err = problem_at(&base.spec, &names, &[0.0]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "actuation.k_ft = 0 gives an invalid problem: actuation.k_ft must be > 0, got 0"
        );
        let ok = problem_at(&base.spec, &names, &[0.3]).unwrap();
        assert_eq!(ok.actuation.k_ft, 0.3);
        let typo = problem_at(&base.spec, &["actuation.kft".to_string()], &[0.3]).unwrap_err();
        assert_eq!(typo, VariantError::UnknownParameter("actuation.kft".into()));
    }
}
