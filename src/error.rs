//! The crate's error vocabulary in one type, in the manner of diffsol's `DiffsolError` and of
//! [`stride_solvers::Error`]: [`Error`] gathers every public error type of the library through
//! `#[from]`, each printing exactly as it does on its own (`#[error(transparent)]`), so that a
//! caller that does not care which study failed (the Python bindings, a script) can use `?`
//! on all of them and still ask whether the input was at fault ([`Error::is_input`]) and which
//! field it named ([`Error::field`]).
//!
//! It sits on the top floor: it names the error of every module below.

use crate::check::FieldError;
use crate::hybrid::dynamics::ContactError;
use crate::hybrid::Failure;
use crate::mechanics::linalg::SolveError;
use crate::models::simplest::SimplestFailure;
use crate::planning::gcipm::{FrameworkError, StartError};
use crate::planning::guess::GuessError;
use crate::planning::metrics::MetricsError;
use crate::planning::reintegrate::ReintegrationError;
use crate::planning::PlanError;
use crate::problem::ProblemError;
use crate::report::figures::FigureError;
use crate::report::ReportError;
use crate::solver_suite::problems::BuildError;
use crate::solver_suite::record::RecordError;
use crate::solver_suite::run::RunError;
use crate::studies::boundary_curve::heel_off::OnsetError;
use crate::studies::boundary_curve::CurveError;
use crate::studies::calibrate::{CalibrationError, CalibrationPointError};
use crate::studies::family::FamilyError;
use crate::studies::journal::{JournalError, ShardError};
use crate::studies::kneed_optimise::{DesignVariableError, KneedOptimiseError, NoCycle};
use crate::studies::limit_cycle::UnknownName;
use crate::studies::optimise::OptimiseError;
use crate::studies::sensitivity::SensitivityError;
use crate::studies::spec::kneed::FlatFeetUnsupported;
use crate::studies::sweep::VariantError;
use crate::studies::thesis_ch2::comparison::ComparisonError;
use crate::walker;

