//! The Hessian block of the stabilised QP and its convexification.
//!
//! The QP needs a positive semidefinite `P`. Its block over the step `d` is
//!
//! ```text
//!     P_d = H + ρ J_Eᵀ J_E + δ I,        ρ = 1/μ,
//! ```
//!
//! where `H` is the exact Lagrangian Hessian at `(x, λ)` (or a damped BFGS matrix) and the
//! `ρ J_EᵀJ_E` term comes from eliminating the stabilised equality rows (see `sqp/qp.rs`). It
//! is the Hessian of an augmented Lagrangian, positive definite for large enough `ρ` wherever
//! `H` is positive definite on the null space of the equality Jacobian. When the sparse `LDLᵀ`
//! test (QDLDL with AMD ordering and no pivoting, an exact inertia test) fails, `δ` grows from
//! [`Settings::regularization_min`] (or a third of the last successful `δ`) by ×10 until it
//! passes.
//!
//! BFGS mode keeps a dense Powell-damped BFGS matrix (0.2/0.8 damping, Shanno–Phua scaling of
//! the initial identity), which is positive definite by construction.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};
use nalgebra::{DMatrix, DVector};

use super::problem::{all_finite, assemble, csc_index, Problem, RowType};
use super::settings::{Convexification, Settings, Status};
use crate::error::FactorisationError;
use crate::nlp::Nlp;

/// The `J_iᵀJ_i` contribution of one equality row to `P_d`.
struct RowProduct {
    /// Jacobian triplets of the row.
    triplets: Vec<usize>,
    /// Unique columns of the row.
    cols: Vec<usize>,
    /// For each Jacobian triplet of the row, its position in `cols`.
    slot: Vec<usize>,
    /// For each pair `a ≤ b` of `cols` (row-major over `a`), the position in `P_d`.
    pair_pos: Vec<usize>,
}

/// One nonconvex block of the Hessian ([`Nlp::hessian_blocks`]) and where it lands in `P_d`.
struct Block {
    /// Its variables.
    vars: Vec<usize>,
    /// For each pair `a ≤ b` (row-major over `a`), the position of `(vars[a], vars[b])` in
    /// `P_d`.
    pos: Vec<usize>,
    /// Current values, full row-major.
    values: Vec<f64>,
}

/// Hessian model: the pattern of `P_d` and how to fill it.
pub(super) struct HessianModel {
    pub p_colptr: Vec<usize>,
    pub p_rowval: Vec<usize>,
    /// Position of each NLP Hessian triplet in `P_d` (exact mode).
    hess_map: Vec<usize>,
    /// Position of each diagonal entry.
    pub diag_map: Vec<usize>,
    products: Vec<RowProduct>,
    /// Nonconvex blocks (empty unless the NLP declares them).
    blocks: Vec<Block>,
    /// Sparse `LDLᵀ` used as a positive-definiteness test.
    ldl: Option<QDLDLFactorisation<f64>>,
    /// Dense BFGS matrix (BFGS mode).
    bfgs: Option<DMatrix<f64>>,
    bfgs_scaled: bool,
    last_delta: f64,
    /// Raw Hessian values of the current iterate (exact mode), in the NLP's triplet order.
    pub raw: Vec<f64>,
}

/// A convexified `P_d` for one QP.
pub(super) struct Convexified {
    /// Values in the pattern of [`HessianModel`].
    pub p_vals: Vec<f64>,
    /// `δ` added to the diagonal.
    pub delta: f64,
}

