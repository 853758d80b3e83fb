//! The benchmark NLP (`docs/five_link_nlp.md`, Sections 3–5) as a [`stride_solvers::nlp::Nlp`].
//!
//! # Variables (Section 3)
//! Node block `z_k = (θ_k[5], ω_k[5], τ_k[5], p_k[5], n_k[5])`; trap: `w = (z_0 … z_N)`;
//! hs: `w = (z_0, m_0, z_1, …, m_{N−1}, z_N)` with midpoint blocks
//! `m_k = (τ_{m,k}[5], p_{m,k}[5], n_{m,k}[5])` (the layout of
//! [`stride_solvers::collocation::Transcription`] with 10 states, 5 controls, 10 node extras
//! and 10 midpoint extras). Bounds: `p, n ≥ 0`; everything else free.
//!
//! # Rows (Section 4, in this order)
//! 1. defects (10 per interval, `defect[k=K,θi]`, `defect[k=K,θ̇i]`);
//! 2. torso: `torso_theta3[k=0]`, `torso_omega3[k=0]`, `torso_accel[k=K]` for K = 0..N, then
//!    (hs) `torso_accel[m=K]` at the midpoints;
//! 3. boundary posture: `boundary_swing_x`, `boundary_swing_z`, `boundary_hip_x`,
//!    `boundary_hip_z`;
//! 4. periodicity: `periodic[θ1]`, `periodic[θ2]`, `periodic[θ4]`, `periodic[θ5]`,
//!    `periodic[θ̇1]` … `periodic[θ̇5]`;
//! 5. impact cone: `impact_cone_back` (`μΛ_z − Λ_x ≥ 0`), `impact_cone_front`
//!    (`μΛ_z + Λ_x ≥ 0`);
//! 6. path rows, six per point, node-major: `zmp_heel`, `zmp_toe`, `cmp_ahead`
//!    (`c F_z − Ḣ ≥ 0`), `cmp_behind` (`c F_z + Ḣ ≥ 0`), `friction_fwd` (`μF_z − F_x ≥ 0`),
//!    `friction_bwd` (`μF_z + F_x ≥ 0`), at nodes `[k=K]`, then (hs) at midpoints `[m=K]`;
//! 7. clearance `clearance[k=K]` for K = 1..N−1 (`≥ H_m` at K = N/2), then (hs)
//!    `clearance[m=K]`;
//! 8. knee ranges, two per point: `stance_knee[k=K]`, `swing_knee[k=K]` for K = 1..N−1, then
//!    (hs) at midpoints;
//! 9. work slacks `work[k=K,τj]` (five per point), then (hs) `work[m=K,τj]`.
//!
//! Within items with midpoint rows, all node rows come first, then all midpoint rows (the
//! benchmark fixes the item order and the counts; this is the order inside an item).
//!
//! # Derivatives
//! Every row is an affine combination of the variables and of *atoms*: the outputs of one of
//! three smooth functions, each evaluated on num-dual numbers:
//! * node function at `(θ_k, ω_k, τ_k)` ([`node_function`], 17 outputs);
//! * the same function at the HS midpoint `(x_{m,k}, τ_{m,k})`, a function of 35 variables
//!   through `x_m = (x_k + x_{k+1})/2 + (h/8)(f_k − f_{k+1})`;
//! * the impact map at `(θ_N, ω_N)` ([`impact_function`], 7 outputs).
//!
//! So the Jacobian is the affine part plus atom Jacobians (`DualSVec64`), and the Lagrangian
//! Hessian `Σ wᵢ∇²cᵢ` is the sum of per-node (15 × 15), per-interval (35 × 35, by the chain
//! rule through `x_m`) and impact (10 × 10) blocks of weighted atom Hessians (`Dual2SVec64`),
//! plus the constant objective Hessian. Sparsity patterns are fixed at construction: the
//! structural zeros of each atom kind are found by evaluating its derivatives at random points.

