//! One branch of a sweep: natural-parameter continuation along the continuation axis, up from
//! the start point and then down, and the settling of the points where it failed.

use super::classify::{classify, flip_signalled, period_two, postures_at};
use super::continuation::{continue_to, newton_at, secant_between, Anchor, PointError, Solved};
use super::grid::Grid;
use super::point::{failed_point, record, PointResult};
use super::spec::{get_parameter, problem_at};
use crate::hybrid::Failure;
use crate::studies::family::{settle, Family, Settlement, Verdict};
use crate::studies::spec::FlatFootSpec;
use std::cell::RefCell;
use std::collections::BTreeMap;

/// Runs one branch; `emit` receives each finished point (in the order they finish).
///
/// Points where natural-parameter continuation fails are held until the branch has been swept
/// both ways and then settled from their converged neighbours by arclength continuation
/// ([`crate::studies::family::settle`]).
pub fn run_branch(
    base: &FlatFootSpec,
    grid: &Grid,
    branch: usize,
    fixed: &[f64],
    done: &dyn Fn(usize) -> Option<PointResult>,
    emit: &(dyn Fn(PointResult) + Sync),
) {
    let converged: RefCell<BTreeMap<usize, [f64; 3]>> = RefCell::default();
    let held: RefCell<Vec<PointResult>> = RefCell::default();
    let resumed = |i: usize| done(i).is_some();
    let emit_in_branch = |r: PointResult| {
        if r.converged && r.period == 1 {
            converged.borrow_mut().insert(r.index, r.fixed_point);
        }
        if r.converged || resumed(r.index) {
            emit(r);
        } else {
            held.borrow_mut().push(r);
        }
    };
    let sweep = Branch {
        base,
        grid,
        fixed,
        branch,
        done,
        emit: &emit_in_branch,
    };
    sweep.run();
    for r in settle_failures(
        base,
        grid,
        branch,
        fixed,
        &converged.into_inner(),
        held.into_inner(),
    ) {
        emit(r);
    }
}

/// Settles the failed points `held` of a branch: for each, the families through the nearest
/// converged period-one neighbours below and above (`converged`: index → fixed point) are traced
/// by arclength continuation towards it (one trace per neighbour and side, shared by the failed
/// points behind it). A family that passes the point gives its cycle (corrected by Newton
/// there); otherwise the point keeps its failure, prefixed by what each trace found (a fold, a
/// flip, the family's end).
fn settle_failures(
    base: &FlatFootSpec,
    grid: &Grid,
    branch: usize,
    fixed: &[f64],
    converged: &BTreeMap<usize, [f64; 3]>,
    held: Vec<PointResult>,
) -> Vec<PointResult> {
    let (mut verdicts, mut unsettled) = trace_families(base, grid, fixed, converged, &held);
    held.into_iter()
        .map(|r| {
            let notes = unsettled.remove(&r.index).unwrap_or_default();
            let found = verdicts.remove(&r.index).unwrap_or_default();
            settle_point(base, grid, branch, fixed, r, notes, found)
        })
        .collect()
}

/// What the traces towards the failed points `held` found, per point: the verdict of each
/// family traced towards it, and the traces that could not be set up.
fn trace_families(
    base: &FlatFootSpec,
    grid: &Grid,
    fixed: &[f64],
    converged: &BTreeMap<usize, [f64; 3]>,
    held: &[PointResult],
) -> (BTreeMap<usize, Vec<Verdict>>, BTreeMap<usize, Vec<String>>) {
    let names = &grid.names;
    let cname = grid.continuation_name();
    let cvals = grid.continuation_values();
    // Neighbour (index, side) → the failed points it answers for.
    let mut groups: BTreeMap<(usize, bool), Vec<usize>> = BTreeMap::new();
    for r in held {
        let i = r.index;
        if let Some((&j, _)) = converged.range(..i).next_back() {
            groups.entry((j, true)).or_default().push(i);
        }
        if let Some((&j, _)) = converged.range(i + 1..).next() {
            groups.entry((j, false)).or_default().push(i);
        }
    }
    let mut verdicts: BTreeMap<usize, Vec<Verdict>> = BTreeMap::new();
    // Traces that could not be set up, recorded in the status of the points they answer for.
    let mut unsettled: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for ((j, _), targets) in &groups {
        let mut note = |e: String| {
            let short = cname.rsplit('.').next().unwrap_or(cname);
            for &i in targets {
                unsettled.entry(i).or_default().push(format!(
                    "the family through {short} = {} could not be traced ({e})",
                    cvals[*j]
                ));
            }
        };
        let p = match problem_at(base, names, &grid.branch_point(fixed, *j)) {
            Ok(p) => p,
            Err(e) => {
                note(e.to_string());
                continue;
            }
        };
        let family = match Family::new(&p, cname) {
            Ok(f) => f,
            Err(e) => {
                note(e.to_string());
                continue;
            }
        };
        let lambdas: Vec<f64> = targets.iter().map(|&i| cvals[i]).collect();
        let (found, _) = settle(&family, converged[j], cvals[*j], &lambdas);
        for (&i, v) in targets.iter().zip(found) {
            verdicts.entry(i).or_default().push(v);
        }
    }
    (verdicts, unsettled)
}

