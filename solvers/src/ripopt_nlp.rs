//! Any [`Nlp`] solved by [ripopt](https://crates.io/crates/ripopt) (EPL-2.0), a pure-Rust
//! primal–dual interior-point method after IPOPT's algorithm (filter line search, inertia
//! correction, sparse multifrontal LDLᵀ). Behind the `ripopt` feature; the default build does
//! not compile it.
//!
//! This module exists to *measure* an interior-point method on our NLPs beside the SQP of
//! [`crate::sqp`]; it adds no algorithm of its own. Pure numerics: no physical units.
//!
//! # What is mapped how
//!
//! | [`Nlp`]                                     | ripopt [`NlpProblem`]                        |
//! |---------------------------------------------|----------------------------------------------|
//! | `bounds`, `constraint_bounds`               | same, with `±∞` where ours are infinite      |
//! | `objective`, `gradient`, `constraints`      | same; `false` when a value is not finite     |
//! | `jacobian_structure` (duplicates summed)    | triplets with duplicates merged              |
//! | `hessian_structure` (lower; `r < c` mirrored)| lower triangle `(max(r,c), min(r,c))`, merged |
//! | `hessian_values(σ, w)` = `σ∇²f + Σ wᵢ∇²cᵢ`  | `hessian_values(σ, λ)` with `w = λ` (no flip) |
//! | `has_exact_hessian() == false`              | ripopt's L-BFGS (`hessian_approximation_lbfgs`)|
//! | start point `x0`                            | `initial_point`                              |
//!
//! * **Infinite bounds.** Our convention: `±INFINITY`, and any bound of magnitude
//!   `≥` [`INFINITE_BOUND`] (1e20) counts as infinite. ripopt takes `±INFINITY` and treats
//!   `g_l ≤ nlp_lower_bound_inf` / `g_u ≥ nlp_upper_bound_inf` (default ∓1e19) as infinite.
//!   The adapter hands ripopt `-INFINITY` for every lower bound `≤ −1e20` and `+INFINITY` for
//!   every upper bound `≥ 1e20`, and sets ripopt's two thresholds to ∓1e20, so a bound in
//!   `(1e19, 1e20)` is finite for both (as it is for our SQP).
//! * **Multiplier signs.** ripopt (like IPOPT) uses `L = σ f + λᵀg` with bound multipliers
//!   `z_L, z_U ≥ 0`, so at a KKT point `∇f + Jᵀλ − z_L + z_U = 0`, `λᵢ ≤ 0` on an active lower
//!   side and `λᵢ ≥ 0` on an active upper side. Ours ([`crate::nlp`]) is
//!   `L = f − λᵀc − zᵀx`, `∇f − Jᵀλ − z = 0`. Hence the reported
//!   [`RipoptOutcome::lambda`] is `−λ_ripopt` and [`RipoptOutcome::z`] is `z_L − z_U`.
//!   The Hessian callback needs no flip: ripopt asks for `σ∇²f + Σ λᵢ∇²gᵢ` and our
//!   [`Nlp::hessian_values`] returns `σ∇²f + Σ wᵢ∇²cᵢ` for whatever weights it is given.
//! * **Hessian triangle.** ripopt documents "lower triangle only" and some of its internal
//!   passes (linearity detection, restoration, Hessian–vector products) read the triplets as
//!   such; its KKT assembly happens to mirror and sum. Ours allows an entry with `row < column`
//!   (read as its mirror) and duplicates (summed). The adapter therefore normalises every
//!   triplet to `(max, min)` and merges duplicates, so ripopt always sees a strictly lower,
//!   duplicate-free pattern. Value callbacks go through a scratch buffer only when the
//!   pattern had to be merged.
//! * **`new_x`.** Ignored: our [`Nlp`] has no such flag, problems that cache (e.g. the gait
//!   NLP) compare `x` themselves.
//! * **Evaluation failures.** Ours write NaN; the adapter returns `false` when any value is
//!   not finite (ripopt then shortens the line-search step, or stops with `EvaluationError`
//!   at an iterate).
//!
//! # Timing
//!
//! ripopt reports one wall time (`SolverDiagnostics::wall_time_secs`, plus preprocessing
//! timers that stay zero with the default options) and callback counts; it has no split
//! between linear algebra and the rest. [`RipoptOutcome::eval`] adds the time spent inside
//! the adapter's callbacks (our function and derivative evaluations, measured here), so
//! `wall_time_s − eval.total_s()` is ripopt's own work (KKT assembly, factorisation, line
//! search, bookkeeping).

