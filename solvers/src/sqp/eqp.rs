//! The local phase: Newton steps on the KKT system of the predicted active set (EQP).
//!
//! Near a solution the active set of the last QP is taken as the active set of the NLP: the
//! equality rows, the inequality rows whose multiplier is nonzero (attached to the side its
//! sign names) and the bounds whose multiplier is nonzero. With `F` the remaining (free)
//! variables, `A` the active rows and `B` the active bounds (`d_B = bound − x_B`), one sparse
//! `LDLᵀ` of the stabilised, symmetric quasi-definite KKT matrix gives the step:
//!
//! ```text
//!     [ H_FF + δI   J_AFᵀ ] [ d_F ]   [ −(∇f − J_Aᵀλ_A)_F − H_FB d_B ]
//!     [ J_AF        −μI   ] [  y  ] = [ −(c_A − side_A) − J_AB d_B   ],   Δλ_A = −y.
//! ```
//!
//! The `−μI` block is the same dual regularisation as in the stabilised QP, so rank-deficient
//! active rows (more active rows than the constraints' rank, as at a friction-cone vertex
//! pinned by an equality) still give a unique step and the multiplier nearest to `λ_A`. The
//! inertia `(|F|, |A|, 0)`, equivalent to `H_FF + δI + ρ J_AFᵀJ_AF ≻ 0`, is enforced by raising
//! `δ`. The bound multipliers follow from the linearised stationarity,
//! `z_B = (∇f − Jᵀλ⁺ + H d)_B`.
//!
//! The predicted active set is then corrected like a primal active-set method, for a few
//! passes: rows and bounds whose new multiplier has the wrong sign leave it, free variables
//! that would leave their box and inactive rows whose linearisation would be violated enter it.
//! The caller accepts the step only if the KKT residual falls by half (after one or two
//! steps), otherwise it falls back to the stabilised QP, so the local phase can speed up but
//! never derail the solve.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};

use super::problem::{all_finite, assemble, Problem, RowType};
use super::settings::Settings;

/// A Newton–KKT trial point.
pub(super) struct NewtonStep {
    /// `x + d` (within the bounds).
    pub x: Vec<f64>,
    /// Step `d`.
    pub d: Vec<f64>,
    /// New row multipliers (zero off the active set).
    pub lambda: Vec<f64>,
    /// New bound multipliers (zero off the active bounds).
    pub z: Vec<f64>,
    /// `δ` used.
    pub delta: f64,
}

/// Inputs of [`newton_step`] at the current iterate.
pub(super) struct NewtonInput<'a> {
    pub x: &'a [f64],
    pub g: &'a [f64],
    pub c: &'a [f64],
    pub jv: &'a [f64],
    pub lambda: &'a [f64],
    pub z: &'a [f64],
    /// Upper-triangular `H` triplets.
    pub hessian: &'a [(usize, usize, f64)],
    pub mu: f64,
}

/// Where a variable goes in the KKT system.
#[derive(Clone, Copy)]
enum Var {
    Free(usize),
    /// At the given bound value.
    Bound(f64),
}

/// Passes of active-set correction.
const MAX_PASSES: usize = 8;

/// Computes the Newton–KKT step on the active set predicted by `(λ, z)`, corrected as the
/// module documentation describes; `None` if the corrections do not settle or a
/// factorisation fails.
pub(super) fn newton_step(
    prob: &Problem,
    inp: &NewtonInput,
    settings: &Settings,
) -> Option<NewtonStep> {
    let n = prob.n;
    let sign_tol = 1e-9 * multiplier_scale(inp.lambda, inp.z);
    let feas_tol = 0.1 * settings.tol_constraint;
    let (mut rows, mut bounds) = predicted_active_set(prob, inp.lambda, inp.z)?;

    for _ in 0..MAX_PASSES {
        let KktSolution {
            d,
            lambda,
            z,
            delta,
        } = kkt_step(prob, inp, settings, &rows, &bounds)?;
        let mut changed = false;
        // Multipliers of the wrong sign leave the active set.
        for i in 0..prob.m {
            let Some(side) = rows[i] else { continue };
            if prob.row_type[i] == RowType::Eq {
                continue;
            }
            let wrong = if side == prob.cl[i] {
                lambda[i] < -sign_tol
            } else {
                lambda[i] > sign_tol
            };
            if wrong {
                rows[i] = None;
                changed = true;
            }
        }
        for j in 0..n {
            let Some(b) = bounds[j] else { continue };
            if prob.is_fixed(j) {
                continue;
            }
            let wrong = if b == prob.xl[j] {
                z[j] < -sign_tol
            } else {
                z[j] > sign_tol
            };
            if wrong {
                bounds[j] = None;
                changed = true;
            }
        }
        // Free variables leaving their box and violated inactive rows enter it.
        for j in 0..n {
            if bounds[j].is_some() {
                continue;
            }
            let xj = inp.x[j] + d[j];
            if xj < prob.xl[j] - feas_tol {
                bounds[j] = Some(prob.xl[j]);
                changed = true;
            } else if xj > prob.xu[j] + feas_tol {
                bounds[j] = Some(prob.xu[j]);
                changed = true;
            }
        }
        let jd = prob.jac_times(inp.jv, &d);
        for i in 0..prob.m {
            if rows[i].is_some() || !prob.row_type[i].is_inequality() {
                continue;
            }
            let ci = inp.c[i] + jd[i];
            if ci < prob.cl[i] - feas_tol {
                rows[i] = Some(prob.cl[i]);
                changed = true;
            } else if ci > prob.cu[i] + feas_tol {
                rows[i] = Some(prob.cu[i]);
                changed = true;
            }
        }
        if !changed {
            let x = (0..n)
                .map(|j| (inp.x[j] + d[j]).clamp(prob.xl[j], prob.xu[j]))
                .collect();
            return Some(NewtonStep {
                x,
                d,
                lambda,
                z,
                delta,
            });
        }
    }
    None
}

