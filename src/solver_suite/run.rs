//! Solving one problem with one of the in-process solvers, `repeat` times, into a
//! [`Record`].
//!
//! Each repeat builds the problem afresh (no evaluation cache survives) and times only the
//! solver call: wall time, and the CPU time of the solving thread
//! (`/proc/thread-self/schedstat`, which other processes on the machine do not inflate).
//! Settings: the SQP runs with the settings of the problem's own command
//! ([`super::problems::Setup::sqp`]); the IPM with [`ipm::Settings::ipopt_peer`] (tol 1e-10,
//! constr_viol_tol 1e-9: the IPOPT peer's "tight" settings); ripopt with
//! `ripopt_nlp::RipoptOptions::ipopt_peer` (feature `ripopt`).
//! A failed solve, or one longer than the time limit, is not repeated: a failure's time enters
//! no comparison.

use super::problems::BuildError;
use super::record::{stride_version, CrossStart, Machine, Record};
use super::{SuiteProblem, SuiteSolver};
use std::collections::BTreeMap;
use std::time::Instant;
use stride_solvers::ipm;
use stride_solvers::nlp::{max_bound_violation, max_constraint_violation, Nlp};
use stride_solvers::sqp;

/// What one solve returned.
struct Solve {
    status: String,
    converged: bool,
    iterations: usize,
    objective: f64,
    stationarity: Option<f64>,
    x: Vec<f64>,
    split: BTreeMap<String, f64>,
}

/// Why a suite problem could not be solved in this process.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The problem could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The solver runs in another process (or needs a feature of the build).
    #[error("{solver} does not run in this process{hint}")]
    NotInProcess {
        /// Solver name.
        solver: &'static str,
        /// How to get it, if it can be built in (or empty).
        hint: &'static str,
    },
    /// The solver does not apply to the problem.
    #[error("{solver} on {problem}: {why}")]
    NotApplicable {
        /// Solver name.
        solver: &'static str,
        /// Problem name.
        problem: String,
        /// Why not.
        why: &'static str,
    },
    /// A start point of the wrong length.
    #[error("the start has {start} values, the problem {variables} variables")]
    StartLength {
        /// Values of the start.
        start: usize,
        /// Variables of the problem.
        variables: usize,
    },
}

/// Solves `problem` with the in-process `solver` `repeat` times (at least once); a solve
/// longer than `time_limit_s` ends the repeats. `Err` if the problem cannot be built or the
/// solver is not in this build.
pub fn solve(
    problem: &SuiteProblem,
    solver: SuiteSolver,
    repeat: usize,
    time_limit_s: f64,
) -> Result<(Record, Vec<f64>), RunError> {
    solve_from(problem, solver, None, repeat, time_limit_s, &|_| {})
}

/// [`solve`], calling `after_solve(k)` when the `k`-th timed solve (1-based) has finished
/// (a parent process extends its deadline by one time limit per finished solve).
pub fn solve_reporting(
    problem: &SuiteProblem,
    solver: SuiteSolver,
    repeat: usize,
    time_limit_s: f64,
    after_solve: &dyn Fn(usize),
) -> Result<(Record, Vec<f64>), RunError> {
    solve_from(problem, solver, None, repeat, time_limit_s, after_solve)
}

/// One untimed solve of `problem` by `solver` from `x0`, the end point of `from_solver`: the
/// [`CrossStart`] that tells a local minimum of the problem from a point the solver does not
/// accept.
pub fn cross_start(
    problem: &SuiteProblem,
    solver: SuiteSolver,
    from_solver: SuiteSolver,
    x0: &[f64],
) -> Result<CrossStart, RunError> {
    let (r, _) = solve_from(problem, solver, Some(x0), 1, f64::INFINITY, &|_| {})?;
    Ok(CrossStart::of(r, from_solver))
}