/// Every error of the stride crate (and of [`stride_solvers`]), each printing as its own type.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value that fails a check, naming the field ([`crate::check`]).
    #[error(transparent)]
    Field(#[from] FieldError),
    /// A singular linear system ([`crate::mechanics::linalg`]).
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A failed step of the simplest walker ([`crate::models::simplest`]).
    #[error(transparent)]
    Simplest(#[from] SimplestFailure),
    /// A step that stopped early ([`crate::hybrid`]).
    #[error(transparent)]
    Step(#[from] Failure),
    /// Constrained dynamics without a solution ([`crate::hybrid::dynamics`]).
    #[error(transparent)]
    Contact(#[from] ContactError),
    /// A plan that could not be set up ([`crate::planning`]).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A start point of the planning NLP that could not be built ([`crate::planning::guess`]).
    #[error(transparent)]
    Guess(#[from] GuessError),
    /// The GCIPM framework produced no gait ([`crate::planning::gcipm`]).
    #[error(transparent)]
    Framework(#[from] FrameworkError),
    /// The framework gait gives no start point for the NLP ([`crate::planning::gcipm`]).
    #[error(transparent)]
    NlpStart(#[from] StartError),
    /// A plan's metrics could not be evaluated ([`crate::planning::metrics`]).
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    /// A plan's re-integration failed ([`crate::planning::reintegrate`]).
    #[error(transparent)]
    Reintegration(#[from] ReintegrationError),
    /// A section-state name that a limit-cycle report does not hold.
    #[error(transparent)]
    UnknownName(#[from] UnknownName),
    /// A flat-foot problem variant that is not valid ([`crate::studies::sweep`]).
    #[error(transparent)]
    Variant(#[from] VariantError),
    /// Sensitivities that could not be computed ([`crate::studies::sensitivity`]).
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    /// A family of cycles that cannot be evaluated ([`crate::studies::family`]).
    #[error(transparent)]
    Family(#[from] FamilyError),
    /// A boundary curve that could not be traced ([`crate::studies::boundary_curve`]).
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// A heel-off onset that could not be located ([`crate::studies::boundary_curve`]).
    #[error(transparent)]
    Onset(#[from] OnsetError),
    /// A flat-foot optimisation that could not run ([`crate::studies::optimise`]).
    #[error(transparent)]
    Optimise(#[from] OptimiseError),
    /// A kneed-walker optimisation that could not run ([`crate::studies::kneed_optimise`]).
    #[error(transparent)]
    KneedOptimise(#[from] KneedOptimiseError),
    /// A design variable that a kneed walker does not have.
    #[error(transparent)]
    DesignVariable(#[from] DesignVariableError),
    /// A kneed design without a limit cycle.
    #[error(transparent)]
    NoCycle(#[from] NoCycle),
    /// A calibration that failed ([`crate::studies::calibrate`]).
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// A calibration point without a limit cycle.
    #[error(transparent)]
    CalibrationPoint(#[from] CalibrationPointError),
    /// A command that does not support a kneed walker on flat feet yet.
    #[error(transparent)]
    FlatFeet(#[from] FlatFeetUnsupported),
    /// A text that is not a shard `K/N` ([`crate::studies::journal`]).
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A sweep journal line that is not a point ([`crate::studies::journal`]).
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// A Chapter 2 comparison that could not be computed
    /// ([`crate::studies::thesis_ch2::comparison`]).
    #[error(transparent)]
    Comparison(#[from] ComparisonError),
    /// A problem file that does not read or validate ([`crate::problem`]).
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A suite problem that could not be built ([`crate::solver_suite`]).
    #[error(transparent)]
    SuiteBuild(#[from] BuildError),
    /// A suite problem that could not be solved in this process ([`crate::solver_suite`]).
    #[error(transparent)]
    SuiteRun(#[from] RunError),
    /// A suite record that could not be read or written ([`crate::solver_suite::record`]).
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The walker facade ([`crate::walker`]).
    #[error(transparent)]
    Walker(#[from] walker::Error),
    /// A figure that could not be drawn ([`crate::report::figures`]).
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// A report that could not be written ([`crate::report`]).
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The numerics ([`stride_solvers`]).
    #[error(transparent)]
    Solvers(#[from] stride_solvers::Error),
}

impl Error {
    /// The input field (a dotted problem-file field, or the parameter name asked for) that the
    /// error names, when the error is a bad input.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::Field(e) => Some(&e.field),
            Error::Problem(e) => problem_field(e),
            Error::Plan(PlanError::Invalid(e)) => Some(&e.field),
            Error::Comparison(ComparisonError::Nlp(PlanError::Invalid(e))) => Some(&e.field),
            Error::Variant(e) => Some(variant_field(e)),
            Error::Family(FamilyError::Variant(e)) | Error::Curve(CurveError::Variant(e)) => {
                Some(variant_field(e))
            }
            Error::CalibrationPoint(CalibrationPointError::Variant(e)) => Some(variant_field(e)),
            Error::Sensitivity(e) => sensitivity_field(e),
            Error::Family(FamilyError::Sensitivity(e))
            | Error::Curve(CurveError::Sensitivity(e)) => sensitivity_field(e),
            Error::Optimise(OptimiseError::Invalid { field, .. }) => Some(field),
            Error::KneedOptimise(KneedOptimiseError::Invalid(e)) => Some(&e.field),
            Error::DesignVariable(e) => Some(design_variable(e)),
            Error::UnknownName(e) => Some(&e.name),
            Error::Walker(walker::Error::Invalid(e)) => problem_field(e),
            Error::Walker(walker::Error::UnknownParameter { name }) => Some(name),
            Error::Walker(walker::Error::UnknownName(e)) => Some(&e.name),
            Error::Report(ReportError::Problem(e)) => problem_field(e),
            Error::SuiteBuild(BuildError::Invalid(e)) => Some(&e.field),
            Error::SuiteBuild(BuildError::Problem(e)) => problem_field(e),
            Error::Solvers(stride_solvers::Error::Settings(e)) => Some(e.field),
            _ => None,
        }
    }

    /// Whether the error is a bad input (a value that fails validation, an unknown name, a
    /// malformed file or argument), rather than a solver or model failure or an I/O error.
    pub fn is_input(&self) -> bool {
        match self {
            Error::Field(_)
            | Error::Variant(_)
            | Error::DesignVariable(_)
            | Error::UnknownName(_)
            | Error::FlatFeet(_)
            | Error::Shard(_)
            | Error::Journal(_) => true,
            Error::Problem(e) | Error::Report(ReportError::Problem(e)) => problem_is_input(e),
            Error::Plan(e) | Error::Comparison(ComparisonError::Nlp(e)) => plan_is_input(e),
            Error::Guess(e) => guess_is_input(e),
            Error::Sensitivity(e) => sensitivity_field(e).is_some(),
            Error::Family(e) => match e {
                FamilyError::Variant(_) => true,
                FamilyError::Sensitivity(e) => sensitivity_field(e).is_some(),
                FamilyError::Step(_) => false,
            },
            Error::Curve(e) => match e {
                CurveError::Variant(_) => true,
                CurveError::Sensitivity(e) => sensitivity_field(e).is_some(),
                _ => false,
            },
            Error::CalibrationPoint(e) => matches!(e, CalibrationPointError::Variant(_)),
            Error::Optimise(e) => matches!(e, OptimiseError::Invalid { .. }),
            Error::KneedOptimise(e) => matches!(e, KneedOptimiseError::Invalid(_)),
            Error::Walker(e) => match e {
                walker::Error::Invalid(e) => problem_is_input(e),
                walker::Error::UnknownParameter { .. } | walker::Error::UnknownName(_) => true,
                walker::Error::NoLimitCycle { .. } | walker::Error::Step(_) => false,
            },
            Error::SuiteBuild(e) => build_is_input(e),
            Error::SuiteRun(e) => match e {
                RunError::Build(e) => build_is_input(e),
                RunError::NotInProcess { .. }
                | RunError::NotApplicable { .. }
                | RunError::StartLength { .. } => true,
            },
            Error::Solvers(e) => matches!(
                e,
                stride_solvers::Error::Settings(_) | stride_solvers::Error::Problem(_)
            ),
            _ => false,
        }
    }
}

/// The field a problem file's error names (none for I/O and syntax errors).
fn problem_field(e: &ProblemError) -> Option<&str> {
    match e {
        ProblemError::Invalid { field, .. } => Some(field),
        ProblemError::Io { .. } | ProblemError::Parse { .. } => None,
    }
}

/// A file that does not parse or validate is bad input; one that cannot be read is I/O.
fn problem_is_input(e: &ProblemError) -> bool {
    !matches!(e, ProblemError::Io { .. })
}

/// The field (or parameter name) of an invalid problem variant.
fn variant_field(e: &VariantError) -> &str {
    match e {
        VariantError::UnknownParameter(name) => name,
        VariantError::Invalid { field, .. } => field,
    }
}

/// The parameter without an exact derivative, if that is the error.
fn sensitivity_field(e: &SensitivityError) -> Option<&str> {
    match e {
        SensitivityError::NotDifferentiable(name) => Some(name),
        _ => None,
    }
}

/// The design variable named.
fn design_variable(e: &DesignVariableError) -> &str {
    match e {
        DesignVariableError::NoHip(name)
        | DesignVariableError::NotLatched(name)
        | DesignVariableError::Unknown(name) => name,
    }
}

/// A specification that fails its checks, or asks for postures out of reach.
fn plan_is_input(e: &PlanError) -> bool {
    match e {
        PlanError::Invalid(_) => true,
        PlanError::Guess(e) => guess_is_input(e),
    }
}

/// Postures out of reach and motions of the wrong length come from the input; non-finite
/// entries from the model.
fn guess_is_input(e: &GuessError) -> bool {
    !matches!(e, GuessError::NonFinite)
}

/// Unknown names and invalid specifications are bad input; the embedded problems failing
/// or a solver failing to set up are not.
fn build_is_input(e: &BuildError) -> bool {
    match e {
        BuildError::Invalid(_) | BuildError::NoHs(_) => true,
        BuildError::Problem(e) => problem_is_input(e),
        BuildError::Plan(e) => plan_is_input(e),
        BuildError::Framework(_) | BuildError::Design(_) | BuildError::NotFlatFoot => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_error() -> Error {
        FieldError::new("gait.nodes".into(), "must be even, got 3".into()).into()
    }

    #[test]
    fn errors_print_as_their_own_type() {
        assert_eq!(field_error().to_string(), "gait.nodes must be even, got 3");
        let e: Error = VariantError::UnknownParameter("k".into()).into();
        assert_eq!(
            e.to_string(),
            VariantError::UnknownParameter("k".into()).to_string()
        );
    }

    #[test]
    fn the_field_is_the_one_the_bad_input_names() {
        assert_eq!(field_error().field(), Some("gait.nodes"));
        let e: Error =
            PlanError::from(FieldError::new("gait.step_length".into(), "x".into())).into();
        assert_eq!(e.field(), Some("gait.step_length"));
        let e: Error = walker::Error::UnknownParameter {
            name: "k_xx".into(),
        }
        .into();
        assert_eq!(e.field(), Some("k_xx"));
        let e: Error = ProblemError::Invalid {
            origin: "p.toml".into(),
            field: "actuation.k_ft".into(),
            message: "must be positive".into(),
        }
        .into();
        assert_eq!(e.field(), Some("actuation.k_ft"));
        let e: Error = DesignVariableError::Unknown("hip.mass".into()).into();
        assert_eq!(e.field(), Some("hip.mass"));
        let e: Error = Failure::HipFall { t: 0.1 }.into();
        assert_eq!(e.field(), None);
        let e: Error = stride_solvers::Error::from(stride_solvers::SettingsError {
            field: "tol",
            value: -1.0,
            requirement: "positive",
        })
        .into();
        assert_eq!(e.field(), Some("tol"));
    }

    #[test]
    fn bad_input_is_told_from_model_failures_and_io() {
        assert!(field_error().is_input());
        let e: Error = walker::Error::Invalid(ProblemError::Parse {
            origin: "p.toml".into(),
            message: "expected `=`".into(),
        })
        .into();
        assert!(e.is_input());
        let e: Error = "2"
            .parse::<crate::studies::journal::Shard>()
            .unwrap_err()
            .into();
        assert!(e.is_input());
        let e: Error = ProblemError::Io {
            path: "/nonexistent".into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        }
        .into();
        assert!(!e.is_input(), "I/O is not bad input");
        let e: Error = Failure::HipFall { t: 0.1 }.into();
        assert!(!e.is_input(), "a fall is a model failure");
        let e: Error = walker::Error::Step(Failure::NoStrike { t: 3.0 }).into();
        assert!(!e.is_input());
        let e: Error = OptimiseError::NoFeasibleStart(9).into();
        assert!(!e.is_input());
        let e: Error = OptimiseError::Invalid {
            field: "optimise.variables[0].lower".into(),
            message: "x".into(),
        }
        .into();
        assert!(e.is_input());
        assert_eq!(e.field(), Some("optimise.variables[0].lower"));
    }
}
