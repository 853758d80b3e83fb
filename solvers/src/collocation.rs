//! Direct-collocation transcription helpers for `ẋ = f(x, u, p)`.
//!
//! These build the *defect* constraints and their sparse Jacobian for a trajectory on a grid
//! `t_0 < t_1 < … < t_N` with interval lengths `h_k = t_{k+1} − t_k`; a model-specific
//! [`Nlp`](crate::nlp::Nlp) places them among its own constraints and adds its objective,
//! boundary conditions and bounds. The caller evaluates the dynamics: a callback receives
//! `(x, u, p)` and writes `f(x, u, p)` (length `nx`) and, when asked, the dense Jacobian
//! `[∂f/∂x ∂f/∂u ∂f/∂p]` (row-major, `nx × (nx + nu + np)`).
//!
//! # Variable layout
//!
//! The collocation block starts at index [`Transcription::offset`] of the NLP vector `w`.
//! A node block is `z_k = (x_k, u_k, e_k)` with `nx` states, `nu` controls and `ne` optional
//! per-node extra variables (which the dynamics do not see), so `nz = nx + nu + ne`.
//!
//! * **Trapezoidal**: `w = (z_0, z_1, …, z_N)`, i.e. `z_k` starts at `offset + k·nz`.
//! * **Hermite–Simpson** (compressed): `w = (z_0, m_0, z_1, m_1, …, m_{N−1}, z_N)`, where
//!   `m_k = (u_m, e_m)` holds the midpoint controls (`nu`) and `nme` optional midpoint extras,
//!   so `z_k` starts at `offset + k·(nz + nm)` with `nm = nu + nme`, and `m_k` right after it.
//!
//! Global parameters `p` (`np` of them, e.g. stiffnesses) live elsewhere in `w`, at
//! [`Transcription::parameters_start`]. The defect rows are `row_offset + k·nx + r` for interval
//! `k` and state `r`.
//!
//! # Defects
//!
//! With `f_k = f(x_k, u_k, p)`:
//!
//! * trapezoidal: `ζ_k = x_{k+1} − x_k − (h_k/2)(f_k + f_{k+1})`;
//! * Hermite–Simpson: `x_m = (x_k + x_{k+1})/2 + (h_k/8)(f_k − f_{k+1})`,
//!   `f_m = f(x_m, u_m, p)`, `ζ_k = x_{k+1} − x_k − (h_k/6)(f_k + 4 f_m + f_{k+1})`.
//!
//! The Jacobian of interval `k` is stored densely over the columns
//! `[x_k, u_k, (u_m,) x_{k+1}, u_{k+1}, p]` (explicit zeros included, so the pattern is fixed);
//! [`Transcription::defect_h_derivative`] gives `∂ζ_k/∂h_k` for free-time problems, to be
//! chained by the caller into whatever variable determines `h_k`.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

/// Collocation scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// Trapezoidal rule (second order), controls at the nodes only.
    Trapezoidal,
    /// Compressed Hermite–Simpson (fourth order for the states), with midpoint controls.
    HermiteSimpson,
}

/// Error of a transcription call: a slice of the wrong length.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what} has length {got}, expected {expected}")]
pub struct LengthError {
    /// Which argument.
    pub what: &'static str,
    /// Required length (a minimum for `w`).
    pub expected: usize,
    /// Length given.
    pub got: usize,
}

/// Layout and defect evaluation of one collocated trajectory (see the
/// [module documentation](self) for the exact layout).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Transcription {
    scheme: Scheme,
    nx: usize,
    nu: usize,
    np: usize,
    node_extras: usize,
    mid_extras: usize,
    intervals: usize,
    offset: usize,
    parameters_start: usize,
    row_offset: usize,
}

/// The dynamics callback: `(x, u, p, f_out, jacobian_out)`; the Jacobian is requested only
/// when `jacobian_out` is `Some` and is row-major `nx × (nx + nu + np)`.
pub type Rhs<'a> = dyn FnMut(&[f64], &[f64], &[f64], &mut [f64], Option<&mut [f64]>) + 'a;

/// Per-interval results.
struct Interval {
    defect: DVector<f64>,
    /// Jacobian blocks in column order, each `nx × width`.
    blocks: Vec<DMatrix<f64>>,
    dh: DVector<f64>,
}