mod atoms;
mod derivatives;
mod evaluate;
mod layout;
mod objective;
mod rows;
mod sparsity;

pub use atoms::{
    impact_function, node_function, NIMP_IN, NIMP_OUT, NMID_IN, NO, NZ, OUT_ACCEL, OUT_FX, OUT_FZ,
    OUT_HDOT, OUT_HIP_X, OUT_HIP_Z, OUT_POWER, OUT_SWING_X, OUT_SWING_Z,
};
pub use derivatives::DerivativePath;

use crate::check::FieldError;
use crate::planning::GaitSpec;
use atoms::AtomGroups;
use evaluate::Cache;
use layout::Layout;
use objective::Quadratic;
use rows::RowDef;
use sparsity::Patterns;
use std::cell::RefCell;
use stride_solvers::collocation::Transcription;
use stride_solvers::nlp::Nlp;

/// The benchmark gait-planning NLP (see the [module documentation](self)).
#[derive(Debug)]
pub struct GaitNlp {
    spec: GaitSpec,
    layout: Layout,
    atoms: AtomGroups,
    rows: Vec<RowDef>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    objective: Quadratic,
    patterns: Patterns,
    derivatives: DerivativePath,
    cache: RefCell<Cache>,
}

impl GaitNlp {
    /// Builds the NLP: layout, rows, bounds, objective and derivative patterns. Fails (with the
    /// field name) only for an invalid specification.
    pub fn new(spec: GaitSpec) -> Result<Self, FieldError> {
        spec.validate()?;
        let layout = Layout::new(&spec);
        let atoms = AtomGroups::new(&layout);
        let rows = rows::build(&spec, &layout, &atoms);
        let (xl, xu) = layout.bounds();
        let objective = Quadratic::new(&spec, &layout)?;
        let patterns = Patterns::new(&spec.model, layout.h, &atoms, &rows, &objective.hess);
        Ok(Self {
            spec,
            layout,
            atoms,
            rows,
            xl,
            xu,
            objective,
            patterns,
            derivatives: DerivativePath::default(),
            cache: RefCell::new(Cache::default()),
        })
    }

    /// The same NLP computing its derivatives by `path`.
    pub fn with_derivatives(mut self, path: DerivativePath) -> Self {
        self.derivatives = path;
        *self.cache.get_mut() = Cache::default();
        self
    }

    /// The derivative path in use.
    pub fn derivatives(&self) -> DerivativePath {
        self.derivatives
    }

    /// The specification.
    pub fn spec(&self) -> &GaitSpec {
        &self.spec
    }

    /// The variable layout.
    pub fn transcription(&self) -> &Transcription {
        &self.layout.tr
    }

    /// Interval length `h` \[s\].
    pub fn h(&self) -> f64 {
        self.layout.h
    }

    /// Number of variables.
    pub fn num_variables(&self) -> usize {
        self.layout.tr.num_variables()
    }

    /// Number of constraint rows.
    pub fn num_rows(&self) -> usize {
        self.rows.len()
    }

    /// Number of equality rows.
    pub fn num_equalities(&self) -> usize {
        self.rows.iter().filter(|r| r.lo == r.hi).count()
    }

    /// Row names, in row order.
    pub fn row_names(&self) -> Vec<&str> {
        self.rows.iter().map(|r| r.name.as_str()).collect()
    }

