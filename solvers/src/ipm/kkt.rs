//! The primal–dual augmented system, its factorisation and the inertia correction.
//!
//! The search direction solves
//!
//! ```text
//!     [ W + Σ + δ_w I    J̃ᵀ    ] [ Δy ]     [ ∇φ_μ − J̃ᵀλ ]
//!     [ J̃               −δ_c I ] [ −Δλ ] = − [ c(x) − s̃   ]
//! ```
//!
//! with `W = ∇²ₓₓL` (zero on the slacks, which stay in the system), `J̃ = [J, −I_s]` and
//! `Σ = Z_L (Y − L)⁻¹ + Z_U (U − Y)⁻¹`. The upper-triangular CSC pattern is assembled once
//! per solve; each iteration only refills values and refactors numerically with QDLDL (no
//! pivoting), so by Sylvester's law of inertia the signs of `D` are the inertia of the
//! matrix.
//!
//! Ordering and regularisation: plain AMD, computed once with the symbolic analysis. AMD
//! eliminates most constraint rows before their variables, where a row's pivot is a
//! structural zero; so once a factorisation meets a zero (or non-finite) pivot, this and every
//! later factorisation of the solve adds a static regularisation, `+ε` on the primal
//! diagonal and `−ε` on the rows ([`STATIC_REGULARIZATION`], the quasi-definite form that
//! factorises without pivoting), and every solve is refined iteratively against the matrix
//! without it (up to [`REFINEMENT_STEPS`] steps, stopping at a relative residual of
//! [`REFINEMENT_TOL`] or when the residual stops falling). For a matrix with the wanted inertia
//! and no eigenvalue near `±ε` the regularised matrix has the same inertia. Measured on the
//! benchmark NLP (ref_T1.5, trap, N = 40, dimension 2416): `L` has 31 113 entries in AMD order
//! against 250 661 when each zero-diagonal node was delayed until after a neighbour (the
//! previous ordering), and the solve's CPU time fell from 2.1 s to 0.26 s.
//!
//! Inertia correction (Algorithm IC of the paper): want `(n_y, m, 0)`. First `δ_w = δ_c = 0`;
//! if the inertia is wrong, the matrix counts as singular when the factorisation hit a zero
//! pivot, `D` is not finite, or there are fewer than `m` negative pivots; then
//! `δ_c = δ̄_c μ^κ_c`. (A rank-deficient `J̃` alone no longer triggers it: the static `−ε` on
//! the rows already acts as a Jacobian regularisation of that size, and refinement cannot go
//! below it.) `δ_w` starts at `δ̄_w⁰`
//! (or `max(δ_w^min, κ_w⁻ δ_w^last)`) and grows by `κ̄_w⁺` (first time) or `κ_w⁺` until the
//! inertia is right, failing beyond `δ_w^max`.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};

use super::problem::{norm_inf, Problem, Target};
use super::settings::Settings;
use crate::error::FactorisationError;

/// Static regularisation `ε` added to the primal diagonal and subtracted on the rows at every
/// factorisation (see the module documentation).
pub const STATIC_REGULARIZATION: f64 = 1e-8;
/// Most iterative-refinement steps per solve.
pub const REFINEMENT_STEPS: usize = 10;
/// Refinement stops at `‖b − K x‖∞ ≤ REFINEMENT_TOL · max(1, ‖b‖∞)`.
pub const REFINEMENT_TOL: f64 = 1e-14;

/// The KKT matrix with its fixed pattern and factorisation.
pub(super) struct Kkt {
    ny: usize,
    mk: usize,
    /// Values in CSC order (without `δ_w`, `δ_c`).
    base: Vec<f64>,
    /// CSC position of each Hessian triplet (`None` if it touches a fixed variable).
    hess_pos: Vec<Option<usize>>,
    /// CSC position of each Jacobian triplet (`None` for a dropped row or a fixed column).
    jac_pos: Vec<Option<usize>>,
    /// CSC position of the `−1` of each kept row's slack.
    slack_pos: Vec<Option<usize>>,
    /// CSC position of each diagonal entry.
    diag_pos: Vec<usize>,
    fixed: Vec<bool>,
    ldl: QDLDLFactorisation<f64>,
    all: Vec<usize>,
    /// Upper-triangular CSC pattern (for products with the unregularised matrix).
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// Values of the matrix last factorised, with `δ_w`, `δ_c` but without the static
    /// regularisation.
    vals: Vec<f64>,
    /// Whether the static regularisation is on (from the first factorisation that needed it).
    regularized: bool,
    /// `δ_w^last` of Algorithm IC.
    delta_w_last: f64,
}

/// Perturbations of a successful factorisation.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Correction {
    pub delta_w: f64,
    pub delta_c: f64,
    pub factorizations: usize,
}