impl Transcription {
    /// A transcription with `intervals` intervals of `nx` states and `nu` controls, no extras,
    /// no parameters, block offset 0 and row offset 0.
    pub fn new(scheme: Scheme, nx: usize, nu: usize, intervals: usize) -> Self {
        Self {
            scheme,
            nx,
            nu,
            np: 0,
            node_extras: 0,
            mid_extras: 0,
            intervals,
            offset: 0,
            parameters_start: 0,
            row_offset: 0,
        }
    }

    /// Adds `node_extras` variables to every node block and `mid_extras` to every midpoint
    /// block (the latter only for Hermite–Simpson; ignored for trapezoidal).
    pub fn with_extras(mut self, node_extras: usize, mid_extras: usize) -> Self {
        self.node_extras = node_extras;
        self.mid_extras = mid_extras;
        self
    }

    /// Declares `np` global parameters of the dynamics, stored at `w[start..start + np]`.
    pub fn with_parameters(mut self, np: usize, start: usize) -> Self {
        self.np = np;
        self.parameters_start = start;
        self
    }

    /// Places the collocation block at `w[offset..]`.
    pub fn with_offset(mut self, offset: usize) -> Self {
        self.offset = offset;
        self
    }

    /// Places the defect rows at `c[row_offset..row_offset + num_defects()]`.
    pub fn with_row_offset(mut self, row_offset: usize) -> Self {
        self.row_offset = row_offset;
        self
    }

    /// The scheme.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }
    /// Number of states `nx`.
    pub fn nx(&self) -> usize {
        self.nx
    }
    /// Number of controls `nu`.
    pub fn nu(&self) -> usize {
        self.nu
    }
    /// Number of global parameters `np`.
    pub fn np(&self) -> usize {
        self.np
    }
    /// Number of intervals `N`.
    pub fn intervals(&self) -> usize {
        self.intervals
    }
    /// Index of the first collocation variable in `w`.
    pub fn offset(&self) -> usize {
        self.offset
    }
    /// Index of the first parameter in `w`.
    pub fn parameters_start(&self) -> usize {
        self.parameters_start
    }
    /// Index of the first defect row.
    pub fn row_offset(&self) -> usize {
        self.row_offset
    }

    /// Node block size `nz = nx + nu + ne`.
    pub fn node_size(&self) -> usize {
        self.nx + self.nu + self.node_extras
    }

    /// Midpoint block size `nm = nu + nme` (0 for trapezoidal).
    pub fn mid_size(&self) -> usize {
        match self.scheme {
            Scheme::Trapezoidal => 0,
            Scheme::HermiteSimpson => self.nu + self.mid_extras,
        }
    }

    /// Length of the collocation block: `(N+1)·nz + N·nm`.
    pub fn num_variables(&self) -> usize {
        (self.intervals + 1) * self.node_size() + self.intervals * self.mid_size()
    }

    /// Number of defect rows, `N·nx`.
    pub fn num_defects(&self) -> usize {
        self.intervals * self.nx
    }

    /// Index in `w` where node block `z_k` starts (`k ≤ N`).
    pub fn node_start(&self, k: usize) -> usize {
        self.offset + k * (self.node_size() + self.mid_size())
    }

    /// Indices of the state `x_k`.
    pub fn state(&self, k: usize) -> Range<usize> {
        let s = self.node_start(k);
        s..s + self.nx
    }

    /// Indices of the node control `u_k`.
    pub fn control(&self, k: usize) -> Range<usize> {
        let s = self.node_start(k) + self.nx;
        s..s + self.nu
    }

    /// Indices of the node extras `e_k`.
    pub fn node_extras(&self, k: usize) -> Range<usize> {
        let s = self.node_start(k) + self.nx + self.nu;
        s..s + self.node_extras
    }

    /// Index where midpoint block `m_k` starts (`k < N`; Hermite–Simpson only, for
    /// trapezoidal this is the empty position right after `z_k`).
    pub fn mid_start(&self, k: usize) -> usize {
        self.node_start(k) + self.node_size()
    }

    /// Indices of the midpoint control `u_m` of interval `k` (empty for trapezoidal).
    pub fn mid_control(&self, k: usize) -> Range<usize> {
        let s = self.mid_start(k);
        match self.scheme {
            Scheme::Trapezoidal => s..s,
            Scheme::HermiteSimpson => s..s + self.nu,
        }
    }

    /// Indices of the midpoint extras of interval `k` (empty for trapezoidal).
    pub fn mid_extras(&self, k: usize) -> Range<usize> {
        let s = self.mid_control(k).end;
        s..s + self.mid_size().saturating_sub(self.nu)
    }