use crate::nlp::{max_bound_violation, max_constraint_violation, read_bounds, Nlp, INFINITE_BOUND};
use ripopt::{NlpProblem, SolveStatus, SolverOptions};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::time::Instant;

pub use ripopt;

/// Options of [`solve`]: the settings usually changed by name, over a full ripopt
/// [`SolverOptions`] for everything else. The named fields override the same fields of
/// [`base`](RipoptOptions::base).
#[derive(Clone, Debug)]
pub struct RipoptOptions {
    /// Overall optimality tolerance (ripopt/IPOPT `tol`, on the scaled, `s_d`-normalised KKT
    /// error).
    pub tol: f64,
    /// Absolute constraint-violation tolerance (`constr_viol_tol`, unscaled max-norm).
    pub constr_viol_tol: f64,
    /// Outward relaxation of finite bounds (`bound_relax_factor`; IPOPT default 1e-8, 0 turns
    /// it off).
    pub bound_relax_factor: f64,
    /// Iteration limit (`max_iter`).
    pub max_iter: usize,
    /// Exact Hessian (`true`) or ripopt's L-BFGS (`false`). Forced to `false` when the problem
    /// has no exact Hessian.
    pub exact_hessian: bool,
    /// ripopt's verbosity, 0 (silent) … 5 (ripopt's default, an IPOPT-style iteration log on
    /// stderr).
    pub print_level: u8,
    /// Every other ripopt option.
    pub base: SolverOptions,
}

impl Default for RipoptOptions {
    /// ripopt's defaults (which follow IPOPT 3.14's: `tol` 1e-8, `constr_viol_tol` 1e-4,
    /// `bound_relax_factor` 1e-8, 3000 iterations), exact Hessian, silent.
    fn default() -> Self {
        let base = SolverOptions::default();
        Self {
            tol: base.tol,
            constr_viol_tol: base.constr_viol_tol,
            bound_relax_factor: base.bound_relax_factor,
            max_iter: base.max_iter,
            exact_hessian: !base.hessian_approximation_lbfgs,
            print_level: 0,
            base,
        }
    }
}

impl RipoptOptions {
    /// The settings of our IPOPT peer (`benches/peers/five_link_ipopt`, "tight" mode):
    /// `tol` 1e-10, `constr_viol_tol` 1e-9, `bound_relax_factor` 0, exact Hessian,
    /// `max_iter` 3000. IPOPT's `linear_solver = mumps` has no counterpart here (ripopt uses
    /// its own multifrontal LDLᵀ); everything else is ripopt's default.
    pub fn ipopt_peer() -> Self {
        Self {
            tol: 1e-10,
            constr_viol_tol: 1e-9,
            bound_relax_factor: 0.0,
            max_iter: 3000,
            exact_hessian: true,
            ..Self::default()
        }
    }

    /// The full ripopt options these settings stand for (for a problem with or without an
    /// exact Hessian).
    pub fn solver_options(&self, problem_has_exact_hessian: bool) -> SolverOptions {
        SolverOptions {
            tol: self.tol,
            constr_viol_tol: self.constr_viol_tol,
            bound_relax_factor: self.bound_relax_factor,
            max_iter: self.max_iter,
            hessian_approximation_lbfgs: !(self.exact_hessian && problem_has_exact_hessian),
            print_level: self.print_level,
            nlp_lower_bound_inf: -INFINITE_BOUND,
            nlp_upper_bound_inf: INFINITE_BOUND,
            ..self.base.clone()
        }
    }
}

/// Time spent in, and number of, the adapter's callbacks (our evaluations) \[s\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EvalTimes {
    /// Objective evaluations: time, calls.
    pub objective: (f64, usize),
    /// Gradient evaluations.
    pub gradient: (f64, usize),
    /// Constraint evaluations.
    pub constraints: (f64, usize),
    /// Jacobian value evaluations.
    pub jacobian: (f64, usize),
    /// Hessian value evaluations.
    pub hessian: (f64, usize),
}

impl EvalTimes {
    /// Total time in callbacks \[s\].
    pub fn total_s(&self) -> f64 {
        self.objective.0 + self.gradient.0 + self.constraints.0 + self.jacobian.0 + self.hessian.0
    }
}