/// Outcome of one numeric factorisation.
enum Inertia {
    Correct,
    Wrong { singular: bool },
}

impl Kkt {
    /// Pattern assembly and symbolic analysis (ordering) for `prob`.
    pub fn new(prob: &Problem) -> Result<Self, FactorisationError> {
        let (ny, mk) = (prob.ny, prob.mk());
        let dim = ny + mk;
        let mut entries: Vec<(usize, usize)> = Vec::new();
        let hess_idx: Vec<Option<usize>> = prob
            .hess
            .iter()
            .map(|&(i, j)| {
                if prob.fixed[i] || prob.fixed[j] {
                    return None;
                }
                entries.push((i.min(j), i.max(j)));
                Some(entries.len() - 1)
            })
            .collect();
        let jac_idx: Vec<Option<usize>> = prob
            .jac
            .iter()
            .map(|&(i, j)| {
                let r = prob.kept[i]?;
                if prob.fixed[j] {
                    return None;
                }
                entries.push((j, ny + r));
                Some(entries.len() - 1)
            })
            .collect();
        let slack_idx: Vec<Option<usize>> = prob
            .target
            .iter()
            .enumerate()
            .map(|(r, t)| match *t {
                Target::Slack(k) => {
                    entries.push((k, ny + r));
                    Some(entries.len() - 1)
                }
                Target::Value(_) => None,
            })
            .collect();
        let diag_start = entries.len();
        entries.extend((0..dim).map(|k| (k, k)));
        let (colptr, rowval, map) = assemble(dim, &entries);
        let pos = |idx: Option<usize>| idx.map(|k| map[k]);

        let nnz = rowval.len();
        let ones = CscMatrix::new(dim, dim, colptr.clone(), rowval.clone(), vec![1.0; nnz]);
        // Symbolic analysis once: AMD ordering and the pattern of L.
        let ldl = QDLDLFactorisation::new(
            &ones,
            Some(QDLDLSettings {
                logical: true,
                regularize_enable: false,
                ..QDLDLSettings::default()
            }),
        )
        .map_err(|e| FactorisationError::Kkt(e.to_string()))?;
        Ok(Self {
            ny,
            mk,
            base: vec![0.0; nnz],
            hess_pos: hess_idx.into_iter().map(pos).collect(),
            jac_pos: jac_idx.into_iter().map(pos).collect(),
            slack_pos: slack_idx.into_iter().map(pos).collect(),
            diag_pos: (0..dim).map(|k| map[diag_start + k]).collect(),
            fixed: prob.fixed.clone(),
            ldl,
            all: (0..nnz).collect(),
            colptr,
            rowval,
            vals: vec![0.0; nnz],
            regularized: false,
            delta_w_last: 0.0,
        })
    }

    /// Sets the unperturbed values: Hessian values `hv` (`None`: `W = 0`), Jacobian values
    /// `jv` and the primal diagonal `diag` (`Σ`, or `1` for a least-squares system). Fixed
    /// variables get an identity row.
    pub fn set_values(&mut self, hv: Option<&[f64]>, jv: &[f64], diag: &[f64]) {
        self.base.fill(0.0);
        if let Some(hv) = hv {
            for (p, v) in self.hess_pos.iter().zip(hv) {
                if let Some(p) = *p {
                    self.base[p] += v;
                }
            }
        }
        for (p, v) in self.jac_pos.iter().zip(jv) {
            if let Some(p) = *p {
                self.base[p] += v;
            }
        }
        for p in self.slack_pos.iter().flatten() {
            self.base[*p] = -1.0;
        }
        for (k, &d) in diag.iter().enumerate() {
            self.base[self.diag_pos[k]] += if self.fixed[k] { 1.0 } else { d };
        }
    }

    /// One numeric factorisation with perturbations `δ_w`, `δ_c`.
    fn factor(&mut self, delta_w: f64, delta_c: f64) -> Inertia {
        let mut vals = self.base.clone();
        for k in 0..self.ny {
            if !self.fixed[k] {
                vals[self.diag_pos[k]] += delta_w;
            }
        }
        for r in 0..self.mk {
            vals[self.diag_pos[self.ny + r]] -= delta_c;
        }
        self.vals.copy_from_slice(&vals);
        if !self.refactor(&mut vals) {
            return Inertia::Wrong { singular: true };
        }
        let positive = self.ldl.positive_inertia();
        if positive == self.ny {
            Inertia::Correct
        } else {
            Inertia::Wrong {
                singular: self.ny + self.mk - positive < self.mk,
            }
        }
    }

