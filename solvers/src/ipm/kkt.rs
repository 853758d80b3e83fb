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
//! Ordering: AMD, then every node whose diagonal is structurally zero (a constraint row, or
//! a free variable with no Hessian diagonal entry) is delayed until right after the first of
//! its neighbours, so that its pivot has received a nonzero update (`−a²/d`) and is not an
//! exact zero by construction. The ordering is computed once with the symbolic analysis.
//!
//! Inertia correction (Algorithm IC of the paper): want `(n_y, m, 0)`. First `δ_w = δ_c = 0`;
//! if the inertia is wrong, the matrix counts as singular when the factorisation hit a zero
//! pivot, `D` is not finite, or there are fewer than `m` negative pivots (with `δ_c = 0` that
//! happens only for a rank-deficient `J̃`); then `δ_c = δ̄_c μ^κ_c`. `δ_w` starts at `δ̄_w⁰`
//! (or `max(δ_w^min, κ_w⁻ δ_w^last)`) and grows by `κ̄_w⁺` (first time) or `κ_w⁺` until the
//! inertia is right, failing beyond `δ_w^max`.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};

use super::problem::{Problem, Target};
use super::settings::Settings;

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
    pub fn new(prob: &Problem) -> Result<Self, String> {
        let (ny, mk) = (prob.ny, prob.mk());
        let dim = ny + mk;
        let mut entries: Vec<(usize, usize)> = Vec::new();
        let mut hess_diag = vec![false; ny];
        let hess_idx: Vec<Option<usize>> = prob
            .hess
            .iter()
            .map(|&(i, j)| {
                if prob.fixed[i] || prob.fixed[j] {
                    return None;
                }
                if i == j {
                    hess_diag[i] = true;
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

        // Structurally zero diagonals: constraint rows and unbounded variables without a
        // Hessian diagonal entry.
        let zero_diag: Vec<bool> = (0..dim)
            .map(|k| {
                k >= ny
                    || (!prob.fixed[k]
                        && !hess_diag[k]
                        && !prob.lower[k].is_finite()
                        && !prob.upper[k].is_finite())
            })
            .collect();
        let nnz = rowval.len();
        let ones = CscMatrix::new(dim, dim, colptr.clone(), rowval.clone(), vec![1.0; nnz]);
        let symbolic = |perm: Option<Vec<usize>>| {
            QDLDLFactorisation::new(
                &ones,
                Some(QDLDLSettings {
                    perm,
                    logical: true,
                    regularize_enable: false,
                    ..QDLDLSettings::default()
                }),
            )
            .map_err(|e| format!("KKT symbolic analysis: {e}"))
        };
        let amd = symbolic(None)?.perm;
        let perm = delay_zero_diagonals(&amd, &zero_diag, &colptr, &rowval);
        let ldl = symbolic(Some(perm))?;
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
        self.ldl.update_values(&self.all, &vals);
        if self.ldl.refactor().is_err() || !self.ldl.D.iter().all(|d| d.is_finite()) {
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

    /// Solves with the current factorisation in place; `false` if the solution is not
    /// finite.
    pub fn solve(&mut self, rhs: &mut [f64]) -> bool {
        self.ldl.solve(rhs);
        rhs.iter().all(|v| v.is_finite())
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

/// The elimination order `amd` with every structurally-zero-diagonal node moved to right
/// after its first eliminated neighbour (cascading: a delayed node, once placed, releases
/// its delayed neighbours). Nodes without neighbours go last.
fn delay_zero_diagonals(
    amd: &[usize],
    zero_diag: &[bool],
    colptr: &[usize],
    rowval: &[usize],
) -> Vec<usize> {
    let dim = amd.len();
    let mut adjacency = vec![Vec::new(); dim];
    for c in 0..dim {
        for &r in &rowval[colptr[c]..colptr[c + 1]] {
            if r != c {
                adjacency[r].push(c);
                adjacency[c].push(r);
            }
        }
    }
    let mut placed = vec![false; dim];
    let mut order = Vec::with_capacity(dim);
    let mut queue = Vec::new();
    for &k in amd {
        if placed[k] || (zero_diag[k] && !adjacency[k].iter().any(|&j| placed[j])) {
            continue;
        }
        queue.push(k);
        while let Some(v) = queue.pop() {
            if placed[v] {
                continue;
            }
            placed[v] = true;
            order.push(v);
            queue.extend(
                adjacency[v]
                    .iter()
                    .copied()
                    .filter(|&j| zero_diag[j] && !placed[j]),
            );
        }
    }
    order.extend((0..dim).filter(|&k| !placed[k]));
    order
}