    /// Indices of the global parameters.
    pub fn parameters(&self) -> Range<usize> {
        self.parameters_start..self.parameters_start + self.np
    }

    /// Row of defect component `r` of interval `k`.
    pub fn defect_row(&self, k: usize, r: usize) -> usize {
        self.row_offset + k * self.nx + r
    }

    /// Columns of the interval-`k` Jacobian block, in storage order
    /// `[x_k, u_k, (u_m,) x_{k+1}, u_{k+1}, p]`.
    fn interval_columns(&self, k: usize) -> Vec<usize> {
        let mut cols: Vec<usize> = self.state(k).chain(self.control(k)).collect();
        cols.extend(self.mid_control(k));
        cols.extend(self.state(k + 1).chain(self.control(k + 1)));
        cols.extend(self.parameters());
        cols
    }

    /// Jacobian nonzeros per interval, `nx · (2(nx + nu) [+ nu] + np)`.
    pub fn jacobian_nnz_per_interval(&self) -> usize {
        self.nx * (2 * (self.nx + self.nu) + self.mid_control(0).len() + self.np)
    }

    /// Sparsity pattern of the defect Jacobian as `(row, column)` triplets: interval by
    /// interval, row by row, columns in the order of the interval block. Its length is
    /// `N · jacobian_nnz_per_interval()`.
    pub fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(self.intervals * self.jacobian_nnz_per_interval());
        for k in 0..self.intervals {
            let cols = self.interval_columns(k);
            for r in 0..self.nx {
                out.extend(cols.iter().map(|&c| (self.defect_row(k, r), c)));
            }
        }
        out
    }

    /// Checks the lengths of `w` and `h`.
    fn check(&self, w: &[f64], h: &[f64]) -> Result<(), LengthError> {
        let need = (self.offset + self.num_variables()).max(self.parameters().end);
        if w.len() < need {
            return Err(LengthError {
                what: "w",
                expected: need,
                got: w.len(),
            });
        }
        if h.len() != self.intervals {
            return Err(LengthError {
                what: "h",
                expected: self.intervals,
                got: h.len(),
            });
        }
        Ok(())
    }

    /// Evaluates every interval; the Jacobian blocks only if `jac`.
    fn evaluate(&self, w: &[f64], h: &[f64], rhs: &mut Rhs<'_>, jac: bool) -> Vec<Interval> {
        let (nx, nu, np) = (self.nx, self.nu, self.np);
        let nc = nx + nu + np;
        let p = &w[self.parameters()];
        let mut node_f = Vec::with_capacity(self.intervals + 1);
        let mut node_j = Vec::with_capacity(self.intervals + 1);
        for k in 0..=self.intervals {
            let mut f = vec![0.0; nx];
            let mut j = vec![0.0; if jac { nx * nc } else { 0 }];
            rhs(
                &w[self.state(k)],
                &w[self.control(k)],
                p,
                &mut f,
                if jac { Some(&mut j) } else { None },
            );
            node_f.push(DVector::from_vec(f));
            node_j.push(if jac {
                DMatrix::from_row_slice(nx, nc, &j)
            } else {
                DMatrix::zeros(0, 0)
            });
        }
        let eye = DMatrix::<f64>::identity(nx, nx);
        (0..self.intervals)
            .map(|k| {
                let hk = h[k];
                let xk = DVector::from_column_slice(&w[self.state(k)]);
                let xk1 = DVector::from_column_slice(&w[self.state(k + 1)]);
                let (fk, fk1) = (&node_f[k], &node_f[k + 1]);
                match self.scheme {
                    Scheme::Trapezoidal => {
                        let defect = &xk1 - &xk - (fk + fk1) * (hk / 2.0);
                        let dh = -(fk + fk1) * 0.5;
                        let blocks = if jac {
                            let (jk, jk1) = (&node_j[k], &node_j[k + 1]);
                            let a = |m: &DMatrix<f64>| m.columns(0, nx).into_owned();
                            let b = |m: &DMatrix<f64>| m.columns(nx, nu).into_owned();
                            let pp = |m: &DMatrix<f64>| m.columns(nx + nu, np).into_owned();
                            vec![
                                -&eye - a(jk) * (hk / 2.0),
                                -b(jk) * (hk / 2.0),
                                &eye - a(jk1) * (hk / 2.0),
                                -b(jk1) * (hk / 2.0),
                                -(pp(jk) + pp(jk1)) * (hk / 2.0),
                            ]
                        } else {
                            Vec::new()
                        };
                        Interval { defect, blocks, dh }
                    }
                    Scheme::HermiteSimpson => {
                        let xm = (&xk + &xk1) * 0.5 + (fk - fk1) * (hk / 8.0);
                        let um = &w[self.mid_control(k)];
                        let mut f = vec![0.0; nx];
                        let mut j = vec![0.0; if jac { nx * nc } else { 0 }];
                        rhs(
                            xm.as_slice(),
                            um,
                            p,
                            &mut f,
                            if jac { Some(&mut j) } else { None },
                        );
                        let fm = DVector::from_vec(f);
                        let defect = &xk1 - &xk - (fk + &fm * 4.0 + fk1) * (hk / 6.0);
                        if !jac {
                            let dh = -(fk + &fm * 4.0 + fk1) / 6.0;
                            return Interval {
                                defect,
                                blocks: Vec::new(),
                                dh,
                            };
                        }
                        let jm = DMatrix::from_row_slice(nx, nc, &j);
                        let (jk, jk1) = (&node_j[k], &node_j[k + 1]);
                        let a = |m: &DMatrix<f64>| m.columns(0, nx).into_owned();
                        let b = |m: &DMatrix<f64>| m.columns(nx, nu).into_owned();
                        let pp = |m: &DMatrix<f64>| m.columns(nx + nu, np).into_owned();
                        let am = a(&jm);
                        let c6 = hk / 6.0;
                        let c8 = hk / 8.0;
                        let dxm_dxk = &eye * 0.5 + a(jk) * c8;
                        let dxm_dxk1 = &eye * 0.5 - a(jk1) * c8;
                        let blocks = vec![
                            -&eye - (a(jk) + &am * dxm_dxk * 4.0) * c6,
                            -(b(jk) + &am * b(jk) * (4.0 * c8)) * c6,
                            -b(&jm) * (4.0 * c6),
                            &eye - (a(jk1) + &am * dxm_dxk1 * 4.0) * c6,
                            -(b(jk1) - &am * b(jk1) * (4.0 * c8)) * c6,
                            -(pp(jk) + pp(jk1) + (pp(&jm) + &am * (pp(jk) - pp(jk1)) * c8) * 4.0)
                                * c6,
                        ];
                        let dh =
                            -(fk + &fm * 4.0 + fk1) / 6.0 - &am * (fk - fk1) * (4.0 * c6 / 8.0);
                        Interval { defect, blocks, dh }
                    }
                }
            })
            .collect()
    }

    /// Defect residuals `ζ_k` for all intervals into `out` (length `N·nx`, interval-major,
    /// i.e. `out[k·nx + r]`; note `out` is local to the defect block, not offset by
    /// `row_offset`). `h` holds the `N` interval lengths.
    pub fn defects(
        &self,
        w: &[f64],
        h: &[f64],
        rhs: &mut Rhs<'_>,
        out: &mut [f64],
    ) -> Result<(), LengthError> {
        self.per_interval(w, h, rhs, false, |iv| &iv.defect, out)
    }

    /// Defect Jacobian values in the order of [`jacobian_structure`](Self::jacobian_structure)
    /// (`vals` of length `N · jacobian_nnz_per_interval()`).
    pub fn jacobian_values(
        &self,
        w: &[f64],
        h: &[f64],
        rhs: &mut Rhs<'_>,
        vals: &mut [f64],
    ) -> Result<(), LengthError> {
        self.check(w, h)?;
        let per = self.jacobian_nnz_per_interval();
        check_len("vals", vals.len(), self.intervals * per)?;
        let mut pos = 0;
        for iv in self.evaluate(w, h, rhs, true) {
            for r in 0..self.nx {
                for block in &iv.blocks {
                    for c in 0..block.ncols() {
                        vals[pos] = block[(r, c)];
                        pos += 1;
                    }
                }
            }
        }
        Ok(())
    }

    /// `∂ζ_k/∂h_k` into `out` (length `N·nx`, laid out like [`defects`](Self::defects)).
    pub fn defect_h_derivative(
        &self,
        w: &[f64],
        h: &[f64],
        rhs: &mut Rhs<'_>,
        out: &mut [f64],
    ) -> Result<(), LengthError> {
        self.per_interval(w, h, rhs, true, |iv| &iv.dh, out)
    }

    /// `part` (an `nx`-vector) of every interval into `out` (length `N·nx`, interval-major),
    /// after checking the lengths; `jac`: whether the intervals need the model's Jacobian.
    fn per_interval(
        &self,
        w: &[f64],
        h: &[f64],
        rhs: &mut Rhs<'_>,
        jac: bool,
        part: impl Fn(&Interval) -> &DVector<f64>,
        out: &mut [f64],
    ) -> Result<(), LengthError> {
        self.check(w, h)?;
        check_len("out", out.len(), self.num_defects())?;
        for (k, iv) in self.evaluate(w, h, rhs, jac).into_iter().enumerate() {
            out[k * self.nx..(k + 1) * self.nx].copy_from_slice(part(&iv).as_slice());
        }
        Ok(())
    }

    /// Quadrature weights matching the scheme, for `∫ L dt ≈ Σ_k W_k L_k + Σ_k M_k L_{m,k}`:
    /// trapezoidal `W_k = (h_{k−1} + h_k)/2`, no midpoint weights; Hermite–Simpson (Simpson's
    /// rule) `W_k = (h_{k−1} + h_k)/6`, `M_k = 4h_k/6` (with `h_{−1} = h_N = 0`). Returns
    /// `(W, M)` of lengths `N+1` and `N` (`0` for trapezoidal).
    pub fn quadrature_weights(&self, h: &[f64]) -> Result<(Vec<f64>, Vec<f64>), LengthError> {
        check_len("h", h.len(), self.intervals)?;
        let div = match self.scheme {
            Scheme::Trapezoidal => 2.0,
            Scheme::HermiteSimpson => 6.0,
        };
        let mut node = vec![0.0; self.intervals + 1];
        for (k, &hk) in h.iter().enumerate() {
            node[k] += hk / div;
            node[k + 1] += hk / div;
        }
        let mid = match self.scheme {
            Scheme::Trapezoidal => Vec::new(),
            Scheme::HermiteSimpson => h.iter().map(|&hk| 4.0 * hk / 6.0).collect(),
        };
        Ok((node, mid))
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), LengthError> {
    if got == expected {
        Ok(())
    } else {
        Err(LengthError {
            what,
            expected,
            got,
        })
    }
}

