//! Small dense linear algebra generic over the scalar, without heap allocation.
//!
//! The physics path solves systems of at most a dozen unknowns thousands of times per step map,
//! and does so on `f64` as well as on dual numbers. Pivoting decisions are taken on real parts,
//! so the same elimination order is used for a number and its derivative parts.

use stride_solvers::{re, Real};

/// A square matrix stored row-major in a fixed `D × D` buffer, of which the leading `n × n`
/// block is in use.
#[derive(Clone, Copy, Debug)]
pub struct Square<S, const D: usize> {
    /// Active size.
    pub n: usize,
    /// Row-major entries; only `a[i][j]` with `i, j < n` are meaningful.
    pub a: [[S; D]; D],
}

/// Why a small dense solve failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A pivot was zero or not finite (the matrix is singular to working precision).
    #[error("singular matrix (pivot {pivot:e} at column {column})")]
    Singular {
        /// Column at which elimination failed.
        column: usize,
        /// Magnitude of the offending pivot.
        pivot: f64,
    },
}

impl<S: Real, const D: usize> Square<S, D> {
    /// The `n × n` zero matrix.
    pub fn zeros(n: usize) -> Self {
        debug_assert!(n <= D);
        Self {
            n,
            a: [[S::from(0.0); D]; D],
        }
    }

    /// Solves `A x = b` in place for symmetric positive-definite `A` (Cholesky, lower factor
    /// stored in `self`). `b` holds `rhs` columns of length `n` each.
    pub fn cholesky_in_place(&mut self) -> Result<(), SolveError> {
        let n = self.n;
        for j in 0..n {
            let mut d = self.a[j][j];
            for k in 0..j {
                d -= self.a[j][k] * self.a[j][k];
            }
            let dr = re(d);
            if dr <= 0.0 || !dr.is_finite() {
                return Err(SolveError::Singular {
                    column: j,
                    pivot: dr,
                });
            }
            let l = d.sqrt();
            self.a[j][j] = l;
            let inv = l.recip();
            for i in (j + 1)..n {
                let mut s = self.a[i][j];
                for k in 0..j {
                    s -= self.a[i][k] * self.a[j][k];
                }
                self.a[i][j] = s * inv;
            }
        }
        Ok(())
    }

    /// With `self` holding a Cholesky factor (see [`Self::cholesky_in_place`]), overwrites `b`
    /// (length ≥ n) with `A⁻¹ b`.
    pub fn cholesky_solve(&self, b: &mut [S]) {
        self.forward_substitute(b);
        self.back_substitute(b);
    }

    /// With `self` holding a Cholesky factor `L` (see [`Self::cholesky_in_place`]), overwrites
    /// `b` (length ≥ n) with `L⁻¹ b`.
    pub fn forward_substitute(&self, b: &mut [S]) {
        let n = self.n;
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= self.a[i][k] * b[k];
            }
            b[i] = s / self.a[i][i];
        }
    }

    /// With `self` holding a Cholesky factor `L` (see [`Self::cholesky_in_place`]), overwrites
    /// `b` (length ≥ n) with `L⁻ᵀ b`.
    pub fn back_substitute(&self, b: &mut [S]) {
        let n = self.n;
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in (i + 1)..n {
                s -= self.a[k][i] * b[k];
            }
            b[i] = s / self.a[i][i];
        }
    }

    /// Solves the general system `A x = b` by Gaussian elimination with partial pivoting
    /// (pivots chosen on real parts). Consumes a copy of `A`; `b` is overwritten with `x`.
    pub fn lu_solve(mut self, b: &mut [S]) -> Result<(), SolveError> {
        let n = self.n;
        let scale = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| re(self.a[i][j]).abs())
            .fold(0.0, f64::max);
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| re(self.a[i][c]).abs().total_cmp(&re(self.a[j][c]).abs()))
                .unwrap_or(c);
            let piv = re(self.a[p][c]).abs();
            if piv <= 1e-14 * scale || !piv.is_finite() {
                return Err(SolveError::Singular {
                    column: c,
                    pivot: piv,
                });
            }
            if p != c {
                self.a.swap(p, c);
                b.swap(p, c);
            }
            let inv = self.a[c][c].recip();
            for i in (c + 1)..n {
                let f = self.a[i][c] * inv;
                // Only plain numbers may skip a zero factor: num-dual compares real parts
                // only, so a dual factor with zero real part can still carry derivatives.
                if S::NDERIV == 0 && re(f) == 0.0 {
                    continue;
                }
                for j in (c + 1)..n {
                    let t = self.a[c][j];
                    self.a[i][j] -= f * t;
                }
                let t = b[c];
                b[i] -= f * t;
            }
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in (i + 1)..n {
                s -= self.a[i][j] * b[j];
            }
            b[i] = s / self.a[i][i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualNum};

    #[test]
    fn cholesky_and_lu_agree_with_known_solution() {
        let mut m = Square::<f64, 4>::zeros(3);
        m.a[0] = [4.0, 1.0, 0.5, 0.0];
        m.a[1] = [1.0, 3.0, 0.2, 0.0];
        m.a[2] = [0.5, 0.2, 2.0, 0.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| m.a[i][j] * x[j]).sum())
            .collect();
        let mut b1 = b.clone();
        m.lu_solve(&mut b1).unwrap();
        let mut c = m;
        c.cholesky_in_place().unwrap();
        let mut b2 = b.clone();
        c.cholesky_solve(&mut b2);
        for i in 0..3 {
            assert!((b1[i] - x[i]).abs() < 1e-14);
            assert!((b2[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn singular_matrix_is_reported() {
        let mut m = Square::<f64, 2>::zeros(2);
        m.a = [[1.0, 2.0], [2.0, 4.0]];
        let mut b = [1.0, 1.0];
        assert!(matches!(
            m.lu_solve(&mut b),
            Err(SolveError::Singular { .. })
        ));
        assert!(m.cholesky_in_place().is_err());
    }

    #[test]
    fn lu_derivative_matches_analytic() {
        // A(p) = [[2+p, 1], [1, 3]], b = [1, 2]; x(p) and dx/dp at p = 0.
        let p = Dual64::from_re(0.0).derivative();
        let mut m = Square::<Dual64, 2>::zeros(2);
        m.a = [
            [p + 2.0, Dual64::from(1.0)],
            [Dual64::from(1.0), Dual64::from(3.0)],
        ];
        let mut b = [Dual64::from(1.0), Dual64::from(2.0)];
        m.lu_solve(&mut b).unwrap();
        // det = 5 + 3p; x1 = (3 - 2)/det = 1/det; dx1/dp = -3/25.
        assert!((b[0].re - 0.2).abs() < 1e-15);
        assert!((b[0].eps + 3.0 / 25.0).abs() < 1e-15);
        let _ = b[1].sin();
    }
}
