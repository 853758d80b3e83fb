//! Verdicts: which records are successes. A solve succeeds only when the solver reports
//! convergence, the point meets the problem's violation tolerance
//! ([`SuiteProblem::tol_violation`]), and its objective agrees with the best known value to
//! [`TOL_OBJECTIVE`] relative (`|f − f_best| ≤ 1e-6 · max(1, |f_best|)`), or it is a different
//! local minimum: a published one (HS), or one verified by a cross-start — the solver that
//! found the best value, started at this point, converges and stays at this objective.
//!
//! The best known value is the published optimum for the HS problems and otherwise the lowest
//! objective among the converged, feasible records of the problem. On a problem without a KKT
//! point (HS13) the correct answer is not to claim convergence; such problems enter no
//! profile.

use super::record::{CrossStart, Record};
use super::{SuiteProblem, SuiteSolver};
use serde::Serialize;
use std::fmt;
use stride_solvers::performance_profile::{self, Profile};

/// Relative objective agreement with the best known value.
pub const TOL_OBJECTIVE: f64 = 1e-6;

/// The verdict on one record.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    /// At the best known objective.
    Solved,
    /// At another local minimum, published or verified by a cross-start.
    OtherMinimum {
        /// How it is known.
        evidence: String,
    },
    /// Converged and feasible, but at a different objective that is not verified.
    WrongObjective {
        /// Its objective.
        objective: f64,
        /// The best known.
        best: f64,
    },
    /// Reports convergence but violates the rows or bounds.
    Infeasible {
        /// Largest violation.
        violation: f64,
    },
    /// The solver did not report convergence.
    NotConverged,
    /// Claims convergence on a problem without a KKT point.
    FalseConvergence,
    /// Does not claim convergence on a problem without a KKT point (correct).
    Refused,
}

impl Verdict {
    /// `true` for the verdicts that count as a solve.
    pub fn success(&self) -> bool {
        matches!(
            self,
            Verdict::Solved | Verdict::OtherMinimum { .. } | Verdict::Refused
        )
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Verdict::Solved => write!(f, "solved"),
            Verdict::OtherMinimum { evidence } => write!(f, "other local minimum ({evidence})"),
            Verdict::WrongObjective { objective, best } => {
                write!(f, "wrong objective {objective:.10} (best {best:.10})")
            }
            Verdict::Infeasible { violation } => write!(f, "infeasible ({violation:.1e})"),
            Verdict::NotConverged => write!(f, "not converged"),
            Verdict::FalseConvergence => write!(f, "claims convergence without a KKT point"),
            Verdict::Refused => write!(f, "correctly not converged (no KKT point)"),
        }
    }
}

/// A record with its verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judged {
    /// The record.
    pub record: Record,
    /// The verdict.
    pub verdict: Verdict,
    /// The best known objective of its problem.
    pub best: Option<f64>,
}

fn agrees(f: f64, best: f64) -> bool {
    (f - best).abs() <= TOL_OBJECTIVE * best.abs().max(1.0)
}

/// Judges every record of `problem` among `records` (records of other problems are
/// ignored), with the cross-starts `cross` as evidence for other local minima.
pub fn judge(problem: &SuiteProblem, records: &[Record], cross: &[CrossStart]) -> Vec<Judged> {
    let name = problem.name();
    let tol = problem.tol_violation();
    let mine: Vec<&Record> = records.iter().filter(|r| r.problem == name).collect();
    let feasible = |r: &Record| r.max_violation.is_some_and(|v| v <= tol);
    let published = problem.published();
    let best = match &published {
        Some(p) => Some(p.optimum),
        None => mine
            .iter()
            .filter(|r| r.converged && feasible(r))
            .filter_map(|r| r.objective)
            .reduce(f64::min),
    };
    mine.into_iter()
        .map(|r| {
            let verdict = if published.as_ref().is_some_and(|p| !p.has_kkt_point) {
                if r.converged {
                    Verdict::FalseConvergence
                } else {
                    Verdict::Refused
                }
            } else if !r.converged {
                Verdict::NotConverged
            } else if !feasible(r) {
                Verdict::Infeasible {
                    violation: r.max_violation.unwrap_or(f64::NAN),
                }
            } else {
                let f = r.objective.unwrap_or(f64::NAN);
                let best = best.expect("a converged feasible record or a published optimum");
                let published_other = published
                    .as_ref()
                    .and_then(|p| p.other_local_minima.iter().find(|&&m| agrees(f, m)));
                let verified = cross.iter().find(|c| {
                    c.problem == name
                        && c.from_solver == r.solver
                        && c.converged
                        && c.objective.is_some_and(|g| agrees(g, f))
                });
                if agrees(f, best) {
                    Verdict::Solved
                } else if let Some(m) = published_other {
                    Verdict::OtherMinimum {
                        evidence: format!("published local minimum {m}"),
                    }
                } else if let Some(c) = verified {
                    Verdict::OtherMinimum {
                        evidence: format!("{} started there stays", c.solver),
                    }
                } else {
                    Verdict::WrongObjective { objective: f, best }
                }
            };
            Judged {
                record: r.clone(),
                verdict,
                best,
            }
        })
        .collect()
}

/// The cost a profile compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    /// Median CPU time of the solving thread.
    CpuTime,
    /// Iterations.
    Iterations,
}

