//! The model-agnostic nonlinear program interface used by [`crate::sqp`].
//!
//! A problem implementing [`Nlp`] has the form
//!
//! ```text
//!     min  f(x)        over x ∈ ℝⁿ
//!     s.t. lo_i ≤ c_i(x) ≤ hi_i      for every constraint row i = 0 … m−1,
//!          x_l ≤ x ≤ x_u,
//! ```
//!
//! where a row with `lo_i == hi_i` is an equality, a row with one infinite side is a one-sided
//! inequality and a row with both sides infinite is ignored. Infinite bounds are given as
//! `f64::INFINITY` / `f64::NEG_INFINITY`; any bound of magnitude `≥ 1e20` is treated as infinite
//! too (the convention of most NLP codes).
//!
//! Derivatives are supplied in sparse triplet form with a pattern that is fixed for the whole
//! solve: the structure functions are called once, the value functions fill their output slices
//! in the same order at every call. Duplicate triplets are allowed and are summed.
//!
//! Sign conventions: the Lagrangian is `L(x, λ, z) = f(x) − λᵀc(x) − zᵀx`, so at a KKT point
//! `∇f − Jᵀλ − z = 0`, `λ_i ≥ 0` when row `i` sits on its lower side, `λ_i ≤ 0` on its upper
//! side (free for equalities), and likewise `z_j ≥ 0` on a lower bound, `z_j ≤ 0` on an upper
//! bound. [`Nlp::hessian_values`] itself is sign-neutral: it returns the weighted sum
//! `σ ∇²f + Σ_i w_i ∇²c_i`, and the solver passes `σ = 1`, `w = −λ` to get `∇²ₓₓL`.

/// Magnitude from which a bound counts as infinite.
pub const INFINITE_BOUND: f64 = 1e20;

/// A smooth nonlinear program `min f(x) s.t. lo ≤ c(x) ≤ hi, x_l ≤ x ≤ x_u` (see the
/// [module documentation](self) for the conventions).
///
/// The number of constraint rows `m` is the length of the vectors returned by
/// [`constraint_bounds`](Nlp::constraint_bounds); all slices passed to the value functions have
/// the lengths implied by `n`, `m` and the structure vectors. Evaluation failures should be
/// signalled by writing non-finite values (NaN), which the solver treats as "reject this point".
pub trait Nlp {
    /// Number of variables `n`.
    fn n(&self) -> usize;

    /// Variable bounds `(x_l, x_u)`, each of length `n`; `±INFINITY` for absent bounds.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);

