//! The variable layout (benchmark Section 3): where each node and midpoint quantity sits in
//! `w`, the inputs of the node and impact atoms, and the variable bounds.

use super::atoms::{NIMP_IN, NZ};
use crate::models::five_link::NL;
use crate::planning::{GaitSpec, Scheme};
use stride_solvers::collocation::{self, Transcription};

/// Indices into `w` of one NLP: the [`Transcription`] with 10 states `(θ, ω)`, 5 controls `τ`,
/// 10 node extras `(p, n)` and (HS) 10 midpoint extras `(p_m, n_m)`.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    pub(super) tr: Transcription,
    /// Number of intervals `N`.
    pub(super) intervals: usize,
    /// Interval length `h` \[s\].
    pub(super) h: f64,
    /// Hermite–Simpson (midpoint variables and atoms) rather than trapezoidal.
    pub(super) hs: bool,
}

impl Layout {
    pub(super) fn new(spec: &GaitSpec) -> Self {
        let scheme = match spec.scheme {
            Scheme::Trap => collocation::Scheme::Trapezoidal,
            Scheme::Hs => collocation::Scheme::HermiteSimpson,
        };
        let intervals = spec.intervals;
        Self {
            tr: Transcription::new(scheme, 2 * NL, NL, intervals).with_extras(2 * NL, 2 * NL),
            intervals,
            h: spec.h(),
            hs: spec.scheme == Scheme::Hs,
        }
    }

    /// Index of `θ_{k,i}` (i = 0..5) in `w`.
    pub(super) fn theta(&self, k: usize, i: usize) -> usize {
        self.tr.state(k).start + i
    }
    /// Index of `ω_{k,i}`.
    pub(super) fn omega(&self, k: usize, i: usize) -> usize {
        self.tr.state(k).start + NL + i
    }
    /// Index of `τ_{k,j}`.
    pub(super) fn tau(&self, k: usize, j: usize) -> usize {
        self.tr.control(k).start + j
    }
    /// Index of `p_{k,j}`.
    pub(super) fn pos_work(&self, k: usize, j: usize) -> usize {
        self.tr.node_extras(k).start + j
    }
    /// Index of `n_{k,j}`.
    pub(super) fn neg_work(&self, k: usize, j: usize) -> usize {
        self.tr.node_extras(k).start + NL + j
    }
    /// Index of `τ_{m,k,j}` (HS only).
    pub(super) fn tau_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_control(k).start + j
    }
    /// Index of `p_{m,k,j}` (HS only).
    pub(super) fn pos_work_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_extras(k).start + j
    }
    /// Index of `n_{m,k,j}` (HS only).
    pub(super) fn neg_work_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_extras(k).start + NL + j
    }

    /// `(θ, ω, τ)` of node k.
    pub(super) fn node_input(&self, w: &[f64], k: usize) -> [f64; NZ] {
        let s = self.tr.node_start(k);
        std::array::from_fn(|i| w[s + i])
    }

    /// `τ_m` of interval k (HS only).
    pub(super) fn mid_torques(&self, w: &[f64], k: usize) -> [f64; NL] {
        std::array::from_fn(|j| w[self.tau_mid(k, j)])
    }

    /// `(θ_N, ω_N)`, the input of the impact map.
    pub(super) fn impact_input(&self, w: &[f64]) -> [f64; NIMP_IN] {
        let s = self.tr.node_start(self.intervals);
        std::array::from_fn(|i| w[s + i])
    }

    /// Variable bounds `(lower, upper)`: `p, n ≥ 0` at nodes and (HS) midpoints, everything
    /// else free.
    pub(super) fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.tr.num_variables();
        let mut xl = vec![f64::NEG_INFINITY; n];
        let xu = vec![f64::INFINITY; n];
        for k in 0..=self.intervals {
            for j in 0..NL {
                xl[self.pos_work(k, j)] = 0.0;
                xl[self.neg_work(k, j)] = 0.0;
            }
        }
        if self.hs {
            for k in 0..self.intervals {
                for j in 0..NL {
                    xl[self.pos_work_mid(k, j)] = 0.0;
                    xl[self.neg_work_mid(k, j)] = 0.0;
                }
            }
        }
        (xl, xu)
    }
}
