//! The deterministic initial guess of the benchmark (Section 7).
//!
//! With `s_k = k/N`: hip `(−S_L/2 + S_L s, Z_hip*)`, swing ankle
//! `(−S_L cos(π s), H_m sin²(π s))`; angles from the knee-forward inverse kinematics
//! ([`FiveLink::posture`](crate::models::five_link::FiveLink::posture)), rates and accelerations by
//! [`gradient`] (`numpy.gradient(·, h, edge_order=2)`), torques by inverse dynamics, work slacks
//! as the positive and negative parts of the joint powers. HS midpoints: `τ_m = (τ_k + τ_{k+1})/2`
//! and the slacks from `τ_m ∘ Bᵀ(ω_k + ω_{k+1})/2`.

use super::nlp::GaitNlp;
use super::Scheme;
use crate::models::five_link::{joint_rates, NL};
use std::f64::consts::PI;

/// `numpy.gradient(y, h, edge_order=2)` of a sequence of vectors: central differences
/// `(y_{k+1} − y_{k−1})/(2h)` inside, `(−3y_0 + 4y_1 − y_2)/(2h)` and
/// `(3y_N − 4y_{N−1} + y_{N−2})/(2h)` at the ends. Needs at least 3 points (returns zeros
/// otherwise).
pub fn gradient<const D: usize>(y: &[[f64; D]], h: f64) -> Vec<[f64; D]> {
    let n = y.len();
    let mut out = vec![[0.0; D]; n];
    if n < 3 {
        return out;
    }
    for d in 0..D {
        out[0][d] = (-3.0 * y[0][d] + 4.0 * y[1][d] - y[2][d]) / (2.0 * h);
        out[n - 1][d] = (3.0 * y[n - 1][d] - 4.0 * y[n - 2][d] + y[n - 3][d]) / (2.0 * h);
        for k in 1..n - 1 {
            out[k][d] = (y[k + 1][d] - y[k - 1][d]) / (2.0 * h);
        }
    }
    out
}

/// Why a start point of the NLP could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GuessError {
    /// The legs cannot reach the posture of the guess at a node.
    #[error("posture at node {node} out of reach (hip {hip:?}, swing ankle {ankle:?})")]
    Unreachable {
        /// Node index `k`.
        node: usize,
        /// Hip position `(x, z)` \[m\].
        hip: [f64; 2],
        /// Swing-ankle position `(x, z)` \[m\].
        ankle: [f64; 2],
    },
    /// The motion has another number of nodes than the NLP.
    #[error("a motion on {nodes} nodes for N = {intervals}")]
    Nodes {
        /// Nodes of the motion.
        nodes: usize,
        /// Intervals `N` of the NLP (it has `N + 1` nodes).
        intervals: usize,
    },
    /// The assembled vector has NaN or infinite entries.
    #[error("non-finite entries in the NLP start point")]
    NonFinite,
}

/// The initial guess `w_0` of the benchmark for `nlp`; fails if a posture is out of reach.
pub fn initial_guess(nlp: &GaitNlp) -> Result<Vec<f64>, GuessError> {
    let spec = nlp.spec();
    let model = &spec.model;
    let n = spec.intervals;
    let h = nlp.h();
    let (sl, zh, hm) = (spec.step_length, spec.hip_height, spec.clearance);
    let mut theta = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let hip = [-sl / 2.0 + sl * s, zh];
        let ankle = [-sl * (PI * s).cos(), hm * (PI * s).sin().powi(2)];
        let th = model.posture(hip, ankle).ok_or(GuessError::Unreachable {
            node: k,
            hip,
            ankle,
        })?;
        theta.push(th);
    }
    let omega = gradient(&theta, h);
    let alpha = gradient(&omega, h);
    let tau: Vec<[f64; NL]> = (0..=n)
        .map(|k| model.inverse_dynamics(&theta[k], &omega[k], &alpha[k]))
        .collect();
    assemble(nlp, &theta, &omega, &tau)
}