    /// Constraint bounds `(lo, hi)`, each of length `m`: row `i` requires
    /// `lo_i ≤ c_i(x) ≤ hi_i`, an equality when `lo_i == hi_i`.
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>);

    /// Objective value `f(x)`.
    fn objective(&self, x: &[f64]) -> f64;

    /// Objective gradient `∇f(x)` written into `g` (length `n`).
    fn gradient(&self, x: &[f64], g: &mut [f64]);

    /// Constraint values `c(x)` written into `c` (length `m`).
    fn constraints(&self, x: &[f64], c: &mut [f64]);

    /// Sparsity pattern of the constraint Jacobian `∂c/∂x` as `(row, column)` triplets; fixed
    /// for the whole solve. Entries that happen to be zero at some points must still be listed.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;

    /// Jacobian values at `x`, in the order of [`jacobian_structure`](Nlp::jacobian_structure).
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]);

    /// Sparsity pattern of the Lagrangian Hessian, lower triangle (`row ≥ column`) as
    /// `(row, column)` triplets; fixed for the whole solve. An entry given with `row < column` is
    /// read as its mirror image, so each off-diagonal pair must appear only once. Never called
    /// when [`has_exact_hessian`](Nlp::has_exact_hessian) is `false` (return an empty vector).
    fn hessian_structure(&self) -> Vec<(usize, usize)>;

    /// Values of `obj_factor · ∇²f(x) + Σ_i weights_i ∇²c_i(x)` in the order of
    /// [`hessian_structure`](Nlp::hessian_structure); `weights` has length `m`. Never called
    /// when [`has_exact_hessian`](Nlp::has_exact_hessian) is `false`.
    fn hessian_values(&self, x: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]);

    /// Optional structure for block-wise convexification: index sets `I_b` such that, for
    /// `obj_factor ≥ 0` and any weights, `obj_factor·∇²f + Σ wᵢ∇²cᵢ = R + Σ_b E_b B_b E_bᵀ`,
    /// with every remainder `R` positive semidefinite (e.g. a convex objective) and `B_b` the
    /// dense symmetric blocks of [`hessian_block_values`](Nlp::hessian_block_values) on the
    /// variables `I_b` (no repeats within a block; blocks may overlap). A solver can then make
    /// the Hessian positive semidefinite by modifying each small block alone. Empty (the
    /// default) when the problem knows no such split.
    fn hessian_blocks(&self) -> Vec<Vec<usize>> {
        Vec::new()
    }

    /// Values of the blocks of [`hessian_blocks`](Nlp::hessian_blocks) at `x` for the same
    /// `obj_factor` and `weights` as [`hessian_values`](Nlp::hessian_values): block `b` as a full
    /// row-major `|I_b| × |I_b|` matrix in `blocks[b]` (already of that length). Never called
    /// when `hessian_blocks` is empty. Non-finite values signal a failed evaluation.
    fn hessian_block_values(
        &self,
        x: &[f64],
        obj_factor: f64,
        weights: &[f64],
        blocks: &mut [Vec<f64>],
    ) {
        let _ = (x, obj_factor, weights);
        for b in blocks {
            b.fill(f64::NAN);
        }
    }

    /// Whether [`hessian_values`](Nlp::hessian_values) is implemented. When `false` the SQP
    /// solver uses a damped BFGS approximation instead (dense `n × n`, see [`crate::sqp`]).
    fn has_exact_hessian(&self) -> bool {
        true
    }
}

/// A reference to a problem is the problem (so an unsized `P`, through `&P`, becomes a
/// `&dyn Nlp`).
impl<T: Nlp + ?Sized> Nlp for &T {
    fn n(&self) -> usize {
        (**self).n()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (**self).bounds()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (**self).constraint_bounds()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (**self).objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        (**self).gradient(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        (**self).constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (**self).jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) {
        (**self).jacobian_values(x, vals)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (**self).hessian_structure()
    }
    fn hessian_values(&self, x: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]) {
        (**self).hessian_values(x, obj_factor, weights, vals)
    }
    fn hessian_blocks(&self) -> Vec<Vec<usize>> {
        (**self).hessian_blocks()
    }
    fn hessian_block_values(
        &self,
        x: &[f64],
        obj_factor: f64,
        weights: &[f64],
        blocks: &mut [Vec<f64>],
    ) {
        (**self).hessian_block_values(x, obj_factor, weights, blocks)
    }
    fn has_exact_hessian(&self) -> bool {
        (**self).has_exact_hessian()
    }
}

/// A bound with the convention of this module: magnitudes `≥` [`INFINITE_BOUND`] become
/// `±INFINITY`; anything else (NaN included) is returned as it is.
pub fn normalise_bound(v: f64) -> f64 {
    if v >= INFINITE_BOUND {
        f64::INFINITY
    } else if v <= -INFINITE_BOUND {
        f64::NEG_INFINITY
    } else {
        v
    }
}