/// [`solve`] from `x0` instead of the problem's own start where given.
fn solve_from(
    problem: &SuiteProblem,
    solver: SuiteSolver,
    x0: Option<&[f64]>,
    repeat: usize,
    time_limit_s: f64,
    after_solve: &dyn Fn(usize),
) -> Result<(Record, Vec<f64>), RunError> {
    if !solver.in_process() {
        return Err(RunError::NotInProcess {
            solver: solver.name(),
            hint: if solver == SuiteSolver::Ripopt {
                " (build stride with `--features ripopt`)"
            } else {
                ""
            },
        });
    }
    solver
        .applies_to(problem)
        .map_err(|why| RunError::NotApplicable {
            solver: solver.name(),
            problem: problem.to_string(),
            why,
        })?;
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    let mut note = None;
    let mut last = None;
    for k in 0..repeat.max(1) {
        let (solved, size, violation) = problem.with(|setup| {
            let start = x0.unwrap_or(setup.x0);
            if start.len() != setup.nlp.n() {
                return Err(RunError::StartLength {
                    start: start.len(),
                    variables: setup.nlp.n(),
                });
            }
            let cpu0 = thread_cpu_s();
            let clock = Instant::now();
            let s = match solver {
                SuiteSolver::Sqp => with_sqp(setup.nlp, start, &setup.sqp),
                SuiteSolver::Ipm => with_ipm(setup.nlp, start),
                _ => with_ripopt(setup.nlp, start),
            };
            wall.push(clock.elapsed().as_secs_f64());
            if let (Some(c0), Some(c1)) = (cpu0, thread_cpu_s()) {
                cpu.push(c1 - c0);
            }
            let violation =
                max_constraint_violation(setup.nlp, &s.x).max(max_bound_violation(setup.nlp, &s.x));
            Ok((
                s,
                (setup.nlp.n(), setup.nlp.constraint_bounds().0.len()),
                violation,
            ))
        })??;
        after_solve(k + 1);
        let t = *wall.last().expect("one solve timed");
        let stop = if !solved.converged {
            Some(format!("not repeated: solve {} did not converge", k + 1))
        } else if t > time_limit_s {
            Some(format!(
                "not repeated: solve {} took {t:.1} s, over the time limit of {time_limit_s} s",
                k + 1
            ))
        } else {
            None
        };
        last = Some((solved, size, violation));
        if stop.is_some() && k + 1 < repeat {
            note = stop;
            break;
        }
    }
    let (s, size, violation) = last.expect("at least one solve");
    let over = wall.last().is_some_and(|&t| t > time_limit_s);
    let record = Record {
        problem: problem.name(),
        solver: solver.name().into(),
        status: if over {
            format!("{} (over the time limit of {time_limit_s} s)", s.status)
        } else {
            s.status
        },
        converged: s.converged && !over,
        iterations: Some(s.iterations),
        objective: Some(s.objective).filter(|v| v.is_finite()),
        max_violation: Some(violation).filter(|v| v.is_finite()),
        stationarity: s.stationarity.filter(|v| v.is_finite()),
        size: Some(size),
        wall_times_s: wall,
        cpu_times_s: cpu,
        time_split_s: s.split,
        note,
        machine: Machine::here(),
        versions: stride_version(),
    };
    Ok((record, s.x))
}