/// Result of [`solve`]. Multipliers follow the sign convention of [`crate::nlp`].
#[derive(Clone, Debug)]
pub struct RipoptOutcome {
    /// ripopt's status as text (`"Optimal"`, `"Acceptable"`, `"MaxIterations"`, …).
    pub status: String,
    /// ripopt's status.
    pub ripopt_status: SolveStatus,
    /// Whether ripopt reports `Optimal` (its own tolerances met; `Acceptable` does not count).
    pub converged: bool,
    /// Last iterate.
    pub x: Vec<f64>,
    /// Row multipliers in our convention (`−λ_ripopt`), when ripopt returned them.
    pub lambda: Option<Vec<f64>>,
    /// Bound multipliers in our convention (`z_L − z_U`), when ripopt returned them.
    pub z: Option<Vec<f64>>,
    /// `f(x)` as ripopt reports it.
    pub objective: f64,
    /// Interior-point iterations (ripopt's count, including a fallback's).
    pub iterations: usize,
    /// Wall time of the ripopt call, measured around it \[s\].
    pub wall_time_s: f64,
    /// ripopt's own wall time (`diagnostics.wall_time_secs`) \[s\].
    pub ripopt_wall_time_s: f64,
    /// Time in our callbacks.
    pub eval: EvalTimes,
    /// Max-norm row violation `max_i max(lo_i − c_i, c_i − hi_i, 0)` at `x`, computed here
    /// from [`Nlp::constraints`] and [`Nlp::constraint_bounds`] (`∞` if a row is NaN).
    pub max_constraint_violation: f64,
    /// Max-norm variable-bound violation at `x`.
    pub max_bound_violation: f64,
    /// ripopt's diagnostics (final μ, primal/dual infeasibility, restoration count, callback
    /// counts, …).
    pub diagnostics: ripopt::SolverDiagnostics,
}

/// Solves `nlp` from `x0` with ripopt. Never panics on solver failure: the status says what
/// happened and `x` is ripopt's last iterate.
///
/// # Panics
/// If `x0.len() != nlp.n()`, the bounds have the wrong lengths, or a derivative pattern
/// indexes outside `m × n` / `n × n`.
pub fn solve<P: Nlp + ?Sized>(nlp: &P, x0: &[f64], options: &RipoptOptions) -> RipoptOutcome {
    let adapter = Adapter::new(nlp, x0);
    let opts = options.solver_options(nlp.has_exact_hessian());
    let start = Instant::now();
    let result = ripopt::solve(&adapter, &opts);
    let wall_time_s = start.elapsed().as_secs_f64();
    let n = adapter.n;
    let m = adapter.m;
    let lambda = (result.constraint_multipliers.len() == m)
        .then(|| result.constraint_multipliers.iter().map(|l| -l).collect());
    let z = (result.bound_multipliers_lower.len() == n
        && result.bound_multipliers_upper.len() == n)
        .then(|| {
            result
                .bound_multipliers_lower
                .iter()
                .zip(&result.bound_multipliers_upper)
                .map(|(zl, zu)| zl - zu)
                .collect()
        });
    let x = result.x;
    let (max_constraint_violation, max_bound_violation) = if x.len() == n {
        (
            max_constraint_violation(nlp, &x),
            max_bound_violation(nlp, &x),
        )
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    RipoptOutcome {
        status: format!("{:?}", result.status),
        ripopt_status: result.status,
        converged: result.status == SolveStatus::Optimal,
        x,
        lambda,
        z,
        objective: result.objective,
        iterations: result.iterations,
        wall_time_s,
        ripopt_wall_time_s: result.diagnostics.wall_time_secs,
        eval: adapter.times.get(),
        max_constraint_violation,
        max_bound_violation,
        diagnostics: result.diagnostics,
    }
}

/// A sparse pattern as ripopt gets it, and how our triplets fold into it.
struct Pattern {
    rows: Vec<usize>,
    cols: Vec<usize>,
    /// Our triplet `k` adds into ripopt's entry `fold[k]`; `None` when the two patterns are
    /// the same (no merge, values written directly).
    fold: Option<Vec<usize>>,
    /// Number of our triplets.
    len: usize,
}

impl Pattern {
    /// `lower`: mirror every entry into the lower triangle first.
    fn new(triplets: &[(usize, usize)], lower: bool) -> Self {
        let mut slot_of: HashMap<(usize, usize), usize> = HashMap::with_capacity(triplets.len());
        let mut rows = Vec::with_capacity(triplets.len());
        let mut cols = Vec::with_capacity(triplets.len());
        let mut fold = Vec::with_capacity(triplets.len());
        let mut changed = false;
        for &(r, c) in triplets {
            let key = if lower && r < c {
                changed = true;
                (c, r)
            } else {
                (r, c)
            };
            let next = rows.len();
            let slot = *slot_of.entry(key).or_insert_with(|| {
                rows.push(key.0);
                cols.push(key.1);
                next
            });
            changed |= slot != next;
            fold.push(slot);
        }
        let identity = !changed && rows.len() == triplets.len();
        Self {
            rows,
            cols,
            fold: (!identity).then_some(fold),
            len: triplets.len(),
        }
    }

    /// Calls `fill` on a buffer in our triplet order and writes ripopt's `vals`; returns
    /// whether every value is finite.
    fn fill(
        &self,
        scratch: &RefCell<Vec<f64>>,
        vals: &mut [f64],
        fill: impl FnOnce(&mut [f64]),
    ) -> bool {
        match &self.fold {
            None => {
                fill(vals);
            }
            Some(fold) => {
                let mut buf = scratch.borrow_mut();
                buf.clear();
                buf.resize(self.len, 0.0);
                fill(&mut buf);
                vals.fill(0.0);
                for (&slot, &v) in fold.iter().zip(buf.iter()) {
                    vals[slot] += v;
                }
            }
        }
        vals.iter().all(|v| v.is_finite())
    }
}

/// [`Nlp`] seen as a ripopt [`NlpProblem`].
struct Adapter<'a, P: Nlp + ?Sized> {
    nlp: &'a P,
    n: usize,
    m: usize,
    x0: Vec<f64>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
    jac: Pattern,
    hess: Pattern,
    scratch: RefCell<Vec<f64>>,
    times: Cell<EvalTimes>,
}