/// Inconsistent problem data of an [`Nlp`] or its start point.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// The start point has the wrong length.
    #[error("x0 has length {len} but n = {n}")]
    StartLength {
        /// Length of `x0`.
        len: usize,
        /// Number of variables.
        n: usize,
    },
    /// A start-point entry is not finite.
    #[error("x0[{0}] is not finite")]
    StartNotFinite(usize),
    /// The variable bounds have the wrong lengths.
    #[error("variable bounds have lengths {lower} and {upper}, expected {n}")]
    VariableBoundLengths {
        /// Length of `x_l`.
        lower: usize,
        /// Length of `x_u`.
        upper: usize,
        /// Number of variables.
        n: usize,
    },
    /// The row bounds have different lengths.
    #[error("constraint bounds have lengths {lower} and {upper}")]
    RowBoundLengths {
        /// Length of `lo`.
        lower: usize,
        /// Length of `hi`.
        upper: usize,
    },
    /// NaN, crossed or empty bounds on a variable.
    #[error("invalid bounds [{lo}, {hi}] on variable {index}")]
    VariableBounds {
        /// Variable.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// NaN, crossed or empty bounds on a constraint row.
    #[error("invalid bounds [{lo}, {hi}] on constraint row {index}")]
    RowBounds {
        /// Row.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A Jacobian entry outside the `m × n` matrix.
    #[error("Jacobian entry ({row}, {col}) outside {m} x {n}")]
    JacobianEntry {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// Rows.
        m: usize,
        /// Variables.
        n: usize,
    },
    /// A Hessian entry outside the `n × n` matrix.
    #[error("Hessian entry ({row}, {col}) outside {n} x {n}")]
    HessianEntry {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// Variables.
        n: usize,
    },
    /// A Hessian block names a variable that does not exist.
    #[error("Hessian block {block} names variable {variable} of {n}")]
    HessianBlockVariable {
        /// Block.
        block: usize,
        /// The variable it names.
        variable: usize,
        /// Variables.
        n: usize,
    },
    /// A Hessian block names a variable twice.
    #[error("Hessian block {0} repeats a variable")]
    HessianBlockRepeats(usize),
    /// Too many variables for a dense BFGS matrix.
    #[error("BFGS mode needs a dense {n} x {n} matrix; more than max_bfgs_variables = {max}")]
    BfgsTooLarge {
        /// Variables.
        n: usize,
        /// The settings' limit.
        max: usize,
    },
    /// The solver needs second derivatives the problem does not provide.
    #[error("the interior-point method needs an exact Hessian")]
    NoExactHessian,
}

/// Checks that `x0` has `n` finite entries.
pub fn check_start(x0: &[f64], n: usize) -> Result<(), ProblemError> {
    if x0.len() != n {
        return Err(ProblemError::StartLength { len: x0.len(), n });
    }
    match x0.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(ProblemError::StartNotFinite(j)),
        None => Ok(()),
    }
}

/// Whether `[lo, hi]` is a usable interval of normalised bounds: no NaN, not crossed, not
/// empty at infinity.
pub fn bounds_valid(lo: f64, hi: f64) -> bool {
    !(lo.is_nan() || hi.is_nan() || lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY)
}

/// Checks that every entry of the sparsity pattern lies inside the `rows × n` matrix; `make`
/// builds the error of an entry outside.
pub fn check_pattern(
    pattern: &[(usize, usize)],
    rows: usize,
    n: usize,
    make: impl Fn(usize, usize) -> ProblemError,
) -> Result<(), ProblemError> {
    match pattern.iter().find(|&&(r, c)| r >= rows || c >= n) {
        Some(&(r, c)) => Err(make(r, c)),
        None => Ok(()),
    }
}