/// The failed point `r` settled by the `verdicts` of the families traced towards it: the first
/// family that passes it and on which Newton converges there gives its cycle; otherwise `r`
/// keeps its failure, prefixed by `notes` and what each trace found.
fn settle_point(
    base: &FlatFootSpec,
    grid: &Grid,
    branch: usize,
    fixed: &[f64],
    mut r: PointResult,
    mut notes: Vec<String>,
    verdicts: Vec<Verdict>,
) -> PointResult {
    let names = &grid.names;
    let cname = grid.continuation_name();
    for (s, u) in verdicts {
        if let (Settlement::Found { .. }, Some(u)) = (&s, u) {
            let target = grid.branch_point(fixed, r.index);
            let named = grid.named(&target);
            let solved = problem_at(base, names, &target)
                .map_err(PointError::from)
                .and_then(|p| newton_at(&p, u).map(|sol| (p, sol)));
            match solved {
                Ok((p, sol)) => {
                    let mut found = record(&p, branch, r.index, named, &sol, 1, sol.iterations);
                    found.status = format!("converged ({})", s.describe(cname));
                    found.settled = vec![s];
                    return found;
                }
                Err(e) => notes.push(format!(
                    "{}, but Newton there fails: {e}",
                    s.describe(cname)
                )),
            }
        } else {
            notes.push(s.describe(cname));
        }
        r.settled.push(s);
    }
    if !notes.is_empty() {
        r.status = format!("{}; natural continuation: {}", notes.join("; "), r.status);
    }
    r
}

/// One branch under natural-parameter continuation: what its points are computed from and where
/// they go.
struct Branch<'a> {
    base: &'a FlatFootSpec,
    grid: &'a Grid,
    /// Values of the other axes.
    fixed: &'a [f64],
    branch: usize,
    /// The stored result of a point of an interrupted run, if any.
    done: &'a dyn Fn(usize) -> Option<PointResult>,
    emit: &'a dyn Fn(PointResult),
}

/// Why the base problem gives no seed for a branch.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
enum SeedError {
    /// Newton found no cycle of the base problem.
    #[error(transparent)]
    Newton(#[from] PointError),
    /// The step from the base problem's fixed point could not be simulated.
    #[error("the step from the fixed point fails: {0}")]
    Step(Failure),
}

/// Where continuation goes on from after a point: its converged anchor (`Ok`), or the last
/// converged one before it (`Err`).
type Step = Result<Anchor, Box<Anchor>>;

impl Branch<'_> {
    /// Natural-parameter continuation of the branch, up from the start point and then down.
    fn run(&self) {
        let seed = match self.seed() {
            Ok(a) => a,
            Err(e) => return self.fail_all(&e),
        };
        // Up from the start (including it), then down.
        let start = self.start();
        let count = self.grid.continuation_values().len();
        let mut anchor = seed.clone();
        let mut start_anchor = None;
        for i in start..count {
            match self.solve_point(&anchor, i) {
                Ok(a) => {
                    if i == start {
                        start_anchor = Some(a.clone());
                    }
                    anchor = a;
                }
                Err(last) => anchor = *last,
            }
        }
        let mut anchor = start_anchor.unwrap_or(seed);
        for i in (0..start).rev() {
            match self.solve_point(&anchor, i) {
                Ok(a) => anchor = a,
                Err(last) => anchor = *last,
            }
        }
    }

    /// The grid index nearest the base problem's own value of the continuation parameter.
    fn start(&self) -> usize {
        let cvals = self.grid.continuation_values();
        let base_c = get_parameter(self.base, self.grid.continuation_name()).unwrap_or(cvals[0]);
        (0..cvals.len())
            .min_by(|&a, &b| {
                (cvals[a] - base_c)
                    .abs()
                    .total_cmp(&(cvals[b] - base_c).abs())
            })
            .unwrap_or(0)
    }