impl<'a, P: Nlp + ?Sized> Adapter<'a, P> {
    fn new(nlp: &'a P, x0: &[f64]) -> Self {
        let n = nlp.n();
        assert_eq!(x0.len(), n, "x0 has length {} but n = {n}", x0.len());
        let (xl, xu, gl, gu) = read_bounds(nlp).unwrap_or_else(|e| panic!("{e}"));
        let m = gl.len();
        let jac_triplets = nlp.jacobian_structure();
        assert!(
            jac_triplets.iter().all(|&(r, c)| r < m && c < n),
            "Jacobian pattern outside {m} x {n}"
        );
        let hess_triplets = if nlp.has_exact_hessian() {
            nlp.hessian_structure()
        } else {
            Vec::new()
        };
        assert!(
            hess_triplets.iter().all(|&(r, c)| r < n && c < n),
            "Hessian pattern outside {n} x {n}"
        );
        Self {
            nlp,
            n,
            m,
            x0: x0.to_vec(),
            xl,
            xu,
            gl,
            gu,
            jac: Pattern::new(&jac_triplets, false),
            hess: Pattern::new(&hess_triplets, true),
            scratch: RefCell::new(Vec::new()),
            times: Cell::new(EvalTimes::default()),
        }
    }

    /// Runs `f`, adding its time and one call to the counter `which` picks.
    fn timed<T>(&self, which: fn(&mut EvalTimes) -> &mut (f64, usize), f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        let mut t = self.times.get();
        let slot = which(&mut t);
        slot.0 += start.elapsed().as_secs_f64();
        slot.1 += 1;
        self.times.set(t);
        out
    }
}

