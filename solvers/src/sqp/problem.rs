//! The validated problem data: bounds normalised, row kinds classified, derivative patterns
//! checked once, and the small sparse operations every part of the solver needs.

use super::settings::Settings;
use crate::error::Error;
use crate::nlp::{bounds_valid, check_pattern, check_start, read_bounds, Nlp, ProblemError};

/// Kind of a constraint row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum RowType {
    /// Both sides infinite: ignored.
    Free,
    /// `lo == hi`.
    Eq,
    /// Lower side only.
    Lo,
    /// Upper side only.
    Up,
    /// Both sides finite and different.
    Range,
}

impl RowType {
    /// One- or two-sided inequality.
    pub(super) fn is_inequality(self) -> bool {
        matches!(self, RowType::Lo | RowType::Up | RowType::Range)
    }
}

/// Validated problem data.
pub(super) struct Problem {
    pub n: usize,
    pub m: usize,
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub cl: Vec<f64>,
    pub cu: Vec<f64>,
    pub row_type: Vec<RowType>,
    /// Jacobian pattern `(row, column)`.
    pub jac: Vec<(usize, usize)>,
    /// Jacobian triplets of each row.
    pub row_entries: Vec<Vec<usize>>,
    /// Lagrangian-Hessian pattern (exact mode).
    pub hess: Vec<(usize, usize)>,
    /// Variable sets of the Hessian's nonconvex blocks ([`Nlp::hessian_blocks`]; exact mode,
    /// may be empty).
    pub blocks: Vec<Vec<usize>>,
    /// Exact Hessian (else BFGS).
    pub exact: bool,
}

impl Problem {
    pub fn is_fixed(&self, j: usize) -> bool {
        self.xl[j] == self.xu[j]
    }

    /// Violation of row `i` at value `ci` (NaN counts as infinite).
    pub fn row_violation(&self, i: usize, ci: f64) -> f64 {
        let (lo, hi) = (self.cl[i], self.cu[i]);
        let v = match self.row_type[i] {
            RowType::Free => 0.0,
            RowType::Eq => (ci - lo).abs(),
            RowType::Lo => (lo - ci).max(0.0),
            RowType::Up => (ci - hi).max(0.0),
            RowType::Range => (lo - ci).max(ci - hi).max(0.0),
        };
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    }

    /// ℓ1 and max-norm violation of constraint values `c`.
    pub fn violation(&self, c: &[f64]) -> (f64, f64) {
        let mut l1 = 0.0;
        let mut linf: f64 = 0.0;
        for (i, &ci) in c.iter().enumerate().take(self.m) {
            let v = self.row_violation(i, ci);
            l1 += v;
            linf = linf.max(v);
        }
        (l1, linf)
    }

    /// `J d` for Jacobian values `jv`.
    pub fn jac_times(&self, jv: &[f64], d: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        for (&(r, c), v) in self.jac.iter().zip(jv) {
            out[r] += v * d[c];
        }
        out
    }

    /// `Jᵀ λ` for Jacobian values `jv`.
    pub fn jac_transpose_times(&self, jv: &[f64], lambda: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        for (&(r, c), v) in self.jac.iter().zip(jv) {
            out[c] += v * lambda[r];
        }
        out
    }

    /// The side value that row `i` is attached to by the sign of its multiplier (equalities:
    /// `lo`), or `None` for a free row.
    pub fn attached_side(&self, i: usize, lambda: f64) -> Option<f64> {
        match self.row_type[i] {
            RowType::Free => None,
            RowType::Eq | RowType::Lo => Some(self.cl[i]),
            RowType::Up => Some(self.cu[i]),
            RowType::Range => Some(if lambda >= 0.0 {
                self.cl[i]
            } else {
                self.cu[i]
            }),
        }
    }
}

pub(super) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}