/// CPU time of this thread so far (`/proc/thread-self/schedstat`, ns), if readable \[s\].
/// The kernel brings the count up to date at scheduling events, so the thread yields first.
fn thread_cpu_s() -> Option<f64> {
    std::thread::yield_now();
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn with_sqp(nlp: &dyn Nlp, x0: &[f64], settings: &sqp::Settings) -> Solve {
    let sol = sqp::solve(nlp, x0, settings);
    Solve {
        status: sol.status.to_string(),
        converged: sol.status == sqp::Status::Converged,
        iterations: sol.iterations,
        objective: sol.objective,
        stationarity: Some(sol.stationarity),
        split: BTreeMap::from([
            ("evaluation".into(), sol.eval_time_s),
            ("qp".into(), sol.qp_time_s),
            ("factorisation".into(), sol.factor_time_s),
        ]),
        x: sol.x,
    }
}

fn with_ipm(nlp: &dyn Nlp, x0: &[f64]) -> Solve {
    let sol = ipm::solve(nlp, x0, &ipm::Settings::ipopt_peer());
    Solve {
        status: sol.status.to_string(),
        // The acceptable level counts, as IPOPT's `Solved_To_Acceptable_Level` does in the
        // peer's records (both are claims the verdict checks).
        converged: matches!(sol.status, ipm::Status::Converged | ipm::Status::Acceptable),
        iterations: sol.iterations,
        objective: sol.objective,
        stationarity: Some(sol.stationarity),
        split: BTreeMap::from([
            ("evaluation".into(), sol.eval_time_s),
            ("factorisation".into(), sol.factor_time_s),
        ]),
        x: sol.x,
    }
}

#[cfg(feature = "ripopt")]
fn with_ripopt(nlp: &dyn Nlp, x0: &[f64]) -> Solve {
    use stride_solvers::ripopt_nlp::{self, RipoptOptions};
    let out = ripopt_nlp::solve(nlp, x0, &RipoptOptions::ipopt_peer());
    Solve {
        status: out.status,
        converged: out.converged,
        iterations: out.iterations,
        objective: out.objective,
        stationarity: Some(out.diagnostics.final_dual_inf),
        split: BTreeMap::from([("evaluation".into(), out.eval.total_s())]),
        x: out.x,
    }
}

#[cfg(not(feature = "ripopt"))]
fn with_ripopt(_: &dyn Nlp, _: &[f64]) -> Solve {
    unreachable!("refused by SuiteSolver::in_process without the ripopt feature")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// HS71 by both in-process solvers: a record at the published optimum, every repeat
    /// timed, the violation recomputed from the NLP.
    #[test]
    fn hs71_records_reach_the_published_optimum() {
        let p = SuiteProblem::Hs("HS71");
        for solver in [SuiteSolver::Sqp, SuiteSolver::Ipm] {
            let (r, x) = solve(&p, solver, 3, 60.0).expect("solves");
            assert!(r.converged, "{}: {}", solver.name(), r.status);
            assert_eq!(r.wall_times_s.len(), 3);
            assert_eq!(x.len(), 4);
            let f = r.objective.expect("finite");
            assert!((f - 17.0140173).abs() < 1e-6, "{}: {f}", solver.name());
            assert!(r.max_violation.expect("finite") < 1e-8);
        }
    }

    /// A failed first solve (HS13 has no KKT point) is not repeated, and the record says so.
    #[test]
    fn a_failed_solve_is_not_repeated() {
        let (r, _) = solve(&SuiteProblem::Hs("HS13"), SuiteSolver::Sqp, 3, 60.0).expect("runs");
        assert!(!r.converged);
        assert_eq!(r.wall_times_s.len(), 1);
        assert!(
            r.note.as_deref().unwrap_or("").contains("not repeated"),
            "{r:?}"
        );
    }

    /// The IPM started at the SQP's HS71 optimum stays there.
    #[test]
    fn a_cross_start_at_an_optimum_stays() {
        let p = SuiteProblem::Hs("HS71");
        let (_, x) = solve(&p, SuiteSolver::Sqp, 1, 60.0).expect("solves");
        let c = cross_start(&p, SuiteSolver::Ipm, SuiteSolver::Sqp, &x).expect("solves");
        assert!(c.converged, "{c:?}");
        assert!((c.objective.unwrap() - 17.0140173).abs() < 1e-6);
        assert!(matches!(
            cross_start(&p, SuiteSolver::Ipm, SuiteSolver::Sqp, &x[..3]),
            Err(RunError::StartLength { start: 3, .. })
        ));
    }

    #[test]
    fn the_ipm_refuses_a_problem_without_an_exact_hessian() {
        let e = solve(&SuiteProblem::Design, SuiteSolver::Ipm, 1, 60.0).unwrap_err();
        assert!(
            matches!(e, RunError::NotApplicable { solver: "ipm", .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("exact Hessian"), "{e}");
    }
}