impl<P: Nlp + ?Sized> NlpProblem for Adapter<'_, P> {
    fn num_variables(&self) -> usize {
        self.n
    }

    fn num_constraints(&self) -> usize {
        self.m
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.copy_from_slice(&self.xl);
        x_u.copy_from_slice(&self.xu);
    }

    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.copy_from_slice(&self.gl);
        g_u.copy_from_slice(&self.gu);
    }

    fn initial_point(&self, x0: &mut [f64]) {
        x0.copy_from_slice(&self.x0);
    }

    fn objective(&self, x: &[f64], _new_x: bool, obj: &mut f64) -> bool {
        *obj = self.timed(|t| &mut t.objective, || self.nlp.objective(x));
        obj.is_finite()
    }

    fn gradient(&self, x: &[f64], _new_x: bool, grad: &mut [f64]) -> bool {
        self.timed(|t| &mut t.gradient, || self.nlp.gradient(x, grad));
        grad.iter().all(|v| v.is_finite())
    }

    fn constraints(&self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.timed(|t| &mut t.constraints, || self.nlp.constraints(x, g));
        g.iter().all(|v| v.is_finite())
    }

    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        (self.jac.rows.clone(), self.jac.cols.clone())
    }

    fn jacobian_values(&self, x: &[f64], _new_x: bool, vals: &mut [f64]) -> bool {
        self.timed(
            |t| &mut t.jacobian,
            || {
                self.jac
                    .fill(&self.scratch, vals, |v| self.nlp.jacobian_values(x, v))
            },
        )
    }

    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        (self.hess.rows.clone(), self.hess.cols.clone())
    }

    fn hessian_values(
        &self,
        x: &[f64],
        _new_x: bool,
        obj_factor: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> bool {
        // ripopt's Lagrangian Hessian is σ∇²f + Σ λᵢ∇²gᵢ; ours takes the weights as given.
        self.timed(
            |t| &mut t.hessian,
            || {
                self.hess.fill(&self.scratch, vals, |v| {
                    self.nlp.hessian_values(x, obj_factor, lambda, v)
                })
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hock_schittkowski::{subset, Hs35, Hs71, Problem, TestProblem};

    /// HS71 with its Hessian given in the upper triangle, one off-diagonal entry split into
    /// two duplicate triplets, a duplicated Jacobian entry and a `1e20` row bound: exercises
    /// the pattern merge and the infinite-bound convention.
    struct Hs71Upper(Problem<Hs71>);

    impl Nlp for Hs71Upper {
        fn n(&self) -> usize {
            4
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            self.0.bounds()
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            let (lo, mut hi) = self.0.constraint_bounds();
            assert!(hi[0].is_infinite(), "HS71's first row is one-sided");
            hi[0] = 1e20;
            (lo, hi)
        }
        fn objective(&self, x: &[f64]) -> f64 {
            self.0.objective(x)
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            self.0.gradient(x, g)
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            self.0.constraints(x, c)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            let mut s = self.0.jacobian_structure();
            s.push(s[0]);
            s
        }
        fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
            let k = v.len() - 1;
            self.0.jacobian_values(x, &mut v[..k]);
            v[0] *= 0.5;
            v[k] = v[0];
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            let mut s: Vec<(usize, usize)> = self
                .0
                .hessian_structure()
                .into_iter()
                .map(|(r, c)| (c, r))
                .collect();
            let off = s.iter().position(|&(r, c)| r != c).expect("off-diagonal");
            s.push((s[off].1, s[off].0));
            s
        }
        fn hessian_values(&self, x: &[f64], sigma: f64, w: &[f64], v: &mut [f64]) {
            let k = v.len() - 1;
            self.0.hessian_values(x, sigma, w, &mut v[..k]);
            let off = self
                .hessian_structure()
                .iter()
                .position(|&(r, c)| r != c)
                .expect("off-diagonal");
            v[off] *= 0.5;
            v[k] = v[off];
        }
    }

    /// `‖∇f − Jᵀλ − z‖∞` at the outcome, in our sign convention.
    fn stationarity(nlp: &dyn Nlp, out: &RipoptOutcome) -> f64 {
        let x = &out.x;
        let lambda = out.lambda.as_ref().expect("multipliers");
        let z = out.z.as_ref().expect("bound multipliers");
        let mut r = vec![0.0; nlp.n()];
        nlp.gradient(x, &mut r);
        let pattern = nlp.jacobian_structure();
        let mut vals = vec![0.0; pattern.len()];
        nlp.jacobian_values(x, &mut vals);
        for (&(i, j), v) in pattern.iter().zip(&vals) {
            r[j] -= v * lambda[i];
        }
        for (rj, zj) in r.iter_mut().zip(z) {
            *rj -= zj;
        }
        r.iter().fold(0.0, |a, b| a.max(b.abs()))
    }

    /// ripopt reaches every published optimum of the subset with a KKT point (HS15 may end
    /// at its known local minimum), with multipliers that make our Lagrangian stationary,
    /// and does not report `Optimal` on HS13 (no KKT point).
    #[test]
    fn the_hock_schittkowski_subset_is_solved_with_our_multiplier_signs() {
        for e in subset() {
            let out = solve(e.nlp.as_ref(), &e.start, &RipoptOptions::ipopt_peer());
            if !e.has_kkt_point {
                assert!(
                    !out.converged,
                    "{}: {} with no KKT point",
                    e.name, out.status
                );
                continue;
            }
            assert!(out.converged, "{}: {}", e.name, out.status);
            let at = |f: f64| (out.objective - f).abs() <= 1e-6 * (1.0 + f.abs());
            assert!(
                at(e.optimum) || e.other_local_minima.iter().any(|&f| at(f)),
                "{}: f = {} against {}",
                e.name,
                out.objective,
                e.optimum
            );
            assert!(out.max_constraint_violation < 1e-8, "{}", e.name);
            assert!(out.max_bound_violation <= 0.0, "{}", e.name);
            let st = stationarity(e.nlp.as_ref(), &out);
            assert!(st < 1e-7, "{}: stationarity {st}", e.name);
        }
    }

    /// The signs on two problems whose multipliers are known: HS71 (IPOPT's published
    /// λ = (−0.55229366, 0.16146857) in L = f + λᵀg, z_L0 = 1.08787121) and HS35 (its row
    /// 3 − x₀ − x₁ − 2x₂ ≥ 0 active on the lower side: λ = +2/9 in ours).
    #[test]
    fn multipliers_follow_our_convention() {
        let out = solve(&Problem(Hs71), &Hs71.start(), &RipoptOptions::ipopt_peer());
        let lambda = out.lambda.as_ref().expect("λ");
        let z = out.z.as_ref().expect("z");
        assert!((lambda[0] - 0.552_293_66).abs() < 1e-6, "λ = {lambda:?}");
        assert!((lambda[1] + 0.161_468_57).abs() < 1e-6, "λ = {lambda:?}");
        assert!((z[0] - 1.087_871_21).abs() < 1e-6, "z = {z:?}");
        assert!(z[1..].iter().all(|v| v.abs() < 1e-6), "z = {z:?}");
        assert!(out.eval.hessian.1 > 0 && out.eval.jacobian.1 > 0 && out.eval.total_s() > 0.0);
        let out = solve(&Problem(Hs35), &Hs35.start(), &RipoptOptions::ipopt_peer());
        let lambda = out.lambda.as_ref().expect("λ");
        assert!((lambda[0] - 2.0 / 9.0).abs() < 1e-6, "λ = {lambda:?}");
    }

    #[test]
    fn upper_triangle_duplicates_and_1e20_bounds_give_the_same_iterates() {
        let upper = Hs71Upper(Problem(Hs71));
        let p = Pattern::new(&upper.hessian_structure(), true);
        assert!(p.fold.is_some());
        assert_eq!(p.rows.len(), 10);
        assert!(p.rows.iter().zip(&p.cols).all(|(r, c)| r >= c));
        let a = Adapter::new(&upper, &Hs71.start());
        assert_eq!(a.gu[0], f64::INFINITY);
        assert_eq!(a.jac.rows.len(), 8);
        let reference = solve(&Problem(Hs71), &Hs71.start(), &RipoptOptions::ipopt_peer());
        let out = solve(&upper, &Hs71.start(), &RipoptOptions::ipopt_peer());
        assert!(out.converged, "{}", out.status);
        assert_eq!(out.iterations, reference.iterations);
        for (a, b) in out.x.iter().zip(&reference.x) {
            assert!(
                (a - b).abs() < 1e-12,
                "{:?} against {:?}",
                out.x,
                reference.x
            );
        }
    }

    #[test]
    fn a_nan_objective_is_an_evaluation_failure_not_an_iterate() {
        /// HS35 whose objective is NaN for x₀ > 1.2 (the optimum has x₀ = 4/3).
        struct Walled(Problem<Hs35>);
        impl Nlp for Walled {
            fn n(&self) -> usize {
                3
            }
            fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
                self.0.bounds()
            }
            fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
                self.0.constraint_bounds()
            }
            fn objective(&self, x: &[f64]) -> f64 {
                if x[0] > 1.2 {
                    f64::NAN
                } else {
                    self.0.objective(x)
                }
            }
            fn gradient(&self, x: &[f64], g: &mut [f64]) {
                self.0.gradient(x, g)
            }
            fn constraints(&self, x: &[f64], c: &mut [f64]) {
                self.0.constraints(x, c)
            }
            fn jacobian_structure(&self) -> Vec<(usize, usize)> {
                self.0.jacobian_structure()
            }
            fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
                self.0.jacobian_values(x, v)
            }
            fn hessian_structure(&self) -> Vec<(usize, usize)> {
                self.0.hessian_structure()
            }
            fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
                self.0.hessian_values(x, s, w, v)
            }
        }
        let out = solve(
            &Walled(Problem(Hs35)),
            &[0.5; 3],
            &RipoptOptions::ipopt_peer(),
        );
        assert!(out.x[0] <= 1.2 + 1e-12, "{:?}", out.x);
    }
}