    /// Refactors `vals` (the matrix without static regularisation), with the static
    /// regularisation once one factorisation of this solve has needed it (a zero or non-finite
    /// pivot without it); whether the factorisation is usable.
    fn refactor(&mut self, vals: &mut [f64]) -> bool {
        let usable = |ldl: &mut QDLDLFactorisation<f64>, vals: &[f64], all: &[usize]| {
            ldl.update_values(all, vals);
            ldl.refactor().is_ok() && ldl.D.iter().all(|d| d.is_finite() && *d != 0.0)
        };
        if !self.regularized {
            if usable(&mut self.ldl, vals, &self.all) {
                return true;
            }
            self.regularized = true;
        }
        for k in 0..self.ny {
            vals[self.diag_pos[k]] += STATIC_REGULARIZATION;
        }
        for r in 0..self.mk {
            vals[self.diag_pos[self.ny + r]] -= STATIC_REGULARIZATION;
        }
        usable(&mut self.ldl, vals, &self.all)
    }

    /// Factorises with Algorithm IC (see the module documentation); `None` if `δ_w` exceeds
    /// its maximum.
    pub fn factor_with_correction(&mut self, mu: f64, s: &Settings) -> Option<Correction> {
        let mut count = 1;
        let singular = match self.factor(0.0, 0.0) {
            Inertia::Correct => {
                return Some(Correction {
                    factorizations: 1,
                    ..Correction::default()
                })
            }
            Inertia::Wrong { singular } => singular,
        };
        let delta_c = if singular {
            s.jacobian_regularization_value * mu.powf(s.jacobian_regularization_exponent)
        } else {
            0.0
        };
        let mut delta_w = if self.delta_w_last == 0.0 {
            s.first_hessian_perturbation
        } else {
            (s.perturb_dec_fact * self.delta_w_last).max(s.min_hessian_perturbation)
        };
        loop {
            count += 1;
            if let Inertia::Correct = self.factor(delta_w, delta_c) {
                self.delta_w_last = delta_w;
                return Some(Correction {
                    delta_w,
                    delta_c,
                    factorizations: count,
                });
            }
            delta_w *= if self.delta_w_last == 0.0 {
                s.perturb_inc_fact_first
            } else {
                s.perturb_inc_fact
            };
            if delta_w > s.max_hessian_perturbation {
                return None;
            }
        }
    }

    /// Factorises the least-squares system `[[I, J̃ᵀ], [J̃, −δ I]]` (values set with `W = 0`
    /// and a unit diagonal), trying `δ = 0` and then a few small `δ` for a singular `J̃`.
    pub fn factor_least_squares(&mut self) -> bool {
        [0.0, 1e-12, 1e-8, 1e-4]
            .into_iter()
            .any(|dc| matches!(self.factor(0.0, dc), Inertia::Correct))
    }

    /// Solves `K x = rhs` in place with the current factorisation of the regularised matrix,
    /// refined against `K` itself (see the module documentation); `false` if the solution is
    /// not finite.
    pub fn solve(&mut self, rhs: &mut [f64]) -> bool {
        let b = rhs.to_vec();
        let tol = REFINEMENT_TOL * norm_inf(&b).max(1.0);
        self.ldl.solve(rhs);
        let mut best = f64::INFINITY;
        for _ in 0..REFINEMENT_STEPS {
            let mut r = b.clone();
            self.subtract_product(rhs, &mut r);
            let res = norm_inf(&r);
            // Stop when accurate, or when refinement no longer helps (NaN stops too).
            if !(res > tol && res < 0.5 * best) {
                break;
            }
            best = res;
            self.ldl.solve(&mut r);
            for (x, d) in rhs.iter_mut().zip(&r) {
                *x += d;
            }
        }
        rhs.iter().all(|v| v.is_finite())
    }

    /// `r −= K x` with the unregularised matrix of the last factorisation.
    fn subtract_product(&self, x: &[f64], r: &mut [f64]) {
        for c in 0..x.len() {
            for p in self.colptr[c]..self.colptr[c + 1] {
                let (i, v) = (self.rowval[p], self.vals[p]);
                r[i] -= v * x[c];
                if i != c {
                    r[c] -= v * x[i];
                }
            }
        }
    }
}

/// Assembles `(row, column)` entries into a CSC pattern; returns `(colptr, rowval, map)` with
/// `map[k]` the position of entry `k` (duplicates share a position).
fn assemble(ncols: usize, entries: &[(usize, usize)]) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..entries.len()).collect();
    order.sort_by_key(|&k| (entries[k].1, entries[k].0));
    let mut colptr = vec![0usize; ncols + 1];
    let mut rowval = Vec::with_capacity(entries.len());
    let mut map = vec![0usize; entries.len()];
    let mut last = None;
    for &k in &order {
        if last != Some(entries[k]) {
            rowval.push(entries[k].0);
            colptr[entries[k].1 + 1] += 1;
            last = Some(entries[k]);
        }
        map[k] = rowval.len() - 1;
    }
    for c in 0..ncols {
        colptr[c + 1] += colptr[c];
    }
    (colptr, rowval, map)
}