pub(super) fn nan_to_inf(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|a| a.is_finite())
}

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Assembles `(row, column)` entries into a CSC pattern; returns `(colptr, rowval, map)` with
/// `map[k]` the position of entry `k` (duplicates share a position).
pub(super) fn assemble(
    ncols: usize,
    entries: &[(usize, usize)],
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..entries.len()).collect();
    order.sort_by_key(|&k| (entries[k].1, entries[k].0));
    let mut colptr = vec![0usize; ncols + 1];
    let mut rowval = Vec::with_capacity(entries.len());
    let mut map = vec![0usize; entries.len()];
    let mut last: Option<(usize, usize)> = None;
    for &k in &order {
        let (r, c) = entries[k];
        if last != Some((r, c)) {
            rowval.push(r);
            colptr[c + 1] += 1;
            last = Some((r, c));
        }
        map[k] = rowval.len() - 1;
    }
    for c in 0..ncols {
        colptr[c + 1] += colptr[c];
    }
    (colptr, rowval, map)
}

/// Position of `(row, col)` in a CSC pattern.
pub(super) fn csc_index(
    colptr: &[usize],
    rowval: &[usize],
    row: usize,
    col: usize,
) -> Option<usize> {
    let (a, b) = (colptr[col], colptr[col + 1]);
    rowval[a..b].binary_search(&row).ok().map(|p| a + p)
}

/// Checks and normalises the problem data.
pub(super) fn validate<P: Nlp + ?Sized>(
    nlp: &P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Problem, Error> {
    let n = nlp.n();
    check_start(x0, n)?;
    settings.validate()?;
    let (xl, xu, cl, cu) = read_bounds(nlp)?;
    let m = cl.len();
    for j in 0..n {
        if !bounds_valid(xl[j], xu[j]) {
            let (lo, hi) = (xl[j], xu[j]);
            return Err(ProblemError::VariableBounds { index: j, lo, hi }.into());
        }
    }
    let mut row_type = Vec::with_capacity(m);
    for i in 0..m {
        let (lo, hi) = (cl[i], cu[i]);
        if !bounds_valid(lo, hi) {
            return Err(ProblemError::RowBounds { index: i, lo, hi }.into());
        }
        row_type.push(match (lo.is_finite(), hi.is_finite()) {
            (true, true) if lo == hi => RowType::Eq,
            (true, true) => RowType::Range,
            (true, false) => RowType::Lo,
            (false, true) => RowType::Up,
            (false, false) => RowType::Free,
        });
    }
    let jac = nlp.jacobian_structure();
    check_pattern(&jac, m, n, |row, col| ProblemError::JacobianEntry {
        row,
        col,
        m,
        n,
    })?;
    let mut row_entries = vec![Vec::new(); m];
    for (k, &(r, _)) in jac.iter().enumerate() {
        row_entries[r].push(k);
    }
    let exact = nlp.has_exact_hessian() && !settings.force_bfgs;
    let hess = if exact {
        nlp.hessian_structure()
    } else {
        Vec::new()
    };
    check_pattern(&hess, n, n, |row, col| ProblemError::HessianEntry {
        row,
        col,
        n,
    })?;
    let blocks = if exact {
        nlp.hessian_blocks()
    } else {
        Vec::new()
    };
    for (b, block) in blocks.iter().enumerate() {
        if let Some(&variable) = block.iter().find(|&&j| j >= n) {
            return Err(ProblemError::HessianBlockVariable {
                block: b,
                variable,
                n,
            }
            .into());
        }
        let mut sorted = block.clone();
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(ProblemError::HessianBlockRepeats(b).into());
        }
    }
    if !exact && n > settings.max_bfgs_variables {
        let max = settings.max_bfgs_variables;
        return Err(ProblemError::BfgsTooLarge { n, max }.into());
    }
    Ok(Problem {
        n,
        m,
        xl,
        xu,
        cl,
        cu,
        row_type,
        jac,
        row_entries,
        hess,
        blocks,
        exact,
    })
}
