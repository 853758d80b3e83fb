//! Equality-constrained dynamics and impacts in Lagrange-multiplier form.
//!
//! Both continuous contact dynamics and plastic impacts reduce to the same saddle-point system
//!
//! ```text
//! M x = f + Aᵀ λ,    A x = b
//! ```
//!
//! * accelerations: `x = q̈`, `f = Q − h`, `b = −Ȧ q̇`, `λ` the contact forces \[N\];
//! * plastic impact: `x = q̇⁺`, `f = M q̇⁻`, `b = 0`, `λ` the contact impulses [N·s].
//!
//! It is solved through the Schur complement `A M⁻¹ Aᵀ` with two Cholesky factorizations, so
//! rows must be independent (the caller chooses independent contact rows).

use super::linalg::{SolveError, Square};
use stride_solvers::Real;

/// At most this many constraint rows.
pub const MAX_ROWS: usize = 8;

/// Constraint rows `A` (`len × N`) and right-hand side `b`.
#[derive(Clone, Copy, Debug)]
pub struct ConstraintRows<S, const N: usize> {
    /// Number of rows in use.
    pub len: usize,
    /// Row `i` of `A`.
    pub a: [[S; N]; MAX_ROWS],
    /// Right-hand side `b_i`.
    pub b: [S; MAX_ROWS],
}

impl<S: Real, const N: usize> ConstraintRows<S, N> {
    /// No rows.
    pub fn empty() -> Self {
        let z = S::from(0.0);
        Self {
            len: 0,
            a: [[z; N]; MAX_ROWS],
            b: [z; MAX_ROWS],
        }
    }

    /// Appends a row `a · x = b`.
    pub fn push(&mut self, a: [S; N], b: S) {
        assert!(self.len < MAX_ROWS, "too many constraint rows");
        self.a[self.len] = a;
        self.b[self.len] = b;
        self.len += 1;
    }
}

/// Solves `M x = f + Aᵀ λ`, `A x = b` for `(x, λ)`; `λ` has `rows.len` meaningful entries.
pub fn solve_constrained<S: Real, const N: usize>(
    mass: &[[S; N]; N],
    f: &[S; N],
    rows: &ConstraintRows<S, N>,
) -> Result<([S; N], [S; MAX_ROWS]), SolveError> {
    let mut chol = Square { n: N, a: *mass };
    chol.cholesky_in_place()?;
    // With M = L Lᵀ: w = L⁻¹ f and V = L⁻¹ Aᵀ (row i of A as v[i]), so that the Schur
    // complement is A M⁻¹ Aᵀ = Vᵀ V, its right-hand side b − A M⁻¹ f = b − Vᵀ w, and
    // x = L⁻ᵀ (w + V λ): one forward substitution a row and one back substitution in all.
    let mut w = *f;
    chol.forward_substitute(&mut w);
    let k = rows.len;
    let zero = S::from(0.0);
    let mut lambda = [zero; MAX_ROWS];
    if k == 0 {
        chol.back_substitute(&mut w);
        return Ok((w, lambda));
    }
    let mut v = [[zero; N]; MAX_ROWS];
    for i in 0..k {
        v[i] = rows.a[i];
        chol.forward_substitute(&mut v[i]);
    }
    let mut schur = Square::<S, MAX_ROWS>::zeros(k);
    for i in 0..k {
        let mut r = rows.b[i];
        for c in 0..N {
            r -= v[i][c] * w[c];
        }
        lambda[i] = r;
        for j in i..k {
            let mut s = zero;
            for c in 0..N {
                s += v[i][c] * v[j][c];
            }
            schur.a[i][j] = s;
            schur.a[j][i] = s;
        }
    }
    schur.cholesky_in_place()?;
    schur.cholesky_solve(&mut lambda);
    let mut x = w;
    for (c, xc) in x.iter_mut().enumerate() {
        for i in 0..k {
            *xc += v[i][c] * lambda[i];
        }
    }
    chol.back_substitute(&mut x);
    Ok((x, lambda))
}

/// Largest `N + rows` of [`solve_saddle`].
pub const MAX_SADDLE: usize = 16;

/// Solves the same system as [`solve_constrained`] through the full saddle-point matrix
/// `[M −Aᵀ; A 0]` by Gaussian elimination with partial pivoting. Unlike the Schur-complement
/// form it needs `M` positive definite only on the null space of `A`: a massless segment held
/// by a locked joint (a compass walker's shank) makes `M` singular but the constrained system
/// well posed. `N + rows.len` must not exceed [`MAX_SADDLE`].
pub fn solve_saddle<S: Real, const N: usize>(
    mass: &[[S; N]; N],
    f: &[S; N],
    rows: &ConstraintRows<S, N>,
) -> Result<([S; N], [S; MAX_ROWS]), SolveError> {
    let k = rows.len;
    assert!(
        N + k <= MAX_SADDLE,
        "saddle system larger than {MAX_SADDLE}"
    );
    let mut kkt = Square::<S, MAX_SADDLE>::zeros(N + k);
    let mut rhs = [S::from(0.0); MAX_SADDLE];
    for i in 0..N {
        kkt.a[i][..N].copy_from_slice(&mass[i]);
        rhs[i] = f[i];
    }
    for r in 0..k {
        for c in 0..N {
            kkt.a[N + r][c] = rows.a[r][c];
            kkt.a[c][N + r] = -rows.a[r][c];
        }
        rhs[N + r] = rows.b[r];
    }
    kkt.lu_solve(&mut rhs[..N + k])?;
    let x = std::array::from_fn(|i| rhs[i]);
    let mut lambda = [S::from(0.0); MAX_ROWS];
    lambda[..k].copy_from_slice(&rhs[N..N + k]);
    Ok((x, lambda))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both forms give the same accelerations and multipliers on a definite system, and the
    /// saddle form also solves a system whose mass matrix is singular off the constraints.
    #[test]
    fn saddle_form_agrees_and_handles_a_massless_locked_coordinate() {
        let mass = [[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 0.5]];
        let f = [1.0, -0.5, 0.25];
        let mut rows = ConstraintRows::<f64, 3>::empty();
        rows.push([1.0, -1.0, 0.0], 0.2);
        let (x1, l1) = solve_constrained(&mass, &f, &rows).unwrap();
        let (x2, l2) = solve_saddle(&mass, &f, &rows).unwrap();
        for i in 0..3 {
            assert!((x1[i] - x2[i]).abs() < 1e-14);
        }
        assert!((l1[0] - l2[0]).abs() < 1e-14);
        // Coordinate 2 without inertia, locked to coordinate 1: q̈2 = q̈1.
        let singular = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
        let mut lock = ConstraintRows::<f64, 3>::empty();
        lock.push([0.0, 1.0, -1.0], 0.0);
        assert!(solve_constrained(&singular, &f, &lock).is_err());
        let (x, l) = solve_saddle(&singular, &f, &lock).unwrap();
        assert!((x[1] - x[2]).abs() < 1e-14);
        // Row 2 of M x = f + Aᵀλ: 0 = f2 − λ.
        assert!((l[0] - f[2]).abs() < 1e-14);
        assert!((x[1] - (f[1] + l[0])).abs() < 1e-14);
    }
}