/// The problems a profile of `solvers` covers: those with a KKT point to which every one of
/// the solvers applies.
pub fn profiled(problems: &[SuiteProblem], solvers: &[SuiteSolver]) -> Vec<SuiteProblem> {
    problems
        .iter()
        .filter(|p| p.published().is_none_or(|x| x.has_kkt_point))
        .filter(|p| solvers.iter().all(|s| s.applies_to(p).is_ok()))
        .cloned()
        .collect()
}

/// The Dolan–Moré profiles of `solvers` over `problems` by `cost` (a failure, or a missing
/// record, is an infinite cost); `None` without problems.
pub fn profiles(
    problems: &[SuiteProblem],
    solvers: &[SuiteSolver],
    judged: &[Judged],
    cost: Cost,
) -> Option<Vec<Profile>> {
    let costs: Vec<Vec<Option<f64>>> = problems
        .iter()
        .map(|p| {
            solvers
                .iter()
                .map(|s| {
                    let j = judged
                        .iter()
                        .find(|j| j.record.problem == p.name() && j.record.solver == s.name())?;
                    if !j.verdict.success() {
                        return None;
                    }
                    match cost {
                        Cost::CpuTime => j.record.cpu_median_s(),
                        // Zero iterations (a start already optimal) is the smallest cost.
                        Cost::Iterations => j.record.iterations.map(|k| k.max(1) as f64),
                    }
                })
                .collect()
        })
        .collect();
    performance_profile::profiles(&costs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver_suite::record::{stride_version, Machine};
    use std::collections::BTreeMap;

    fn record(problem: &str, solver: &str, converged: bool, f: f64, viol: f64) -> Record {
        Record {
            problem: problem.into(),
            solver: solver.into(),
            status: "test".into(),
            converged,
            iterations: Some(10),
            objective: Some(f),
            max_violation: Some(viol),
            stationarity: None,
            size: None,
            wall_times_s: vec![1.0],
            cpu_times_s: vec![1.0],
            time_split_s: BTreeMap::new(),
            note: None,
            machine: Machine::here(),
            versions: stride_version(),
        }
    }

    #[test]
    fn wrong_answers_fail_and_cross_starts_verify_other_minima() {
        let p = SuiteProblem::Gcipm(crate::solver_suite::FiveLinkCase::Reference);
        let n = p.name();
        let records = vec![
            record(&n, "sqp", true, 1.0, 1e-10),
            record(&n, "ipm", true, 1.0 + 1e-7, 1e-10),
            record(&n, "ripopt", true, 2.0, 1e-10),
            record(&n, "ipopt", true, 0.5, 1e-3),
        ];
        let judged = judge(&p, &records, &[]);
        let v: Vec<&Verdict> = judged.iter().map(|j| &j.verdict).collect();
        assert_eq!(v[0], &Verdict::Solved);
        assert_eq!(v[1], &Verdict::Solved);
        assert!(matches!(v[2], Verdict::WrongObjective { .. }));
        // The infeasible lower point does not become the best known value.
        assert!(matches!(v[3], Verdict::Infeasible { .. }));
        assert_eq!(judged[0].best, Some(1.0));
        let cross = CrossStart {
            problem: n.clone(),
            from_solver: "ripopt".into(),
            solver: "sqp".into(),
            converged: true,
            objective: Some(2.0 + 1e-8),
            status: "Converged".into(),
        };
        let again = judge(&p, &records, &[cross]);
        assert!(matches!(again[2].verdict, Verdict::OtherMinimum { .. }));
    }

    #[test]
    fn published_optima_and_problems_without_a_kkt_point() {
        let hs15 = SuiteProblem::Hs("HS15");
        let other = hs15.published().unwrap().other_local_minima[0];
        let r = [
            record("hs/HS15", "sqp", true, 306.5, 0.0),
            record("hs/HS15", "ipm", true, other, 0.0),
        ];
        let j = judge(&hs15, &r, &[]);
        assert_eq!(j[0].verdict, Verdict::Solved);
        assert!(matches!(j[1].verdict, Verdict::OtherMinimum { .. }));
        let hs13 = SuiteProblem::Hs("HS13");
        let r = [
            record("hs/HS13", "sqp", false, 1.0, 0.0),
            record("hs/HS13", "ipopt", true, 0.9998, 1e-12),
        ];
        let j = judge(&hs13, &r, &[]);
        assert_eq!(j[0].verdict, Verdict::Refused);
        assert_eq!(j[1].verdict, Verdict::FalseConvergence);
        assert!(!profiled(&[hs13], &SuiteSolver::ALL).iter().any(|_| true));
    }

    #[test]
    fn failures_are_infinite_costs_in_the_profiles() {
        let p = SuiteProblem::Hs("HS71");
        let r = [
            record("hs/HS71", "sqp", true, 17.0140173, 0.0),
            record("hs/HS71", "ipm", true, 18.0, 0.0),
        ];
        let j = judge(&p, &r, &[]);
        let prof = profiles(
            &[p],
            &[SuiteSolver::Sqp, SuiteSolver::Ipm],
            &j,
            Cost::CpuTime,
        )
        .expect("profiles");
        assert_eq!(prof[0].solved, 1.0);
        assert_eq!(prof[1].solved, 0.0);
    }
}
