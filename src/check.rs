//! Checks of input values: a [`FieldError`] names the value that fails a check as a problem file
//! spells it (`actuation.k_ft`, `sweep.axes[1].values`), and a `Checker` collects the first
//! one. Walker specs, gait-planning specs, study tables and problem files all report through it,
//! so a value a study generates (a sweep point, a trial design) fails exactly as a file would.

/// A value that fails a check: the field, dotted as a problem file spells it, and what is
/// wrong with it. Written `field message` (`actuation.k_ft must be > 0, got 0`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} {message}")]
pub struct FieldError {
    /// The field (`actuation.k_ft`).
    pub field: String,
    /// What is wrong (`must be > 0, got 0`).
    pub message: String,
}

impl FieldError {
    /// The failure of `field` with `message`.
    pub fn new(field: String, message: String) -> Self {
        FieldError { field, message }
    }
}

/// Collects the first validation failure.
#[derive(Default)]
pub(crate) struct Checker {
    first: Option<FieldError>,
}

impl Checker {
    /// Records a failure of `field` unless an earlier one was recorded.
    pub(crate) fn fail(&mut self, field: &str, message: String) {
        if self.first.is_none() {
            self.first = Some(FieldError::new(field.to_string(), message));
        }
    }
    /// Whether `v` is finite (records a failure if not).
    pub(crate) fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(field, format!("must be a finite number, got {v}"));
            return false;
        }
        true
    }
    /// `v > 0`.
    pub(crate) fn positive(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v <= 0.0 {
            self.fail(field, format!("must be > 0, got {v}"));
        }
    }
    /// `v ≥ 0`.
    pub(crate) fn non_negative(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v < 0.0 {
            self.fail(field, format!("must be ≥ 0, got {v}"));
        }
    }
    /// `lo ≤ v ≤ hi`.
    pub(crate) fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(field, v) && !(lo..=hi).contains(&v) {
            self.fail(field, format!("must lie in [{lo}, {hi}], got {v}"));
        }
    }
    /// The first failure, if any.
    pub(crate) fn result(self) -> Result<(), FieldError> {
        match self.first {
            None => Ok(()),
            Some(e) => Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_failure_is_kept_and_written_field_first() {
        let mut c = Checker::default();
        c.positive("actuation.k_ft", 0.0);
        c.finite("solver.rtol", f64::NAN);
        let e = c.result().unwrap_err();
        assert_eq!(e.field, "actuation.k_ft");
        assert_eq!(e.to_string(), "actuation.k_ft must be > 0, got 0");
    }

    #[test]
    fn bounds_are_inclusive_and_nan_fails_as_not_finite() {
        let mut c = Checker::default();
        c.range("a", 1.0, 0.0, 1.0);
        c.non_negative("b", 0.0);
        assert!(c.result().is_ok());
        let mut c = Checker::default();
        c.range("c", f64::NAN, 0.0, 1.0);
        assert_eq!(
            c.result().unwrap_err().message,
            "must be a finite number, got NaN"
        );
    }
}
