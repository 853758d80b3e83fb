//! The problems of the suite: names, how each is built, its start, its tolerances and its
//! published optimum where one exists.

use crate::check::FieldError;
use crate::planning::gcipm::{framework_bvp, FrameworkError};
use crate::planning::{prepare, GaitSpec, PlanError, Scheme};
use crate::problem::{
    PlanProblem, Problem, ProblemError, FIVE_LINK_CH2, FIVE_LINK_FAST, REFERENCE_GAIT,
};
use crate::studies::optimise::{self, Objective, OptimiseError};
use std::fmt;
use stride_solvers::hock_schittkowski;
use stride_solvers::nlp::Nlp;
use stride_solvers::sqp;

/// A case of the five-link benchmark NLP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FiveLinkCase {
    /// `problems/five_link_ch2.toml` (T = 1.5 s, S_L = 0.5 m).
    Reference,
    /// `problems/five_link_fast.toml` (T = 1.0 s).
    Fast,
    /// The fast case with `step_length = 0.30` m.
    FastShortStep,
}

impl FiveLinkCase {
    /// Every case.
    pub const ALL: [FiveLinkCase; 3] = [
        FiveLinkCase::Reference,
        FiveLinkCase::Fast,
        FiveLinkCase::FastShortStep,
    ];

    /// The benchmark's name of the case (also the IPOPT peer's `--case`).
    pub fn name(self) -> &'static str {
        match self {
            FiveLinkCase::Reference => "ref_T1.5",
            FiveLinkCase::Fast => "fast_T1.0",
            FiveLinkCase::FastShortStep => "fast_T1.0_SL0.3",
        }
    }

    /// The shipped problem file of the case, parsed.
    pub fn problem(self) -> Result<PlanProblem, BuildError> {
        let (text, origin) = match self {
            FiveLinkCase::Reference => (FIVE_LINK_CH2, "<embedded five_link_ch2.toml>"),
            _ => (FIVE_LINK_FAST, "<embedded five_link_fast.toml>"),
        };
        Ok(PlanProblem::from_toml(text, origin)?)
    }

    /// The planning specification of the case with `scheme` and `nodes` intervals.
    pub fn spec(self, scheme: Scheme, nodes: usize) -> Result<GaitSpec, BuildError> {
        let mut spec = self.problem()?.spec();
        spec.intervals = nodes;
        spec.scheme = scheme;
        if self == FiveLinkCase::FastShortStep {
            spec.step_length = 0.30;
        }
        spec.validate()?;
        Ok(spec)
    }
}

