//! The solver suite: every NLP solver of the comparison on every problem it applies to, one
//! record per (problem, solver), verdicts that count wrong answers as failures, and the
//! Dolan–Moré performance profiles of [`stride_solvers::performance_profile`].
//!
//! Problems ([`SuiteProblem`]): the 18 five-link combinations of the benchmark NLP
//! (`docs/five_link_nlp.md`: cases ref_T1.5, fast_T1.0, fast_T1.0_SL0.3 × trap/hs × N = 20, 40,
//! 80, from the Sec. 7 guess), the Hock–Schittkowski subset of
//! [`stride_solvers::hock_schittkowski`] (published optima), the framework BVP of the thesis's
//! GCIPM planner on both shipped cases (a square system, zero objective), and the stiffness
//! design NLP of `stride optimise --objective cot` from the reference walker's own design.
//!
//! Solvers ([`SuiteSolver`]): our SQP, our interior-point method, ripopt (when built with the
//! `ripopt` feature) and IPOPT (the CasADi peer in `benches/peers/`, run as a separate process by
//! the command line; never a dependency of the build). [`SuiteSolver::applies_to`] says where a
//! solver applies and why not elsewhere. [`run`] solves in this process; [`verdict`] judges a
//! set of [`record::Record`]s.

pub mod problems;
pub mod record;
pub mod run;
pub mod verdict;

pub use problems::{FiveLinkCase, SuiteProblem};

pub use crate::studies::journal::Shard;
use serde::{Deserialize, Serialize};

/// A family of problems (`--suite`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Suite {
    /// The 18 five-link combinations.
    FiveLink,
    /// The Hock–Schittkowski subset.
    Hs,
    /// The GCIPM framework BVP (both cases).
    Gcipm,
    /// The stiffness design NLP of `stride optimise --objective cot`.
    Design,
    /// Everything above.
    All,
}

impl Suite {
    /// The problems of the family, in the suite's order.
    pub fn problems(self) -> Vec<SuiteProblem> {
        match self {
            Suite::FiveLink => problems::five_link(),
            Suite::Hs => problems::hock_schittkowski(),
            Suite::Gcipm => problems::gcipm(),
            Suite::Design => vec![SuiteProblem::Design],
            Suite::All => [Suite::FiveLink, Suite::Hs, Suite::Gcipm, Suite::Design]
                .into_iter()
                .flat_map(Suite::problems)
                .collect(),
        }
    }
}

/// A solver of the suite (`--solvers`).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum SuiteSolver {
    /// Our stabilised SQP with Clarabel QPs ([`stride_solvers::sqp`]).
    Sqp,
    /// Our primal–dual interior-point method ([`stride_solvers::ipm`]).
    Ipm,
    /// ripopt, the pure-Rust IPOPT-like crate (feature `ripopt`).
    Ripopt,
    /// IPOPT through the CasADi peer (a separate Python process).
    Ipopt,
}

impl SuiteSolver {
    /// Every solver, in the order of tables and profiles.
    pub const ALL: [SuiteSolver; 4] = [
        SuiteSolver::Sqp,
        SuiteSolver::Ipm,
        SuiteSolver::Ripopt,
        SuiteSolver::Ipopt,
    ];

    /// Lower-case name, as on the command line and in records.
    pub fn name(self) -> &'static str {
        match self {
            SuiteSolver::Sqp => "sqp",
            SuiteSolver::Ipm => "ipm",
            SuiteSolver::Ripopt => "ripopt",
            SuiteSolver::Ipopt => "ipopt",
        }
    }

    /// The solver named `name`, if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// `Ok` where the solver applies to `problem`, otherwise why not (said in the report).
    pub fn applies_to(self, problem: &SuiteProblem) -> Result<(), &'static str> {
        let exact_hessian = !matches!(problem, SuiteProblem::Gcipm(_) | SuiteProblem::Design);
        match self {
            SuiteSolver::Sqp | SuiteSolver::Ripopt => Ok(()),
            SuiteSolver::Ipm if !exact_hessian => {
                Err("needs an exact Hessian, which this NLP does not provide")
            }
            SuiteSolver::Ipopt if !exact_hessian => {
                Err("the CasADi peer transcribes only the five-link NLP and the HS subset")
            }
            _ => Ok(()),
        }
    }

    /// `true` if this build can run the solver in this process (ripopt needs the `ripopt`
    /// feature; IPOPT is never in-process).
    pub fn in_process(self) -> bool {
        match self {
            SuiteSolver::Sqp | SuiteSolver::Ipm => true,
            SuiteSolver::Ripopt => cfg!(feature = "ripopt"),
            SuiteSolver::Ipopt => false,
        }
    }
}

/// One unit of work: a problem and a solver that applies to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// The problem.
    pub problem: SuiteProblem,
    /// The solver.
    pub solver: SuiteSolver,
}

/// The tasks of `problems` × `solvers` where the solver applies, problem by problem in order.
pub fn tasks(problems: &[SuiteProblem], solvers: &[SuiteSolver]) -> Vec<Task> {
    problems
        .iter()
        .flat_map(|p| {
            solvers
                .iter()
                .filter(|s| s.applies_to(p).is_ok())
                .map(|&solver| Task {
                    problem: p.clone(),
                    solver,
                })
        })
        .collect()
}

/// The tasks of `shard` (task `i` belongs to shard `i % N == K − 1`: the shards of a job array
/// get similar mixes of problem sizes; together they hold every task exactly once).
pub fn shard(tasks: Vec<Task>, shard: Shard) -> Vec<Task> {
    tasks
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.owns(*i))
        .map(|(_, t)| t)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shards_partition_the_tasks() {
        let all = tasks(&Suite::All.problems(), &SuiteSolver::ALL);
        let mut seen: Vec<Task> = (1..=3)
            .flat_map(|k| shard(all.clone(), Shard { k, n: 3 }))
            .collect();
        assert_eq!(seen.len(), all.len());
        for t in &all {
            let i = seen.iter().position(|s| s == t).expect("task in a shard");
            seen.remove(i);
        }
    }

    #[test]
    fn solvers_that_do_not_apply_are_left_out_with_a_reason() {
        let all = tasks(&Suite::All.problems(), &SuiteSolver::ALL);
        assert!(all.iter().all(|t| t.solver.applies_to(&t.problem).is_ok()));
        // 18 five-link × 4 + 10 HS × 4 + (2 GCIPM + 1 design) × (SQP, ripopt by L-BFGS).
        assert_eq!(all.len(), 18 * 4 + 10 * 4 + 3 * 2);
        assert!(SuiteSolver::Ipm.applies_to(&SuiteProblem::Design).is_err());
        for s in SuiteSolver::ALL {
            assert_eq!(SuiteSolver::parse(s.name()), Some(s));
        }
    }
}