/// The variable and row bounds of `nlp`, normalised by [`normalise_bound`] and checked for
/// length: `(x_l, x_u, lo, hi)`. The values themselves (NaN, crossed bounds) are left to the
/// caller, whose error names the variable or row (see [`bounds_valid`]).
#[allow(clippy::type_complexity)]
pub fn read_bounds<P: Nlp + ?Sized>(
    nlp: &P,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>), ProblemError> {
    let n = nlp.n();
    let (xl, xu) = nlp.bounds();
    let (cl, cu) = nlp.constraint_bounds();
    if xl.len() != n || xu.len() != n {
        return Err(ProblemError::VariableBoundLengths {
            lower: xl.len(),
            upper: xu.len(),
            n,
        });
    }
    if cu.len() != cl.len() {
        return Err(ProblemError::RowBoundLengths {
            lower: cl.len(),
            upper: cu.len(),
        });
    }
    let norm = |v: Vec<f64>| v.into_iter().map(normalise_bound).collect::<Vec<f64>>();
    Ok((norm(xl), norm(xu), norm(cl), norm(cu)))
}

/// Max-norm violation of the row bounds at `x`, each row in its own unit; `∞` when a row
/// value is NaN. Infinite bounds (`|b| ≥ 1e20`) are skipped.
pub fn max_constraint_violation<P: Nlp + ?Sized>(nlp: &P, x: &[f64]) -> f64 {
    let (lo, hi) = nlp.constraint_bounds();
    let mut c = vec![0.0; lo.len()];
    nlp.constraints(x, &mut c);
    max_violation(&lo, &hi, &c)
}

/// Max-norm violation of the variable bounds at `x`.
pub fn max_bound_violation<P: Nlp + ?Sized>(nlp: &P, x: &[f64]) -> f64 {
    let (xl, xu) = nlp.bounds();
    max_violation(&xl, &xu, x)
}

/// `max_i max(lo_i − v_i, v_i − hi_i, 0)` over the finite sides (`|b| < 1e20`); `∞` if a value
/// is NaN.
fn max_violation(lo: &[f64], hi: &[f64], v: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for ((&l, &h), &vi) in lo.iter().zip(hi).zip(v) {
        if vi.is_nan() {
            return f64::INFINITY;
        }
        if l > -INFINITE_BOUND {
            worst = worst.max(l - vi);
        }
        if h < INFINITE_BOUND {
            worst = worst.max(vi - h);
        }
    }
    worst
}

/// Result of [`check_derivatives`]: the worst mismatch between the analytic derivatives and
/// central differences, each measured entrywise as `|analytic − fd| / max(1, |fd|)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DerivativeCheck {
    /// Worst gradient entry error.
    pub max_gradient_error: f64,
    /// Worst Jacobian entry error, over the dense matrix (entries missing from the pattern
    /// count with analytic value 0).
    pub max_jacobian_error: f64,
    /// Worst Lagrangian-Hessian entry error over the dense symmetric matrix; `0` when the
    /// problem has no exact Hessian.
    pub max_hessian_error: f64,
    /// Description of an invalid derivative structure (an index out of range or value slices
    /// of the wrong length); the error fields are then `INFINITY`.
    pub structure_error: Option<String>,
}