    /// Index of `θ_{k,i}` (i = 0..5) in `w`.
    pub fn theta(&self, k: usize, i: usize) -> usize {
        self.layout.theta(k, i)
    }
    /// Index of `ω_{k,i}`.
    pub fn omega(&self, k: usize, i: usize) -> usize {
        self.layout.omega(k, i)
    }
    /// Index of `τ_{k,j}`.
    pub fn tau(&self, k: usize, j: usize) -> usize {
        self.layout.tau(k, j)
    }
    /// Index of `p_{k,j}`.
    pub fn pos_work(&self, k: usize, j: usize) -> usize {
        self.layout.pos_work(k, j)
    }
    /// Index of `n_{k,j}`.
    pub fn neg_work(&self, k: usize, j: usize) -> usize {
        self.layout.neg_work(k, j)
    }
    /// Index of `τ_{m,k,j}` (HS only).
    pub fn tau_mid(&self, k: usize, j: usize) -> usize {
        self.layout.tau_mid(k, j)
    }
    /// Index of `p_{m,k,j}` (HS only).
    pub fn pos_work_mid(&self, k: usize, j: usize) -> usize {
        self.layout.pos_work_mid(k, j)
    }
    /// Index of `n_{m,k,j}` (HS only).
    pub fn neg_work_mid(&self, k: usize, j: usize) -> usize {
        self.layout.neg_work_mid(k, j)
    }

    /// `(θ, ω, τ)` of node k.
    pub fn node_input(&self, w: &[f64], k: usize) -> [f64; NZ] {
        self.layout.node_input(w, k)
    }

    /// Node-function outputs at every node, `None` if an evaluation failed.
    pub fn node_outputs(&self, w: &[f64]) -> Option<Vec<[f64; NO]>> {
        (0..=self.spec.intervals)
            .map(|k| node_function(&self.spec.model, &self.node_input(w, k)))
            .collect()
    }

    /// HS midpoint inputs `(x_m, τ_m)` and node-function outputs there, per interval (empty
    /// for trap).
    pub fn mid_outputs(&self, w: &[f64]) -> Option<Vec<([f64; NZ], [f64; NO])>> {
        if !self.layout.hs {
            return Some(Vec::new());
        }
        let nodes = self.node_outputs(w)?;
        let lay = &self.layout;
        (0..self.spec.intervals)
            .map(|k| {
                let z = atoms::mid_input(
                    lay.h,
                    &lay.node_input(w, k),
                    &lay.node_input(w, k + 1),
                    &nodes[k],
                    &nodes[k + 1],
                    &lay.mid_torques(w, k),
                );
                node_function(&self.spec.model, &z).map(|y| (z, y))
            })
            .collect()
    }

    /// Impact outputs `(θ̇⁺[5], Λ_x, Λ_z)` at the last node.
    pub fn impact_outputs(&self, w: &[f64]) -> Option<[f64; NIMP_OUT]> {
        impact_function(&self.spec.model, &self.layout.impact_input(w))
    }

    /// Per-row violation of the bounds at `w`: `(row name, violation)`, largest first.
    pub fn worst_rows(&self, w: &[f64], count: usize) -> Vec<(String, f64)> {
        let mut c = vec![0.0; self.rows.len()];
        self.fill_constraints(w, &mut c);
        let mut v: Vec<(String, f64)> = self
            .rows
            .iter()
            .zip(&c)
            .map(|(r, &ci)| (r.name.clone(), r.violation(ci)))
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(count);
        v
    }
}