/// `max(1, ‖(λ, z)‖∞)`.
fn multiplier_scale(lambda: &[f64], z: &[f64]) -> f64 {
    lambda.iter().chain(z).fold(1.0f64, |a, b| a.max(b.abs()))
}

/// Active rows (with the side each is held at) and active bounds (with their value)
/// predicted by the multipliers `(λ, z)`: the equality rows and fixed variables, and every
/// inequality row and bound whose multiplier exceeds `1e-9·max(1, ‖(λ, z)‖∞)`, on the side
/// its sign names. `None` if a predicted side is infinite.
type ActiveSet = (Vec<Option<f64>>, Vec<Option<f64>>);
fn predicted_active_set(prob: &Problem, lambda: &[f64], z: &[f64]) -> Option<ActiveSet> {
    let lmax = multiplier_scale(lambda, z);
    let significant = |v: f64| v.abs() > 1e-9 * lmax;
    let rows: Vec<Option<f64>> = (0..prob.m)
        .map(|i| match prob.row_type[i] {
            RowType::Free => None,
            RowType::Eq => Some(prob.cl[i]),
            _ if significant(lambda[i]) => prob.attached_side(i, lambda[i]),
            _ => None,
        })
        .collect();
    let bounds: Vec<Option<f64>> = (0..prob.n)
        .map(|j| {
            if prob.is_fixed(j) {
                Some(prob.xl[j])
            } else if significant(z[j]) {
                Some(if z[j] > 0.0 { prob.xl[j] } else { prob.xu[j] })
            } else {
                None
            }
        })
        .collect();
    let finite = rows.iter().chain(&bounds).flatten().all(|b| b.is_finite());
    finite.then_some((rows, bounds))
}

/// Second-order correction by projection (Nocedal and Wright, *Numerical Optimization*,
/// 2nd ed., Eq. 15.36): the least-norm `s` with `J_A s = −(c_A(x̂) − side_A)` and `s_B = 0`,
/// at the trial point `x̂ = x + d`, on the active set predicted by the step's multipliers
/// `(λ, z)`, with the Jacobian `J` of the iterate. One sparse `LDLᵀ` of
/// `[I J_Aᵀ; J_A −μI]` (the `−μI` keeps rank-deficient active rows solvable); `None` if it
/// fails.
pub(super) fn projection_correction(
    prob: &Problem,
    x_trial: &[f64],
    c_trial: &[f64],
    jv: &[f64],
    lambda: &[f64],
    z: &[f64],
    settings: &Settings,
) -> Option<Vec<f64>> {
    let (rows, bounds) = predicted_active_set(prob, lambda, z)?;
    // Bounds are held where the trial point is (`s_B = 0`).
    let held: Vec<Option<f64>> = bounds
        .iter()
        .zip(x_trial)
        .map(|(b, &x)| b.map(|_| x))
        .collect();
    let zeros = vec![0.0; prob.n];
    let identity: Vec<(usize, usize, f64)> = (0..prob.n).map(|j| (j, j, 1.0)).collect();
    let inp = NewtonInput {
        x: x_trial,
        g: &zeros,
        c: c_trial,
        jv,
        lambda: &vec![0.0; prob.m],
        z: &zeros,
        hessian: &identity,
        mu: SOC_REGULARIZATION,
    };
    kkt_step(prob, &inp, settings, &rows, &held).map(|k| k.d)
}

/// Dual regularisation `μ` of the projection in [`projection_correction`].
const SOC_REGULARIZATION: f64 = 1e-10;