    /// The base problem's guess of the fixed point.
    fn base_guess(&self) -> [f64; 3] {
        let g = &self.base.guess;
        [g.theta1, g.theta2, g.dtheta1]
    }

    /// The seed: the base problem's own limit cycle, from which a homotopy reaches the
    /// branch's start point.
    fn seed(&self) -> Result<Anchor, SeedError> {
        let base = self.base;
        let base_params: Vec<f64> = self
            .grid
            .names
            .iter()
            .map(|n| get_parameter(base, n).expect("validated"))
            .collect();
        let sol = newton_at(base, self.base_guess())?;
        let postures = postures_at(base, &sol.u).map_err(SeedError::Step)?;
        Ok(Anchor {
            params: base_params,
            u: sol.u,
            secant: None,
            rho: sol.rho,
            multipliers: sol.multipliers,
            postures,
        })
    }

    /// Every point failed, because the base problem has no limit cycle (`e`).
    fn fail_all(&self, e: &SeedError) {
        for i in 0..self.grid.continuation_values().len() {
            let v = self.grid.branch_point(self.fixed, i);
            (self.emit)(failed_point(
                self.branch,
                i,
                self.grid.named(&v),
                format!("no limit cycle at the problem's base parameters: {e}"),
                &Anchor {
                    params: v.clone(),
                    u: self.base_guess(),
                    secant: None,
                    rho: f64::NAN,
                    multipliers: Vec::new(),
                    postures: Vec::new(),
                },
            ));
        }
    }

    /// Point `i` continued from `from`: emitted, and where continuation goes on from.
    fn solve_point(&self, from: &Anchor, i: usize) -> Step {
        let target = self.grid.branch_point(self.fixed, i);
        if let Some(prev) = (self.done)(i) {
            return self.resumed(from, target, prev);
        }
        let p = match problem_at(self.base, &self.grid.names, &target) {
            Ok(p) => p,
            Err(e) => {
                let named = self.grid.named(&target);
                (self.emit)(failed_point(self.branch, i, named, e.to_string(), from));
                return Err(Box::new(from.clone()));
            }
        };
        let min_fraction = self.grid.min_step_fraction;
        match continue_to(self.base, &self.grid.names, from, &target, min_fraction) {
            Ok((a, it)) => {
                let sol = Solved {
                    u: a.u,
                    rho: a.rho,
                    multipliers: a.multipliers.clone(),
                    iterations: it,
                };
                let r = record(&p, self.branch, i, self.grid.named(&target), &sol, 1, it);
                let postures = r.postures.clone();
                (self.emit)(r);
                Ok(Anchor { postures, ..a })
            }
            Err(failure) => {
                let (last, msg) = *failure;
                Err(self.no_cycle(&p, i, &target, last, &msg.to_string()))
            }
        }
    }

    /// A point of an interrupted run, `prev`, at `target`: emitted again, and (converged) the
    /// anchor it gives.
    fn resumed(&self, from: &Anchor, target: Vec<f64>, prev: PointResult) -> Step {
        (self.emit)(prev.clone());
        if prev.converged && prev.period == 1 {
            Ok(Anchor {
                secant: secant_between(&from.params, &from.u, &target, &prev.fixed_point),
                params: target,
                u: prev.fixed_point,
                rho: prev.spectral_radius,
                multipliers: prev.floquet_multipliers.clone(),
                postures: prev.postures.clone(),
            })
        } else {
            Err(Box::new(from.clone()))
        }
    }

    /// No period-one cycle at point `i` (problem `p` at `target`; Newton's message `msg`) from
    /// `last`, the last converged point: a period-two cycle if a flip is signalled and one is
    /// found, else the failure, named from `last`. Continuation goes on from `last`.
    fn no_cycle(
        &self,
        p: &FlatFootSpec,
        i: usize,
        target: &[f64],
        last: Anchor,
        msg: &str,
    ) -> Box<Anchor> {
        let named = self.grid.named(target);
        if flip_signalled(&last.multipliers) {
            // Period two: a multiplier approached −1 along the branch.
            if let Some(sol) = period_two(p, last.u) {
                let it = sol.iterations;
                (self.emit)(record(p, self.branch, i, named, &sol, 2, it));
                return Box::new(last);
            }
        }
        let target_postures = postures_at(p, &last.u);
        (self.emit)(failed_point(
            self.branch,
            i,
            named,
            classify(&last, &target_postures, msg),
            &last,
        ));
        Box::new(last)
    }
}