impl HessianModel {
    pub fn new(prob: &Problem) -> Result<Self, FactorisationError> {
        let n = prob.n;
        let mut entries: Vec<(usize, usize)> = Vec::new();
        if prob.exact {
            for &(r, c) in &prob.hess {
                entries.push((r.min(c), r.max(c)));
            }
        } else {
            for j in 0..n {
                for i in 0..j {
                    entries.push((i, j));
                }
            }
        }
        let n_hess = entries.len();
        let mut row_cols = Vec::new();
        for i in 0..prob.m {
            if prob.row_type[i] != RowType::Eq {
                continue;
            }
            let mut cols: Vec<usize> = prob.row_entries[i].iter().map(|&k| prob.jac[k].1).collect();
            cols.sort_unstable();
            cols.dedup();
            for (a, &ca) in cols.iter().enumerate() {
                for &cb in &cols[a..] {
                    entries.push((ca, cb));
                }
            }
            row_cols.push((i, cols));
        }
        for block in &prob.blocks {
            for (a, &ia) in block.iter().enumerate() {
                for &ib in &block[a..] {
                    entries.push((ia.min(ib), ia.max(ib)));
                }
            }
        }
        for j in 0..n {
            entries.push((j, j));
        }
        let (p_colptr, p_rowval, map) = assemble(n, &entries);
        let hess_map = map[..n_hess].to_vec();
        let diag_map = (0..n)
            .map(|j| csc_index(&p_colptr, &p_rowval, j, j).unwrap_or(0))
            .collect();
        let products = row_cols
            .into_iter()
            .map(|(row, cols)| {
                let slot = prob.row_entries[row]
                    .iter()
                    .map(|&k| cols.binary_search(&prob.jac[k].1).unwrap_or(0))
                    .collect();
                let mut pair_pos = Vec::new();
                for (a, &ca) in cols.iter().enumerate() {
                    for &cb in &cols[a..] {
                        pair_pos.push(csc_index(&p_colptr, &p_rowval, ca, cb).unwrap_or(0));
                    }
                }
                RowProduct {
                    triplets: prob.row_entries[row].clone(),
                    cols,
                    slot,
                    pair_pos,
                }
            })
            .collect();
        let blocks = prob
            .blocks
            .iter()
            .map(|vars| {
                let mut pos = Vec::new();
                for (a, &ia) in vars.iter().enumerate() {
                    for &ib in &vars[a..] {
                        pos.push(
                            csc_index(&p_colptr, &p_rowval, ia.min(ib), ia.max(ib)).unwrap_or(0),
                        );
                    }
                }
                Block {
                    vars: vars.clone(),
                    pos,
                    values: vec![0.0; vars.len() * vars.len()],
                }
            })
            .collect();
        let mut model = Self {
            p_colptr,
            p_rowval,
            hess_map,
            diag_map,
            products,
            blocks,
            ldl: None,
            bfgs: None,
            bfgs_scaled: false,
            last_delta: 0.0,
            raw: vec![0.0; prob.hess.len()],
        };
        if n > 0 {
            let mut vals = vec![0.0; model.p_rowval.len()];
            for &k in &model.diag_map {
                vals[k] = 1.0;
            }
            let mat = CscMatrix::new(n, n, model.p_colptr.clone(), model.p_rowval.clone(), vals);
            let opts = QDLDLSettings {
                regularize_enable: false,
                ..QDLDLSettings::default()
            };
            model.ldl = Some(
                QDLDLFactorisation::new(&mat, Some(opts))
                    .map_err(|e| FactorisationError::Ldl(e.to_string()))?,
            );
        }
        if !prob.exact {
            model.bfgs = Some(DMatrix::identity(n, n));
        }
        Ok(model)
    }

    pub fn nnz(&self) -> usize {
        self.p_rowval.len()
    }

    pub fn is_bfgs(&self) -> bool {
        self.bfgs.is_some()
    }