/// Why a problem of the suite could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// An embedded problem file does not read.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// The case's specification fails its checks.
    #[error(transparent)]
    Invalid(#[from] FieldError),
    /// The planning NLP could not be set up.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The GCIPM framework gives no BVP.
    #[error(transparent)]
    Framework(#[from] FrameworkError),
    /// The stiffness design NLP could not be set up.
    #[error(transparent)]
    Design(#[from] OptimiseError),
    /// A Hock–Schittkowski name that the subset does not hold.
    #[error("no HS problem {0}")]
    NoHs(&'static str),
    /// The embedded reference gait is not a flat-foot problem.
    #[error("the embedded reference gait is not a flat-foot walker")]
    NotFlatFoot,
}

/// One problem of the suite.
#[derive(Clone, Debug, PartialEq)]
pub enum SuiteProblem {
    /// The five-link NLP of a case, scheme and number of intervals, from the Sec. 7 guess.
    FiveLink {
        /// Case.
        case: FiveLinkCase,
        /// Collocation scheme.
        scheme: Scheme,
        /// Number of intervals N.
        nodes: usize,
    },
    /// A Hock–Schittkowski problem (its book name, e.g. `"HS71"`), from the book's start.
    Hs(&'static str),
    /// The framework BVP of the GCIPM planner on a case's `[framework]` table (ref_T1.5 or
    /// fast_T1.0), from its initial guess.
    Gcipm(FiveLinkCase),
    /// The stiffness design NLP of `stride optimise --objective cot` on the embedded
    /// reference walker, from its own design.
    Design,
}

/// The 18 five-link combinations, case by case, trap before hs, N = 20, 40, 80.
pub fn five_link() -> Vec<SuiteProblem> {
    FiveLinkCase::ALL
        .into_iter()
        .flat_map(|case| {
            [Scheme::Trap, Scheme::Hs]
                .into_iter()
                .flat_map(move |scheme| {
                    [20, 40, 80].map(|nodes| SuiteProblem::FiveLink {
                        case,
                        scheme,
                        nodes,
                    })
                })
        })
        .collect()
}

/// The Hock–Schittkowski subset.
pub fn hock_schittkowski() -> Vec<SuiteProblem> {
    hock_schittkowski::subset()
        .into_iter()
        .map(|e| SuiteProblem::Hs(e.name))
        .collect()
}

/// The framework BVP on the two cases with a `[framework]` table.
pub fn gcipm() -> Vec<SuiteProblem> {
    vec![
        SuiteProblem::Gcipm(FiveLinkCase::Reference),
        SuiteProblem::Gcipm(FiveLinkCase::Fast),
    ]
}

/// What a solver needs of a problem beyond the NLP: where to start, the SQP settings its own
/// command uses, and how the answer is judged.
pub struct Setup<'n> {
    /// The NLP.
    pub nlp: &'n dyn Nlp,
    /// Start point.
    pub x0: &'n [f64],
    /// The SQP settings of the command that solves this problem (`stride plan`, `stride
    /// optimise`, or defaults with 300 iterations for the HS problems and the BVP).
    pub sqp: sqp::Settings,
}

impl SuiteProblem {
    /// The problem's name: `five_link/<case>/<scheme>/<N>`, `hs/<name>`, `gcipm/<case>` or
    /// `design/cot`.
    pub fn name(&self) -> String {
        match self {
            SuiteProblem::FiveLink {
                case,
                scheme,
                nodes,
            } => format!("five_link/{}/{}/{nodes}", case.name(), scheme.name()),
            SuiteProblem::Hs(name) => format!("hs/{name}"),
            SuiteProblem::Gcipm(case) => format!("gcipm/{}", case.name()),
            SuiteProblem::Design => "design/cot".into(),
        }
    }

    /// The problem named `name` (as [`SuiteProblem::name`] writes it), if it is in the suite.
    pub fn parse(name: &str) -> Option<Self> {
        crate::solver_suite::Suite::All
            .problems()
            .into_iter()
            .find(|p| p.name() == name)
    }

    /// The family's name (the first component of [`SuiteProblem::name`]).
    pub fn family(&self) -> &'static str {
        match self {
            SuiteProblem::FiveLink { .. } => "five_link",
            SuiteProblem::Hs(_) => "hs",
            SuiteProblem::Gcipm(_) => "gcipm",
            SuiteProblem::Design => "design",
        }
    }

    /// The name with `/` replaced by `__`: a file name.
    pub fn slug(&self) -> String {
        self.name().replace('/', "__")
    }

    /// Largest row or bound violation a solution may have \[the rows' units\]: the IPOPT
    /// peer's `constr_viol_tol` 1e-9 with a margin of ten for the five-link NLP and the BVP, and
    /// 1e-6 (the SQP's tolerance there) for the HS problems and the design NLP.
    pub fn tol_violation(&self) -> f64 {
        match self {
            SuiteProblem::FiveLink { .. } | SuiteProblem::Gcipm(_) => 1e-8,
            SuiteProblem::Hs(_) | SuiteProblem::Design => 1e-6,
        }
    }

    /// The published optimal value and other published local minima (HS problems only).
    pub fn published(&self) -> Option<Published> {
        let SuiteProblem::Hs(name) = self else {
            return None;
        };
        let e = hock_schittkowski::subset()
            .into_iter()
            .find(|e| e.name == *name)?;
        Some(Published {
            optimum: e.optimum,
            other_local_minima: e.other_local_minima,
            has_kkt_point: e.has_kkt_point,
        })
    }

    /// Builds the problem afresh and hands it to `solve` (each call builds a new NLP, so no
    /// evaluation cache survives from one solve to the next).
    pub fn with<R>(&self, solve: impl FnOnce(Setup<'_>) -> R) -> Result<R, BuildError> {
        match self {
            SuiteProblem::FiveLink {
                case,
                scheme,
                nodes,
            } => {
                let sqp = case.problem()?.settings();
                let prepared = prepare(&case.spec(*scheme, *nodes)?)?;
                Ok(solve(Setup {
                    nlp: &prepared.nlp,
                    x0: &prepared.initial_guess,
                    sqp,
                }))
            }
            SuiteProblem::Hs(name) => {
                let e = hock_schittkowski::subset()
                    .into_iter()
                    .find(|e| e.name == *name)
                    .ok_or(BuildError::NoHs(name))?;
                Ok(solve(Setup {
                    nlp: e.nlp.as_ref(),
                    x0: &e.start,
                    sqp: default_sqp(),
                }))
            }
            SuiteProblem::Gcipm(case) => {
                let spec = case.problem()?.framework_spec();
                let (bvp, _, _) = framework_bvp(&spec)?;
                let x0 = bvp.initial_guess();
                Ok(solve(Setup {
                    nlp: &bvp,
                    x0: &x0,
                    sqp: default_sqp(),
                }))
            }
            SuiteProblem::Design => {
                let Problem::FlatFoot(p) =
                    Problem::from_toml(REFERENCE_GAIT, "<embedded reference_gait.toml>")?
                else {
                    return Err(BuildError::NotFlatFoot);
                };
                let spec = p.optimise.clone().unwrap_or_default();
                let settings = optimise::sqp_settings(spec.max_iterations);
                optimise::with_design_nlp(&p.spec, &spec, Objective::Cot, |nlp, x0| {
                    solve(Setup {
                        nlp,
                        x0,
                        sqp: settings,
                    })
                })
                .map_err(BuildError::from)
            }
        }
    }
}

impl fmt::Display for SuiteProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// The SQP settings of the problems without a command of their own: defaults, 300 iterations.
fn default_sqp() -> sqp::Settings {
    sqp::Settings {
        max_iterations: 300,
        ..sqp::Settings::default()
    }
}

/// Published values of an HS problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Published {
    /// The published optimal value `f*`.
    pub optimum: f64,
    /// Other local minima known in the literature.
    pub other_local_minima: Vec<f64>,
    /// `false` where no KKT point exists at the optimum (a solver must not claim convergence).
    pub has_kkt_point: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_unique() {
        let all = crate::solver_suite::Suite::All.problems();
        assert_eq!(all.len(), 18 + 10 + 2 + 1);
        for p in &all {
            assert_eq!(SuiteProblem::parse(&p.name()).as_ref(), Some(p));
            assert_eq!(all.iter().filter(|q| q.slug() == p.slug()).count(), 1);
        }
        assert_eq!(SuiteProblem::parse("hs/HS999"), None);
    }

    #[test]
    fn every_small_problem_builds_with_a_start_of_the_right_size() {
        let small: Vec<SuiteProblem> = hock_schittkowski()
            .into_iter()
            .chain(gcipm())
            .chain([SuiteProblem::FiveLink {
                case: FiveLinkCase::FastShortStep,
                scheme: Scheme::Trap,
                nodes: 20,
            }])
            .collect();
        for p in small {
            let n = p.with(|s| (s.nlp.n(), s.x0.len())).expect("builds");
            assert_eq!(n.0, n.1, "{p}");
        }
    }
}
