//! The crate's error vocabulary, in the manner of diffsol's `DiffsolError`: one [`Error`] that
//! gathers each solver's own error type through `#[from]`, and the [`SettingsError`] that
//! every solver's `Settings::validate` returns.
//!
//! The solvers report how a solve ended in their `Status` (which never panics and always comes
//! with the last iterate); these errors are what went wrong *before* or *inside* one step: bad
//! settings, inconsistent problem data, a failed factorisation, a model that could not be
//! evaluated. Where a status carries such an error, it carries its text, so that the status
//! prints as it always has.

/// Invalid settings: the offending field, its value and what it must satisfy.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid setting `{field}` = {value}: must be {requirement}")]
pub struct SettingsError {
    /// Name of the field.
    pub field: &'static str,
    /// Its value (integers and flags converted to `f64`).
    pub value: f64,
    /// The condition it violates.
    pub requirement: &'static str,
}

impl SettingsError {
    /// `Ok` if `ok`, else the error naming `field`.
    pub(crate) fn check(
        field: &'static str,
        value: f64,
        ok: bool,
        requirement: &'static str,
    ) -> Result<(), SettingsError> {
        if ok {
            Ok(())
        } else {
            Err(SettingsError {
                field,
                value,
                requirement,
            })
        }
    }
}

/// Positive and finite.
pub(crate) fn positive(v: f64) -> bool {
    v > 0.0 && v.is_finite()
}

/// Requirement text of [`positive`].
pub(crate) const POSITIVE: &str = "positive and finite";

/// Every error of this crate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// Invalid solver settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// Inconsistent problem data of an [`crate::nlp::Nlp`] or a start point.
    #[error(transparent)]
    Problem(#[from] crate::nlp::ProblemError),
    /// A sparse factorisation could not be set up.
    #[error(transparent)]
    Factorisation(#[from] FactorisationError),
    /// A QP subproblem of the SQP failed.
    #[error(transparent)]
    Qp(#[from] crate::sqp::QpError),
    /// A map of [`crate::newton`] could not be used.
    #[error(transparent)]
    Map(#[from] crate::newton::MapError),
    /// A continuation corrector failed.
    #[error(transparent)]
    Corrector(#[from] crate::continuation::CorrectorError),
    /// Least-squares residuals could not be used.
    #[error(transparent)]
    Residual(#[from] crate::least_squares::ResidualError),
}

/// A sparse factorisation's symbolic analysis failed (the factoriser's message attached).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FactorisationError {
    /// The interior-point KKT matrix.
    #[error("KKT symbolic analysis: {0}")]
    Kkt(String),
    /// The SQP's `LDLᵀ` of the convexified Hessian.
    #[error("LDL setup failed: {0}")]
    Ldl(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_print_their_source_and_convert() {
        let e: Error = SettingsError {
            field: "tol",
            value: -1.0,
            requirement: POSITIVE,
        }
        .into();
        assert_eq!(
            e.to_string(),
            "invalid setting `tol` = -1: must be positive and finite"
        );
        assert!(matches!(e, Error::Settings(ref s) if s.field == "tol"));
        let e: Error = FactorisationError::Kkt("no memory".into()).into();
        assert_eq!(e.to_string(), "KKT symbolic analysis: no memory");
        assert!(SettingsError::check("tol", 1.0, positive(1.0), POSITIVE).is_ok());
        assert!(!positive(f64::INFINITY) && !positive(0.0) && !positive(f64::NAN));
    }
}