    /// Evaluates the Lagrangian Hessian at `(x, λ)` (exact mode) into [`Self::raw`].
    pub fn evaluate<P: Nlp + ?Sized>(
        &mut self,
        nlp: &P,
        x: &[f64],
        lambda: &[f64],
    ) -> Result<(), Status> {
        if self.bfgs.is_some() {
            return Ok(());
        }
        let weights: Vec<f64> = lambda.iter().map(|l| -l).collect();
        nlp.hessian_values(x, 1.0, &weights, &mut self.raw);
        if !self.blocks.is_empty() {
            let mut values: Vec<Vec<f64>> = self
                .blocks
                .iter_mut()
                .map(|b| std::mem::take(&mut b.values))
                .collect();
            nlp.hessian_block_values(x, 1.0, &weights, &mut values);
            for (b, v) in self.blocks.iter_mut().zip(values) {
                b.values = v;
            }
        }
        let blocks_finite = self.blocks.iter().all(|b| all_finite(&b.values));
        if all_finite(&self.raw) && blocks_finite {
            Ok(())
        } else {
            Err(Status::NonFinite)
        }
    }

    /// Adds to `vals` the modification that makes every block positive semidefinite:
    /// `V diag(λ̃ − λ) Vᵀ` with `λ̃ = floor·max|λ|` for the eigenvalues below that floor
    /// (eigenvalue clipping: the block keeps its positive curvature and loses the negative).
    fn add_block_corrections(&self, floor: f64, vals: &mut [f64]) {
        for b in &self.blocks {
            let k = b.vars.len();
            let eig = DMatrix::from_row_slice(k, k, &b.values).symmetric_eigen();
            let scale = eig.eigenvalues.iter().fold(0.0f64, |m, l| m.max(l.abs()));
            let min = floor * scale;
            let shifts: Vec<(usize, f64)> = eig
                .eigenvalues
                .iter()
                .enumerate()
                .filter(|&(_, &l)| l < min)
                .map(|(i, &l)| (i, min - l))
                .collect();
            if shifts.is_empty() {
                continue;
            }
            let v = &eig.eigenvectors;
            let mut idx = 0;
            for a in 0..k {
                for c in a..k {
                    let corr: f64 = shifts.iter().map(|&(i, s)| s * v[(a, i)] * v[(c, i)]).sum();
                    vals[b.pos[idx]] += corr;
                    idx += 1;
                }
            }
        }
    }

    /// `H` (exact or BFGS) as values of the `P_d` pattern.
    pub fn base_values(&self) -> Vec<f64> {
        let mut vals = vec![0.0; self.nnz()];
        if let Some(b) = &self.bfgs {
            for j in 0..b.ncols() {
                for i in 0..=j {
                    if let Some(k) = csc_index(&self.p_colptr, &self.p_rowval, i, j) {
                        vals[k] = b[(i, j)];
                    }
                }
            }
        } else {
            for (&k, v) in self.hess_map.iter().zip(&self.raw) {
                vals[k] += v;
            }
        }
        vals
    }

    /// Upper-triangular triplets `(row, col, value)` of `H` (for the Newton–KKT system).
    pub fn triplets(&self, prob: &Problem) -> Vec<(usize, usize, f64)> {
        if let Some(b) = &self.bfgs {
            let mut out = Vec::new();
            for j in 0..b.ncols() {
                for i in 0..=j {
                    out.push((i, j, b[(i, j)]));
                }
            }
            out
        } else {
            prob.hess
                .iter()
                .zip(&self.raw)
                .map(|(&(r, c), &v)| (r.min(c), r.max(c), v))
                .collect()
        }
    }

    /// Adds `ρ Σ_E ∇c_i∇c_iᵀ` to `vals`.
    pub fn add_equality_products(&self, jv: &[f64], rho: f64, vals: &mut [f64]) {
        for p in &self.products {
            let mut g = vec![0.0; p.cols.len()];
            for (&k, &s) in p.triplets.iter().zip(&p.slot) {
                g[s] += jv[k];
            }
            let mut idx = 0;
            for a in 0..g.len() {
                for b in a..g.len() {
                    vals[p.pair_pos[idx]] += rho * g[a] * g[b];
                    idx += 1;
                }
            }
        }
    }