/// Hermite–Simpson midpoint state `x_m = (x_k + x_{k+1})/2 + (h/8)(f_k − f_{k+1})` into `out`
/// (all slices of length `nx`; extra trailing entries of longer slices are ignored).
pub fn hermite_simpson_midpoint(
    x_k: &[f64],
    x_k1: &[f64],
    f_k: &[f64],
    f_k1: &[f64],
    h: f64,
    out: &mut [f64],
) {
    for (i, o) in out.iter_mut().enumerate() {
        let (a, b, fa, fb) = (x_k.get(i), x_k1.get(i), f_k.get(i), f_k1.get(i));
        if let (Some(a), Some(b), Some(fa), Some(fb)) = (a, b, fa, fb) {
            *o = 0.5 * (a + b) + h / 8.0 * (fa - fb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::{check_derivatives, Nlp};
    use crate::sqp::{solve, Settings, Status};

    /// A test model's right-hand side (see [`Rhs`]).
    type Model = fn(&[f64], &[f64], &[f64], &mut [f64], Option<&mut [f64]>);

    /// `tr`'s defects of `model` into `c`, NaN everywhere in `c` if the lengths do not match.
    fn defects_or_nan(tr: &Transcription, w: &[f64], h: &[f64], mut model: Model, c: &mut [f64]) {
        if tr.defects(w, h, &mut model, c).is_err() {
            c.fill(f64::NAN);
        }
    }

    /// `tr`'s defect Jacobian values of `model` into `vals`, NaN everywhere if the lengths do
    /// not match.
    fn jacobian_or_nan(
        tr: &Transcription,
        w: &[f64],
        h: &[f64],
        mut model: Model,
        vals: &mut [f64],
    ) {
        if tr.jacobian_values(w, h, &mut model, vals).is_err() {
            vals.fill(f64::NAN);
        }
    }

    /// `ẋ = v, v̇ = u`.
    fn double_integrator(x: &[f64], u: &[f64], _p: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        f[0] = x[1];
        f[1] = u[0];
        if let Some(j) = jac {
            j.copy_from_slice(&[0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        }
    }

    /// `min ∫₀¹ u² dt`, `ẍ = u`, `x(0) = ẋ(0) = 0`, `x(1) = 1`, `ẋ(1) = 0`:
    /// `u* = 6 − 12t`, optimal cost 12.
    struct MinEffort {
        tr: Transcription,
        h: Vec<f64>,
        node_w: Vec<f64>,
        mid_w: Vec<f64>,
    }

    impl MinEffort {
        fn new(scheme: Scheme, intervals: usize) -> Self {
            let tr = Transcription::new(scheme, 2, 1, intervals);
            let h = vec![1.0 / intervals as f64; intervals];
            let (node_w, mid_w) = tr.quadrature_weights(&h).expect("lengths match");
            Self {
                tr,
                h,
                node_w,
                mid_w,
            }
        }

        /// `(index, weight)` of every control in the cost.
        fn controls(&self) -> Vec<(usize, f64)> {
            let mut out: Vec<(usize, f64)> = (0..=self.tr.intervals())
                .map(|k| (self.tr.control(k).start, self.node_w[k]))
                .collect();
            for (k, &w) in self.mid_w.iter().enumerate() {
                out.push((self.tr.mid_control(k).start, w));
            }
            out
        }
    }

    impl Nlp for MinEffort {
        fn n(&self) -> usize {
            self.tr.num_variables()
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            let n = self.n();
            let (mut lo, mut hi) = (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]);
            let last = self.tr.intervals();
            for (k, target) in [(0, [0.0, 0.0]), (last, [1.0, 0.0])] {
                for (i, t) in self.tr.state(k).zip(target) {
                    lo[i] = t;
                    hi[i] = t;
                }
            }
            (lo, hi)
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            let m = self.tr.num_defects();
            (vec![0.0; m], vec![0.0; m])
        }
        fn objective(&self, w: &[f64]) -> f64 {
            self.controls().iter().map(|&(i, q)| q * w[i] * w[i]).sum()
        }
        fn gradient(&self, w: &[f64], g: &mut [f64]) {
            g.fill(0.0);
            for (i, q) in self.controls() {
                g[i] = 2.0 * q * w[i];
            }
        }
        fn constraints(&self, w: &[f64], c: &mut [f64]) {
            defects_or_nan(&self.tr, w, &self.h, double_integrator, c);
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.tr.jacobian_structure()
        }
        fn jacobian_values(&self, w: &[f64], vals: &mut [f64]) {
            jacobian_or_nan(&self.tr, w, &self.h, double_integrator, vals);
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            self.controls().iter().map(|&(i, _)| (i, i)).collect()
        }
        fn hessian_values(&self, _w: &[f64], s: f64, _l: &[f64], vals: &mut [f64]) {
            for (v, (_, q)) in vals.iter_mut().zip(self.controls()) {
                *v = 2.0 * s * q;
            }
        }
    }

    fn solve_min_effort(scheme: Scheme, intervals: usize) -> (f64, Vec<f64>, MinEffort) {
        let nlp = MinEffort::new(scheme, intervals);
        let sol = solve(&nlp, &vec![0.0; nlp.n()], &Settings::default());
        println!(
            "{scheme:?} N = {intervals}: {:?}, {} iterations, cost {:.12}, stat {:.1e}",
            sol.status, sol.iterations, sol.objective, sol.stationarity
        );
        assert_eq!(sol.status, Status::Converged, "{:?}", sol.status);
        assert_eq!(sol.log.len(), sol.iterations);
        (sol.objective, sol.x, nlp)
    }

    #[test]
    fn min_effort_matches_analytic_solution() {
        let (trap10, w_trap, nlp_trap) = solve_min_effort(Scheme::Trapezoidal, 10);
        let (trap20, _, _) = solve_min_effort(Scheme::Trapezoidal, 20);
        let (hs10, w_hs, nlp_hs) = solve_min_effort(Scheme::HermiteSimpson, 10);
        let (e_trap10, e_trap20, e_hs10) = (
            (trap10 - 12.0).abs(),
            (trap20 - 12.0).abs(),
            (hs10 - 12.0).abs(),
        );
        println!(
            "cost errors: trap N=10 {e_trap10:.3e}, N=20 {e_trap20:.3e}, HS N=10 {e_hs10:.3e}"
        );
        // Trapezoidal: second order; within discretisation error of the analytic cost.
        assert!(e_trap10 < 0.5 && e_trap10 > 1e-6);
        let ratio = e_trap10 / e_trap20;
        assert!(
            (3.0..5.0).contains(&ratio),
            "trapezoidal error ratio {ratio}"
        );
        // Hermite–Simpson: far more accurate at the same N (exact here: cubic x, linear u).
        assert!(e_hs10 < 1e-6, "HS cost {hs10}");
        assert!(e_hs10 < 1e-3 * e_trap10);
        // Controls close to u* = 6 − 12t.
        let tr = &nlp_hs.tr;
        for k in 0..=10 {
            let t = k as f64 / 10.0;
            assert!((w_hs[tr.control(k).start] - (6.0 - 12.0 * t)).abs() < 1e-5);
            assert!((w_trap[nlp_trap.tr.control(k).start] - (6.0 - 12.0 * t)).abs() < 0.5);
        }
        for k in 0..10 {
            let t = (k as f64 + 0.5) / 10.0;
            assert!((w_hs[tr.mid_control(k).start] - (6.0 - 12.0 * t)).abs() < 1e-5);
        }
        // States: x* = 3t² − 2t³.
        for k in 0..=10 {
            let t = k as f64 / 10.0;
            assert!((w_hs[tr.state(k).start] - (3.0 * t * t - 2.0 * t * t * t)).abs() < 1e-7);
        }
    }

    #[test]
    fn min_effort_derivatives() {
        for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
            let nlp = MinEffort::new(scheme, 4);
            let w: Vec<f64> = (0..nlp.n()).map(|i| (0.37 * i as f64).sin()).collect();
            let chk = check_derivatives(&nlp, &w, 1e-6);
            assert!(chk.structure_error.is_none());
            assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
            assert!(chk.max_jacobian_error < 1e-7, "{chk:?}");
            assert!(chk.max_hessian_error < 1e-6, "{chk:?}");
        }
    }

    /// `ẋ0 = x1`, `ẋ1 = −p sin x0 + u x0 − 0.1 x1 u²`, with one parameter `p`.
    fn pendulum(x: &[f64], u: &[f64], p: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        f[0] = x[1];
        f[1] = -p[0] * x[0].sin() + u[0] * x[0] - 0.1 * x[1] * u[0] * u[0];
        if let Some(j) = jac {
            j[..4].copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
            j[4] = -p[0] * x[0].cos() + u[0];
            j[5] = -0.1 * u[0] * u[0];
            j[6] = x[0] - 0.2 * x[1] * u[0];
            j[7] = -x[0].sin();
        }
    }

    /// Defects of a nonlinear model with parameter, extras and offsets as an NLP (BFGS mode:
    /// only the Jacobian is checked).
    struct Defects {
        tr: Transcription,
        h: Vec<f64>,
    }

    impl Nlp for Defects {
        fn n(&self) -> usize {
            self.tr.offset() + self.tr.num_variables() + 1
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (
                vec![f64::NEG_INFINITY; self.n()],
                vec![f64::INFINITY; self.n()],
            )
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            let m = self.tr.row_offset() + self.tr.num_defects();
            (vec![0.0; m], vec![0.0; m])
        }
        fn objective(&self, _w: &[f64]) -> f64 {
            0.0
        }
        fn gradient(&self, _w: &[f64], g: &mut [f64]) {
            g.fill(0.0);
        }
        fn constraints(&self, w: &[f64], c: &mut [f64]) {
            let r = self.tr.row_offset();
            c[..r].fill(0.0);
            defects_or_nan(&self.tr, w, &self.h, pendulum, &mut c[r..]);
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.tr.jacobian_structure()
        }
        fn jacobian_values(&self, w: &[f64], vals: &mut [f64]) {
            jacobian_or_nan(&self.tr, w, &self.h, pendulum, vals);
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn hessian_values(&self, _w: &[f64], _s: f64, _l: &[f64], _v: &mut [f64]) {}
        fn has_exact_hessian(&self) -> bool {
            false
        }
    }

    #[test]
    fn nonlinear_defect_jacobians_match_finite_differences() {
        for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
            // Parameter at w[0], block from w[1], defect rows from row 2, extras everywhere.
            let tr = Transcription::new(scheme, 2, 1, 3)
                .with_extras(2, 1)
                .with_parameters(1, 0)
                .with_offset(1)
                .with_row_offset(2);
            let h = vec![0.3, 0.2, 0.25];
            let nlp = Defects {
                tr: tr.clone(),
                h: h.clone(),
            };
            let w: Vec<f64> = (0..nlp.n())
                .map(|i| 0.8 * (1.3 * i as f64 + 0.4).cos())
                .collect();
            let chk = check_derivatives(&nlp, &w, 1e-6);
            assert!(chk.structure_error.is_none(), "{chk:?}");
            assert!(chk.max_jacobian_error < 1e-7, "{scheme:?}: {chk:?}");
            assert_eq!(chk.max_hessian_error, 0.0);
            assert_eq!(
                tr.jacobian_structure().len(),
                3 * tr.jacobian_nnz_per_interval()
            );

            // ∂ζ/∂h by central differences in each h_k.
            let mut dh = vec![0.0; tr.num_defects()];
            tr.defect_h_derivative(&w, &h, &mut pendulum, &mut dh)
                .expect("lengths");
            let eps = 1e-6;
            for k in 0..3 {
                let (mut hp, mut hm) = (h.clone(), h.clone());
                hp[k] += eps;
                hm[k] -= eps;
                let (mut cp, mut cm) = (vec![0.0; tr.num_defects()], vec![0.0; tr.num_defects()]);
                tr.defects(&w, &hp, &mut pendulum, &mut cp)
                    .expect("lengths");
                tr.defects(&w, &hm, &mut pendulum, &mut cm)
                    .expect("lengths");
                for r in 0..2 {
                    let i = k * 2 + r;
                    let fd = (cp[i] - cm[i]) / (2.0 * eps);
                    assert!(
                        (fd - dh[i]).abs() < 1e-7,
                        "{scheme:?} k {k} r {r}: {fd} vs {}",
                        dh[i]
                    );
                }
            }
        }
    }

    #[test]
    fn layout_is_as_documented() {
        let tr = Transcription::new(Scheme::HermiteSimpson, 3, 2, 4)
            .with_extras(1, 2)
            .with_offset(5);
        assert_eq!(tr.node_size(), 6);
        assert_eq!(tr.mid_size(), 4);
        assert_eq!(tr.num_variables(), 5 * 6 + 4 * 4);
        assert_eq!(tr.node_start(0), 5);
        assert_eq!(tr.state(1), 15..18);
        assert_eq!(tr.control(1), 18..20);
        assert_eq!(tr.node_extras(1), 20..21);
        assert_eq!(tr.mid_control(1), 21..23);
        assert_eq!(tr.mid_extras(1), 23..25);
        assert_eq!(tr.node_start(4), 5 + 4 * 10);
        let trap = Transcription::new(Scheme::Trapezoidal, 3, 2, 4).with_extras(1, 2);
        assert_eq!(trap.mid_size(), 0);
        assert_eq!(trap.num_variables(), 30);
        assert_eq!(trap.state(2), 12..15);
        assert!(trap.mid_control(2).is_empty() && trap.mid_extras(2).is_empty());
        // Simpson weights integrate t² on a non-uniform grid exactly.
        let h = [0.1, 0.4, 0.5];
        let (wn, wm) = tr_weights(&h);
        let t = [0.0, 0.1, 0.5, 1.0];
        let tm = [0.05, 0.3, 0.75];
        let integral: f64 = wn.iter().zip(t).map(|(w, t)| w * t * t).sum::<f64>()
            + wm.iter().zip(tm).map(|(w, t)| w * t * t).sum::<f64>();
        assert!((integral - 1.0 / 3.0).abs() < 1e-14);
    }

    fn tr_weights(h: &[f64]) -> (Vec<f64>, Vec<f64>) {
        Transcription::new(Scheme::HermiteSimpson, 1, 1, h.len())
            .quadrature_weights(h)
            .expect("lengths match")
    }

    #[test]
    fn wrong_lengths_are_errors_not_panics() {
        let tr = Transcription::new(Scheme::HermiteSimpson, 2, 1, 3);
        let w = vec![0.0; tr.num_variables()];
        let mut out = vec![0.0; tr.num_defects()];
        assert!(tr
            .defects(&w[1..], &[0.1; 3], &mut double_integrator, &mut out)
            .is_err());
        assert!(tr
            .defects(&w, &[0.1; 2], &mut double_integrator, &mut out)
            .is_err());
        assert!(tr
            .defects(&w, &[0.1; 3], &mut double_integrator, &mut out[1..])
            .is_err());
        let mut vals = vec![0.0; 5];
        assert!(tr
            .jacobian_values(&w, &[0.1; 3], &mut double_integrator, &mut vals)
            .is_err());
        assert!(tr.quadrature_weights(&[0.1]).is_err());
        let mut xm = [0.0; 2];
        hermite_simpson_midpoint(
            &[0.0, 1.0],
            &[1.0, 1.0],
            &[1.0, 0.0],
            &[0.0, 0.0],
            0.8,
            &mut xm,
        );
        assert!((xm[0] - 0.6).abs() < 1e-15 && (xm[1] - 1.0).abs() < 1e-15);
    }
}