/// Compares the analytic derivatives of `nlp` at `x` with central differences of step `h`.
///
/// The Hessian is checked for the weighted sum `∇²f + Σ_i w_i ∇²c_i` with fixed weights
/// `w_i = (−1)^i (1 + i/(m+1))` against central differences of `∇f + Jᵀw`, so an error in any
/// constraint Hessian shows up unless it cancels by accident. Costs `2n` objective, constraint,
/// gradient and Jacobian evaluations; intended for tests on small and medium problems (the
/// Jacobian and Hessian are formed densely). A good `h` is about `1e-6·max(1, |x|)`; expect
/// errors of order `h²·|third derivative|` plus round-off `ε/h`.
pub fn check_derivatives<P: Nlp + ?Sized>(nlp: &P, x: &[f64], h: f64) -> DerivativeCheck {
    let fail = |msg: String| DerivativeCheck {
        max_gradient_error: f64::INFINITY,
        max_jacobian_error: f64::INFINITY,
        max_hessian_error: f64::INFINITY,
        structure_error: Some(msg),
    };
    let n = nlp.n();
    let m = nlp.constraint_bounds().0.len();
    if x.len() != n {
        return fail(format!("x has length {} but n = {n}", x.len()));
    }
    if !(h.is_finite() && h > 0.0) {
        return fail(format!("finite-difference step {h} is not positive"));
    }
    let jac_structure = nlp.jacobian_structure();
    if let Some(&(r, c)) = jac_structure.iter().find(|&&(r, c)| r >= m || c >= n) {
        return fail(format!("Jacobian entry ({r}, {c}) outside {m} x {n}"));
    }
    let exact = nlp.has_exact_hessian();
    let hess_structure = if exact {
        nlp.hessian_structure()
    } else {
        Vec::new()
    };
    if let Some(&(r, c)) = hess_structure.iter().find(|&&(r, c)| r >= n || c >= n) {
        return fail(format!("Hessian entry ({r}, {c}) outside {n} x {n}"));
    }

    let rel = |a: f64, b: f64| {
        let e = (a - b).abs() / b.abs().max(1.0);
        if e.is_nan() {
            f64::INFINITY
        } else {
            e
        }
    };
    let weights: Vec<f64> = (0..m)
        .map(|i| {
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            s * (1.0 + i as f64 / (m as f64 + 1.0))
        })
        .collect();

    // Analytic quantities at x.
    let mut g = vec![0.0; n];
    nlp.gradient(x, &mut g);
    let dense_jac = |xp: &[f64]| {
        let mut vals = vec![0.0; jac_structure.len()];
        nlp.jacobian_values(xp, &mut vals);
        let mut jac = vec![0.0; m * n];
        for (&(r, c), v) in jac_structure.iter().zip(&vals) {
            jac[r * n + c] += v;
        }
        jac
    };
    let jac = dense_jac(x);
    let lagrangian_gradient = |xp: &[f64]| {
        let mut gl = vec![0.0; n];
        nlp.gradient(xp, &mut gl);
        let jp = dense_jac(xp);
        for (i, w) in weights.iter().enumerate() {
            for (j, gj) in gl.iter_mut().enumerate() {
                *gj += w * jp[i * n + j];
            }
        }
        gl
    };
    let mut hess = vec![0.0; n * n];
    if exact {
        let mut vals = vec![0.0; hess_structure.len()];
        nlp.hessian_values(x, 1.0, &weights, &mut vals);
        for (&(r, c), v) in hess_structure.iter().zip(&vals) {
            hess[r * n + c] += v;
            if r != c {
                hess[c * n + r] += v;
            }
        }
    }

    let mut out = DerivativeCheck {
        max_gradient_error: 0.0,
        max_jacobian_error: 0.0,
        max_hessian_error: 0.0,
        structure_error: None,
    };
    let mut xp = x.to_vec();
    let mut cp = vec![0.0; m];
    let mut cm = vec![0.0; m];
    for j in 0..n {
        xp[j] = x[j] + h;
        let fp = nlp.objective(&xp);
        nlp.constraints(&xp, &mut cp);
        let glp = if exact {
            lagrangian_gradient(&xp)
        } else {
            Vec::new()
        };
        xp[j] = x[j] - h;
        let fm = nlp.objective(&xp);
        nlp.constraints(&xp, &mut cm);
        let glm = if exact {
            lagrangian_gradient(&xp)
        } else {
            Vec::new()
        };
        xp[j] = x[j];

        let fd = (fp - fm) / (2.0 * h);
        out.max_gradient_error = out.max_gradient_error.max(rel(g[j], fd));
        for i in 0..m {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            out.max_jacobian_error = out.max_jacobian_error.max(rel(jac[i * n + j], fd));
        }
        if exact {
            for i in 0..n {
                let fd = (glp[i] - glm[i]) / (2.0 * h);
                out.max_hessian_error = out.max_hessian_error.max(rel(hess[i * n + j], fd));
            }
        }
    }
    out
}