    /// Positive-definite `P_d = H + ρ J_EᵀJ_E + δI` with `δ ≥ delta_floor` (the proximal
    /// term of the globalisation).
    pub fn convexify(
        &mut self,
        jv: &[f64],
        rho: f64,
        delta_floor: f64,
        settings: &Settings,
    ) -> Result<Convexified, Status> {
        let mut base = self.base_values();
        self.add_equality_products(jv, rho, &mut base);
        if delta_floor > 0.0 {
            for &k in &self.diag_map {
                base[k] += delta_floor;
            }
        }
        if settings.convexification == Convexification::Blocks
            && !self.blocks.is_empty()
            && self.bfgs.is_none()
        {
            // PSD blocks + PSD remainder + ρJ_EᵀJ_E + δ_p I: positive semidefinite as built.
            self.add_block_corrections(settings.block_eigenvalue_floor, &mut base);
            return Ok(Convexified {
                p_vals: base,
                delta: delta_floor,
            });
        }
        if self.bfgs.is_some() || self.is_positive_definite(&base) {
            self.last_delta = 0.0;
            return Ok(Convexified {
                p_vals: base,
                delta: delta_floor,
            });
        }
        let mut delta = if self.last_delta > 0.0 {
            (self.last_delta / 3.0).max(settings.regularization_min)
        } else {
            settings.regularization_min
        };
        while delta <= settings.regularization_max {
            let mut vals = base.clone();
            for &k in &self.diag_map {
                vals[k] += delta;
            }
            if self.is_positive_definite(&vals) {
                self.last_delta = delta;
                return Ok(Convexified {
                    p_vals: vals,
                    delta: delta + delta_floor,
                });
            }
            delta *= 10.0;
        }
        Err(Status::QpFailed(format!(
            "Hessian not positive definite with δ = {}",
            settings.regularization_max
        )))
    }

    /// `true` if the matrix with values `vals` (pattern of `P_d`) is positive definite.
    fn is_positive_definite(&mut self, vals: &[f64]) -> bool {
        let n = self.diag_map.len();
        let Some(ldl) = self.ldl.as_mut() else {
            return true;
        };
        let idx: Vec<usize> = (0..vals.len()).collect();
        ldl.update_values(&idx, vals);
        ldl.refactor().is_ok() && ldl.positive_inertia() == n && all_finite(&ldl.D)
    }

    /// Damped BFGS update with step `s` and Lagrangian-gradient difference `y`.
    pub fn bfgs_update(&mut self, s: &[f64], y: &[f64]) {
        let scaled = self.bfgs_scaled;
        let Some(b) = self.bfgs.as_mut() else {
            return;
        };
        let s = DVector::from_column_slice(s);
        let mut y = DVector::from_column_slice(y);
        let ss = s.dot(&s);
        if !(ss.is_finite() && ss > 0.0) {
            return;
        }
        let sy = s.dot(&y);
        if !scaled && sy > 0.0 {
            let scale = y.dot(&y) / sy;
            if scale.is_finite() && scale > 0.0 {
                *b = DMatrix::identity(b.nrows(), b.ncols()) * scale;
            }
            self.bfgs_scaled = true;
        }
        let bs = &*b * &s;
        let sbs = s.dot(&bs);
        if !(sbs.is_finite() && sbs > 0.0) {
            return;
        }
        let sy = s.dot(&y);
        if sy < 0.2 * sbs {
            let theta = 0.8 * sbs / (sbs - sy);
            y = &y * theta + &bs * (1.0 - theta);
        }
        let sr = s.dot(&y);
        if !(sr.is_finite() && sr > 0.0) {
            return;
        }
        let updated = &*b - (&bs * bs.transpose()) / sbs + (&y * y.transpose()) / sr;
        if updated.iter().all(|v| v.is_finite()) {
            *b = updated;
        } else {
            *b = DMatrix::identity(b.nrows(), b.ncols());
            self.bfgs_scaled = false;
        }
    }
}