/// One stabilised Newton–KKT solve for the given active rows and bounds: `(d, λ⁺, z⁺, δ)`.
fn kkt_step(
    prob: &Problem,
    inp: &NewtonInput,
    settings: &Settings,
    rows: &[Option<f64>],
    bounds: &[Option<f64>],
) -> Option<KktSolution> {
    let n = prob.n;
    let active: Vec<(usize, f64)> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.map(|s| (i, s)))
        .collect();
    let mut vars = Vec::with_capacity(n);
    let mut nf = 0;
    for b in bounds {
        match b {
            Some(b) => vars.push(Var::Bound(*b)),
            None => {
                vars.push(Var::Free(nf));
                nf += 1;
            }
        }
    }
    let na = active.len();
    let dim = nf + na;
    let d_b: Vec<f64> = (0..n)
        .map(|j| match vars[j] {
            Var::Bound(b) => b - inp.x[j],
            Var::Free(_) => 0.0,
        })
        .collect();

    // Right-hand side.
    let mut lambda_bar = vec![0.0; prob.m];
    for &(i, _) in &active {
        lambda_bar[i] = inp.lambda[i];
    }
    let jtl = prob.jac_transpose_times(inp.jv, &lambda_bar);
    let mut rhs = vec![0.0; dim];
    let hd_b = symmetric_times(inp.hessian, &d_b);
    for j in 0..n {
        if let Var::Free(f) = vars[j] {
            rhs[f] = -(inp.g[j] - jtl[j]) - hd_b[j];
        }
    }
    let jd_b = prob.jac_times(inp.jv, &d_b);
    for (a, &(i, side)) in active.iter().enumerate() {
        rhs[nf + a] = -(inp.c[i] - side) - jd_b[i];
    }

    // Matrix pattern (upper triangle): H_FF, diagonal, J_AFᵀ, −μI.
    let mut entries: Vec<(usize, usize)> = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    for &(r, c, v) in inp.hessian {
        if let (Var::Free(fr), Var::Free(fc)) = (vars[r], vars[c]) {
            entries.push((fr.min(fc), fr.max(fc)));
            values.push(v);
        }
    }
    let diag_start = entries.len();
    for f in 0..nf {
        entries.push((f, f));
        values.push(0.0);
    }
    for (a, &(i, _)) in active.iter().enumerate() {
        for &k in &prob.row_entries[i] {
            if let Var::Free(f) = vars[prob.jac[k].1] {
                entries.push((f, nf + a));
                values.push(inp.jv[k]);
            }
        }
        entries.push((nf + a, nf + a));
        values.push(-inp.mu);
    }
    let (colptr, rowval, map) = assemble(dim, &entries);
    let nnz = rowval.len();
    let fill = |delta: f64| {
        let mut vals = vec![0.0; nnz];
        for (k, (&pos, &v)) in map.iter().zip(&values).enumerate() {
            vals[pos] += v;
            if (diag_start..diag_start + nf).contains(&k) {
                vals[pos] += delta;
            }
        }
        vals
    };
    let opts = QDLDLSettings {
        regularize_enable: false,
        ..QDLDLSettings::default()
    };
    // Inertia correction: δ = 0, then from `regularization_min` up by ×10. A zero pivot (a
    // singular matrix) counts as wrong inertia.
    let mut delta = 0.0;
    let mut ldl = loop {
        let mat = CscMatrix::new(dim, dim, colptr.clone(), rowval.clone(), fill(delta));
        if let Ok(ldl) = QDLDLFactorisation::new(&mat, Some(opts.clone())) {
            if ldl.positive_inertia() == nf && all_finite(&ldl.D) {
                break ldl;
            }
        }
        delta = if delta == 0.0 {
            settings.regularization_min
        } else {
            delta * 10.0
        };
        if delta > settings.regularization_max {
            return None;
        }
    };
    let mut sol = rhs;
    ldl.solve(&mut sol);
    if !all_finite(&sol) {
        return None;
    }

    let mut d = d_b;
    for j in 0..n {
        if let Var::Free(f) = vars[j] {
            d[j] = sol[f];
        }
    }
    let mut lambda = vec![0.0; prob.m];
    for (a, &(i, _)) in active.iter().enumerate() {
        lambda[i] = inp.lambda[i] - sol[nf + a];
    }
    let jtl = prob.jac_transpose_times(inp.jv, &lambda);
    let hd = symmetric_times(inp.hessian, &d);
    let z = (0..n)
        .map(|j| match vars[j] {
            Var::Bound(_) => inp.g[j] - jtl[j] + hd[j],
            Var::Free(_) => 0.0,
        })
        .collect();
    Some(KktSolution {
        d,
        lambda,
        z,
        delta,
    })
}

/// Step, multipliers and `δ` of one Newton–KKT solve.
struct KktSolution {
    d: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
    delta: f64,
}

/// `H v` for a symmetric `H` given by its upper-triangular triplets.
fn symmetric_times(h: &[(usize, usize, f64)], v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for &(r, c, x) in h {
        out[r] += x * v[c];
        if r != c {
            out[c] += x * v[r];
        }
    }
    out
}