/// The NLP vector of the motion `θ_k`, `θ̇_k`, `τ_k` at the nodes `k = 0..N`: work slacks as
/// the positive and negative parts of the joint powers; HS midpoints with
/// `τ_m = (τ_k + τ_{k+1})/2` and slacks from `τ_m ∘ Bᵀ(ω_k + ω_{k+1})/2`.
pub fn assemble(
    nlp: &GaitNlp,
    theta: &[[f64; NL]],
    omega: &[[f64; NL]],
    taus: &[[f64; NL]],
) -> Result<Vec<f64>, GuessError> {
    let spec = nlp.spec();
    let n = spec.intervals;
    if theta.len() != n + 1 || omega.len() != n + 1 || taus.len() != n + 1 {
        return Err(GuessError::Nodes {
            nodes: theta.len(),
            intervals: n,
        });
    }
    let mut w = vec![0.0; nlp.num_variables()];
    for k in 0..=n {
        let tau = taus[k];
        let rates = joint_rates(&omega[k]);
        for i in 0..NL {
            w[nlp.theta(k, i)] = theta[k][i];
            w[nlp.omega(k, i)] = omega[k][i];
            w[nlp.tau(k, i)] = tau[i];
            let power = tau[i] * rates[i];
            w[nlp.pos_work(k, i)] = power.max(0.0);
            w[nlp.neg_work(k, i)] = (-power).max(0.0);
        }
    }
    if spec.scheme == Scheme::Hs {
        for k in 0..n {
            let om: [f64; NL] = std::array::from_fn(|i| 0.5 * (omega[k][i] + omega[k + 1][i]));
            let rates = joint_rates(&om);
            for i in 0..NL {
                let tm = 0.5 * (taus[k][i] + taus[k + 1][i]);
                w[nlp.tau_mid(k, i)] = tm;
                let power = tm * rates[i];
                w[nlp.pos_work_mid(k, i)] = power.max(0.0);
                w[nlp.neg_work_mid(k, i)] = (-power).max(0.0);
            }
        }
    }
    if w.iter().any(|v| !v.is_finite()) {
        return Err(GuessError::NonFinite);
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::{GaitSpec, Scheme};

    #[test]
    fn gradient_matches_numpy_edge_order_2() {
        // numpy.gradient([1, 4, 9, 16, 25], 0.5, edge_order=2) = [4, 8, 12, 16, 20].
        let y: Vec<[f64; 1]> = [1.0, 4.0, 9.0, 16.0, 25.0].iter().map(|&v| [v]).collect();
        let g = gradient(&y, 0.5);
        for (a, b) in g.iter().zip([4.0, 8.0, 12.0, 16.0, 20.0]) {
            assert!((a[0] - b).abs() < 1e-12, "{g:?}");
        }
    }

    #[test]
    fn guess_reproduces_table_2_4_postures() {
        let a = [0.197458, -0.537010, 0.0, -3.448850, -2.714382];
        let b = [0.427211, -0.307257, 0.0, -3.678603, -2.944135];
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let nlp = GaitNlp::new(GaitSpec::reference(20, scheme)).unwrap();
            let w = initial_guess(&nlp).unwrap();
            for i in 0..NL {
                assert!((w[nlp.theta(0, i)] - a[i]).abs() < 1e-6);
                assert!((w[nlp.theta(20, i)] - b[i]).abs() < 1e-6);
            }
            // Work slacks are the positive and negative parts of the joint powers.
            for k in [0, 7, 20] {
                for j in 0..NL {
                    let (p, n) = (w[nlp.pos_work(k, j)], w[nlp.neg_work(k, j)]);
                    assert!(p >= 0.0 && n >= 0.0 && p * n == 0.0);
                }
            }
            // The guess satisfies the boundary rows exactly.
            let names = nlp.row_names();
            let mut c = vec![0.0; nlp.num_rows()];
            stride_solvers::nlp::Nlp::constraints(&nlp, &w, &mut c);
            for (name, v) in names.iter().zip(&c) {
                let angle_row = [
                    "periodic[θ1]",
                    "periodic[θ2]",
                    "periodic[θ4]",
                    "periodic[θ5]",
                ]
                .contains(name);
                if name.starts_with("boundary") || angle_row || name.starts_with("torso_theta") {
                    assert!(v.abs() < 1e-9, "{name} = {v}");
                }
            }
        }
    }
}