impl Nlp for GaitNlp {
    fn n(&self) -> usize {
        self.layout.tr.num_variables()
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.xl.clone(), self.xu.clone())
    }

    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.rows.iter().map(|r| r.lo).collect(),
            self.rows.iter().map(|r| r.hi).collect(),
        )
    }

    fn objective(&self, w: &[f64]) -> f64 {
        self.objective.value(w)
    }

    fn gradient(&self, w: &[f64], g: &mut [f64]) {
        self.objective.gradient(w, g);
    }

    fn constraints(&self, w: &[f64], c: &mut [f64]) {
        self.fill_constraints(w, c);
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.patterns.jac.clone()
    }

    fn jacobian_values(&self, w: &[f64], vals: &mut [f64]) {
        self.fill_jacobian(w, vals);
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.patterns.hess.entries.clone()
    }

    fn hessian_values(&self, w: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]) {
        self.fill_hessian(w, obj_factor, weights, vals);
    }

    /// One block per atom group (node, midpoint, impact) on the group's inputs; the remainder
    /// is the objective's constant Hessian, positive semidefinite (a sum of squares with
    /// nonnegative weights).
    fn hessian_blocks(&self) -> Vec<Vec<usize>> {
        self.atoms.groups.iter().map(|g| g.inputs.clone()).collect()
    }

    fn hessian_block_values(
        &self,
        w: &[f64],
        _obj_factor: f64,
        weights: &[f64],
        blocks: &mut [Vec<f64>],
    ) {
        self.fill_hessian_blocks(w, weights, blocks);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::guess::initial_guess;
    use crate::planning::Scheme;
    use sparsity::Probe;
    use std::collections::HashMap;
    use stride_solvers::nlp::check_derivatives;

    #[test]
    fn counts_match_the_benchmark_table() {
        for (scheme, vars, rows, eqs) in [
            (Scheme::Trap, 525, 526, 16 * 20 + 21),
            (Scheme::Hs, 825, 826, 22 * 20 + 21),
        ] {
            let nlp = GaitNlp::new(GaitSpec::reference(20, scheme)).unwrap();
            assert_eq!(nlp.num_variables(), vars, "{scheme:?} variables");
            assert_eq!(nlp.num_rows(), rows, "{scheme:?} rows");
            assert_eq!(nlp.num_equalities(), eqs, "{scheme:?} equalities");
            let names = nlp.row_names();
            assert_eq!(names[0], "defect[k=0,θ1]");
            assert_eq!(names[8], "defect[k=0,θ̇4]");
            let mut sorted = names.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), names.len(), "row names are unique");
        }
        for n in [40, 80] {
            let t = GaitNlp::new(GaitSpec::reference(n, Scheme::Trap)).unwrap();
            assert_eq!(
                (t.num_variables(), t.num_rows()),
                (25 * (n + 1), 25 * n + 26)
            );
            let h = GaitNlp::new(GaitSpec::reference(n, Scheme::Hs)).unwrap();
            assert_eq!(
                (h.num_variables(), h.num_rows()),
                (40 * n + 25, 40 * n + 26)
            );
        }
        assert!(GaitNlp::new(GaitSpec::reference(21, Scheme::Trap)).is_err());
    }

    /// A deterministic point near `w` (every variable moved) and weights for every row.
    fn random_point_and_weights(nlp: &GaitNlp, w: &[f64], seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Probe(seed);
        let x = w.iter().map(|v| v + 0.05 * rng.next()).collect();
        let lambda = (0..nlp.num_rows()).map(|_| rng.next()).collect();
        (x, lambda)
    }

    /// Largest entry-wise difference relative to `max(|a|, |b|, floor)`.
    fn max_relative_difference(a: &[f64], b: &[f64], floor: f64) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(floor))
            .fold(0.0, f64::max)
    }

    #[test]
    fn staged_derivatives_equal_the_dense_path() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let staged = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let dense = GaitNlp::new(GaitSpec::reference(6, scheme))
                .unwrap()
                .with_derivatives(DerivativePath::Dense);
            assert_eq!(staged.derivatives(), DerivativePath::Staged);
            let w0 = initial_guess(&staged).unwrap();
            let nj = staged.jacobian_structure().len();
            let nh = staged.hessian_structure().len();
            assert_eq!(staged.hessian_structure(), dense.hessian_structure());
            for (i, seed) in [0u64, 0x5eed_1234_abcd_0042].into_iter().enumerate() {
                let (w, lambda) = if i == 0 {
                    (w0.clone(), vec![0.3; staged.num_rows()])
                } else {
                    random_point_and_weights(&staged, &w0, seed)
                };
                let (mut ja, mut jb) = (vec![0.0; nj], vec![0.0; nj]);
                staged.jacobian_values(&w, &mut ja);
                dense.jacobian_values(&w, &mut jb);
                let (mut ha, mut hb) = (vec![0.0; nh], vec![0.0; nh]);
                staged.hessian_values(&w, 0.7, &lambda, &mut ha);
                dense.hessian_values(&w, 0.7, &lambda, &mut hb);
                // Relative to each entry, with a floor of 1e-3 of the largest entry for the
                // entries that cancel to round-off of the large ones.
                let hmax = hb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let jmax = jb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let dj = max_relative_difference(&ja, &jb, 1e-3 * jmax);
                let dh = max_relative_difference(&ha, &hb, 1e-3 * hmax);
                println!("{scheme:?} point {i}: Jacobian {dj:.1e}, Hessian {dh:.1e}");
                assert!(
                    dj <= 1e-12,
                    "{scheme:?} point {i}: Jacobian differs by {dj:e}"
                );
                assert!(
                    dh <= 1e-12,
                    "{scheme:?} point {i}: Hessian differs by {dh:e}"
                );
            }
        }
    }

    #[test]
    fn hessian_blocks_and_the_objective_sum_to_the_hessian() {
        // The split the SQP convexifies block by block: Σ_b E_b B_b E_bᵀ + obj_factor·∇²f.
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let nlp = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let w0 = initial_guess(&nlp).unwrap();
            let (w, lambda) = random_point_and_weights(&nlp, &w0, 0x0b10_c5ed);
            let pattern = nlp.hessian_structure();
            let mut want = vec![0.0; pattern.len()];
            nlp.hessian_values(&w, 0.7, &lambda, &mut want);
            let blocks = nlp.hessian_blocks();
            let mut values: Vec<Vec<f64>> =
                blocks.iter().map(|b| vec![0.0; b.len().pow(2)]).collect();
            nlp.hessian_block_values(&w, 0.7, &lambda, &mut values);
            let mut dense = HashMap::new();
            for (vars, v) in blocks.iter().zip(&values) {
                for (a, &ia) in vars.iter().enumerate() {
                    for (b, &ib) in vars.iter().enumerate() {
                        if ia >= ib {
                            *dense.entry((ia, ib)).or_insert(0.0) += v[a * vars.len() + b];
                        }
                    }
                }
            }
            for &(i, j, v) in &nlp.objective.hess {
                *dense.entry((i, j)).or_insert(0.0) += 0.7 * v;
            }
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (&(i, j), &h) in pattern.iter().zip(&want) {
                let got = dense.remove(&(i.max(j), i.min(j))).unwrap_or(0.0);
                assert!(
                    (got - h).abs() <= 1e-13 * scale,
                    "{scheme:?} ({i},{j}): {got} vs {h}"
                );
            }
            // Whatever lies outside the exact pattern is structurally zero.
            assert!(
                dense.values().all(|v| v.abs() <= 1e-13 * scale),
                "{scheme:?}"
            );
        }
    }

    #[test]
    fn derivatives_match_central_differences_at_the_initial_guess() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let nlp = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let mut w = initial_guess(&nlp).unwrap();
            // Move off the symmetric guess so that every term is exercised (θ_3 ≠ 0, …).
            for (i, v) in w.iter_mut().enumerate() {
                *v += 0.01 * ((i as f64) * 0.7).sin();
            }
            let chk = check_derivatives(&nlp, &w, 1e-6);
            println!("{scheme:?}: {chk:?}");
            assert!(chk.structure_error.is_none());
            assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
            assert!(chk.max_jacobian_error < 1e-6, "{chk:?}");
            assert!(chk.max_hessian_error < 1e-5, "{chk:?}");
            let w0 = initial_guess(&nlp).unwrap();
            let chk = check_derivatives(&nlp, &w0, 1e-6);
            assert!(chk.max_jacobian_error < 1e-6, "{chk:?}");
            assert!(chk.max_hessian_error < 1e-5, "{chk:?}");
        }
    }
}
