//! Exact sensitivities of a limit cycle and its metrics to actuation parameters.
//!
//! One step map is evaluated at the fixed point `u*` on dual numbers carrying 3 state
//! directions and one direction per design parameter. That gives `H = ∂f/∂u`, `∂f/∂p`, and the
//! partial derivatives of the step's period, work and advance. The implicit function theorem at
//! the fixed point then gives `du*/dp = (I − H)⁻¹ ∂f/∂p` and the total derivative of every metric
//! `dm/dp = ∂m/∂p + ∂m/∂u · du*/dp`.
//!
//! The spectral radius needs the derivative of `H` itself along the curve of fixed points,
//! `dH/dp = ∂H/∂p + Σ_j ∂H/∂u_j du*_j/dp`: [`radius_gradient`] runs one more step map on
//! hyper-dual numbers whose first part carries the 3 state directions and whose second part the
//! total parameter directions `(du*/dp_k, e_k)` (three at a time), so the mixed part of each
//! output is `dH/dp_k`. First-order eigenvalue perturbation, `dλ = wᵀ dH v / wᵀ v` with `v`, `w`
//! the right and left eigenvectors of the dominant multiplier, then gives
//! `dρ/dp = Re(λ̄ dλ) / |λ|`. It is exact except where two multipliers of different modulus
//! cross (ρ has a kink there) or the dominant one is defective.

use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map;
use crate::hybrid::Failure;
use crate::models::flat_foot::{Actuation, Geometry};
use crate::studies::limit_cycle::sim_settings;
use crate::studies::spec::FlatFootSpec;
use nalgebra::{Complex, Vector3 as V3};
use nalgebra::{Const, Matrix3, Vector3, U1};
use num_dual::{Derivative, DualSVec64, HyperDualSVec64};
use stride_solvers::Real;

/// Dual directions: 3 states and up to 5 actuation parameters.
pub const DIRECTIONS: usize = 8;
type D = DualSVec64<DIRECTIONS>;

/// Actuation parameters that carry exact derivatives.
pub const DIFFERENTIABLE: [&str; 5] = [
    "actuation.k_ft",
    "actuation.ratio",
    "actuation.k_h",
    "actuation.b_a",
    "actuation.tau_hip",
];

/// Gait quantities with their gradients.
#[derive(Clone, Debug)]
pub struct Sensitivity {
    /// Parameter names, in gradient order.
    pub names: Vec<String>,
    /// Thesis-convention cost of transport and its gradient.
    pub cot: (f64, Vec<f64>),
    /// Thesis-convention Froude number and its gradient.
    pub froude: (f64, Vec<f64>),
    /// `du*/dp` per parameter.
    pub du_dp: Vec<[f64; 3]>,
    /// `H = ∂f/∂u` at the fixed point.
    pub h: Matrix3<f64>,
}

/// Why sensitivities could not be computed.
#[derive(Clone, Debug, thiserror::Error)]
pub enum SensitivityError {
    /// A parameter without dual support.
    #[error("parameter `{0}` has no exact derivative (differentiable: {list})", list = DIFFERENTIABLE.join(", "))]
    NotDifferentiable(String),
    /// The step failed at the fixed point.
    #[error("step map failed at the fixed point: {0}")]
    Step(#[from] Failure),
    /// `I − H` is singular (a Floquet multiplier equals 1).
    #[error("I − H is singular at the fixed point: the cycle is at a fold")]
    Singular,
    /// The dominant multiplier is defective (its left and right eigenvectors are orthogonal),
    /// so the spectral radius is not differentiable.
    #[error("the dominant Floquet multiplier is defective: the spectral radius has no derivative")]
    Defective,
}

fn grad(x: &D) -> [f64; DIRECTIONS] {
    let e = x.eps.unwrap_generic(Const::<DIRECTIONS>, U1);
    std::array::from_fn(|i| e[i])
}

/// The cost of transport (thesis convention) from period, work and advance, any scalar.
pub fn cot_of<S: Real>(g: &Geometry, work: S, advance: S) -> S {
    work / (advance * (2.0 * (g.hip_mass + 2.0 * g.leg_mass) * g.gravity))
}

/// The Froude number (thesis convention), any scalar.
pub fn froude_of<S: Real>(g: &Geometry, period: S, advance: S) -> S {
    let l = g.leg_length;
    let step_length = advance * (2.0 / l);
    let step_period = period / (l / g.gravity).sqrt();
    step_length / step_period
}

impl Sensitivity {
    /// [`sensitivities`] of a problem's walker at its fixed point `u`.
    pub fn at(p: &FlatFootSpec, u: &[f64; 3], names: &[String]) -> Result<Self, SensitivityError> {
        sensitivities(
            &p.geometry,
            &p.actuation.actuation(),
            p.fall_angle_deg.to_radians(),
            u,
            names,
            &sim_settings(&p.solver),
        )
    }

    /// [`radius_gradient`] of a problem's walker at the fixed point `u` these sensitivities
    /// were taken at.
    pub fn radius(
        &self,
        p: &FlatFootSpec,
        u: &[f64; 3],
    ) -> Result<(f64, Vec<f64>), SensitivityError> {
        radius_gradient(
            &p.geometry,
            &p.actuation.actuation(),
            p.fall_angle_deg.to_radians(),
            u,
            self,
            &sim_settings(&p.solver),
        )
    }
}

/// `actuation` lifted to scalar `S`, with parameter `names[k]` replaced by `seed(k, value)`.
pub(crate) fn seeded<S: Real>(
    actuation: &Actuation<f64>,
    names: &[String],
    seed: impl Fn(usize, f64) -> S,
) -> Result<Actuation<S>, SensitivityError> {
    let mut act: Actuation<S> = actuation.lift();
    for (k, name) in names.iter().enumerate() {
        if k >= DIRECTIONS - 3 {
            return Err(SensitivityError::NotDifferentiable(name.clone()));
        }
        match name.as_str() {
            "actuation.k_ft" => act.k_ft = seed(k, actuation.k_ft),
            "actuation.ratio" => act.ratio = seed(k, actuation.ratio),
            "actuation.k_h" => act.k_h = seed(k, actuation.k_h),
            "actuation.b_a" => act.b_a = seed(k, actuation.b_a),
            "actuation.tau_hip" => act.tau_hip = seed(k, actuation.tau_hip),
            other => return Err(SensitivityError::NotDifferentiable(other.to_string())),
        }
    }
    Ok(act)
}

/// Sensitivities at the fixed point `u` of a walker, for the named actuation parameters.
pub fn sensitivities(
    geometry: &Geometry,
    actuation: &Actuation<f64>,
    fall_angle: f64,
    u: &[f64; 3],
    names: &[String],
    settings: &SimSettings,
) -> Result<Sensitivity, SensitivityError> {
    let act = seeded(actuation, names, |k, v| D::from_re(v).derivative(3 + k))?;
    let walker = Walker {
        geometry: geometry.clone(),
        actuation: act,
        fall_angle,
    };
    let us: [D; 3] = std::array::from_fn(|i| D::from_re(u[i]).derivative(i));
    let st = step_map::step(&walker, &us, settings, None)?;
    let mut h = Matrix3::zeros();
    let mut fp = vec![Vector3::zeros(); names.len()];
    for (r, x) in st.u_next.iter().enumerate() {
        let g = grad(x);
        for c in 0..3 {
            h[(r, c)] = g[c];
        }
        for (k, col) in fp.iter_mut().enumerate() {
            col[r] = g[3 + k];
        }
    }
    let a = Matrix3::identity() - h;
    let lu = a.lu();
    let du: Vec<Vector3<f64>> = fp
        .iter()
        .map(|b| lu.solve(b).ok_or(SensitivityError::Singular))
        .collect::<Result<_, _>>()?;
    let total = |x: D| -> (f64, Vec<f64>) {
        let g = grad(&x);
        let d = (0..names.len())
            .map(|k| g[3 + k] + (0..3).map(|j| g[j] * du[k][j]).sum::<f64>())
            .collect();
        (x.re, d)
    };
    Ok(Sensitivity {
        names: names.to_vec(),
        cot: total(cot_of(geometry, st.work, st.advance)),
        froude: total(froude_of(geometry, st.period, st.advance)),
        du_dp: du.iter().map(|v| [v[0], v[1], v[2]]).collect(),
        h,
    })
}

/// A complex 3-vector (eigenvectors of the step-map Jacobian).
type CVector = V3<Complex<f64>>;

/// Hyper-dual scalar of [`radius_gradient`]: 3 state directions × 3 total parameter directions.
type Hd = HyperDualSVec64<3, 3>;

/// Spectral radius of the step map at the fixed point and its total derivative with respect to
/// the parameters of `s` (see the [module documentation](self)).
pub fn radius_gradient(
    geometry: &Geometry,
    actuation: &Actuation<f64>,
    fall_angle: f64,
    u: &[f64; 3],
    s: &Sensitivity,
    settings: &SimSettings,
) -> Result<(f64, Vec<f64>), SensitivityError> {
    let n = s.names.len();
    // dH/dp_k, three parameters per step map.
    let mut dh = vec![Matrix3::<f64>::zeros(); n];
    for chunk in (0..n).collect::<Vec<_>>().chunks(3) {
        let names: Vec<String> = chunk.iter().map(|&k| s.names[k].clone()).collect();
        let act = seeded(actuation, &names, |j, v| Hd::from_re(v).derivative2(j))?;
        let walker = Walker {
            geometry: geometry.clone(),
            actuation: act,
            fall_angle,
        };
        let us: [Hd; 3] = std::array::from_fn(|i| {
            let mut along = nalgebra::RowSVector::<f64, 3>::zeros();
            for (j, &k) in chunk.iter().enumerate() {
                along[j] = s.du_dp[k][i];
            }
            Hd::new(
                u[i],
                Derivative::some(V3::ith(i, 1.0)),
                Derivative::some(along),
                Derivative::none(),
            )
        });
        let st = step_map::step(&walker, &us, settings, None)?;
        for (r, x) in st.u_next.iter().enumerate() {
            let mixed = x.eps1eps2.unwrap_generic(Const::<3>, Const::<3>);
            for (j, &k) in chunk.iter().enumerate() {
                for c in 0..3 {
                    dh[k][(r, c)] = mixed[(c, j)];
                }
            }
        }
    }
    radius_derivatives(&s.h, &dh).ok_or(SensitivityError::Defective)
}

/// Spectral radius of `h` and its derivatives along the perturbations `dh` (first-order
/// perturbation of the dominant eigenvalue), or `None` when that eigenvalue is defective.
fn radius_derivatives(h: &Matrix3<f64>, dh: &[Matrix3<f64>]) -> Option<(f64, Vec<f64>)> {
    let (lambda, v, w) = dominant_eigenpair(h)?;
    let rho = lambda.norm();
    let wv = w.dot(&v);
    let grad = dh
        .iter()
        .map(|d| {
            let dc = d.map(|x| Complex::new(x, 0.0));
            let dl = w.dot(&(dc * v)) / wv;
            (lambda.conj() * dl).re / rho
        })
        .collect();
    Some((rho, grad))
}

/// The multiplier of largest modulus (the one with non-negative imaginary part of a complex
/// pair) with its right eigenvector `v` and left eigenvector `w` (`wᵀH = λwᵀ`), or `None`
/// when `wᵀv` vanishes (defective) or `H` is not finite.
fn dominant_eigenpair(h: &Matrix3<f64>) -> Option<(Complex<f64>, CVector, CVector)> {
    let eig = h.complex_eigenvalues();
    let lambda = eig
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()).then(a.im.total_cmp(&b.im)))?;
    if !lambda.norm().is_finite() || lambda.norm() == 0.0 {
        return None;
    }
    let a = h.map(|x| Complex::new(x, 0.0)) - Matrix3::from_diagonal_element(lambda);
    // A rank-2 matrix's null vector is the cross product of two independent rows (right) or
    // columns (left); take the best-conditioned pair.
    let null = |vs: [CVector; 3]| {
        [(0, 1), (0, 2), (1, 2)]
            .iter()
            .map(|&(i, j)| vs[i].cross(&vs[j]))
            .max_by(|x, y| x.norm().total_cmp(&y.norm()))
            .map(|x| x / Complex::new(x.norm(), 0.0))
    };
    let v = null(std::array::from_fn(|i| a.row(i).transpose()))?;
    let w = null(std::array::from_fn(|i| a.column(i).into_owned()))?;
    (w.dot(&v).norm() > 1e-8).then_some((lambda, v, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// d ρ / dt of `h + t·d` by central differences of the spectral radius.
    fn fd(h: &Matrix3<f64>, d: &Matrix3<f64>) -> f64 {
        let rho = |t: f64| {
            (h + d * t)
                .complex_eigenvalues()
                .iter()
                .map(|l| l.norm())
                .fold(0.0, f64::max)
        };
        let e = 1e-6;
        (rho(e) - rho(-e)) / (2.0 * e)
    }

    #[test]
    fn radius_derivative_of_a_complex_pair_matches_central_differences() {
        // Rotation–scaling block (multipliers 0.6 ± 0.5i) coupled to a small real mode.
        let h = Matrix3::new(0.6, -0.5, 0.1, 0.5, 0.6, 0.0, 0.2, 0.1, 0.05);
        let dirs = [
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            Matrix3::new(0.0, 0.3, -0.2, 0.1, 0.0, 0.4, 0.0, -0.5, 1.0),
        ];
        let (rho, g) = radius_derivatives(&h, &dirs).unwrap();
        let exact = h
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        assert!((rho - exact).abs() < 1e-12);
        for (d, gi) in dirs.iter().zip(&g) {
            let f = fd(&h, d);
            assert!((gi - f).abs() < 1e-7, "{gi} vs {f}");
            assert!(f.abs() > 1e-3, "direction must move ρ");
        }
    }

    #[test]
    fn radius_derivative_of_a_real_multiplier_matches_central_differences() {
        let h = Matrix3::new(0.7, 0.2, 0.0, 0.1, -0.4, 0.3, 0.0, 0.2, 0.1);
        let d = Matrix3::new(0.2, -1.0, 0.5, 0.3, 0.0, 0.1, -0.4, 0.2, 0.3);
        let (_, g) = radius_derivatives(&h, std::slice::from_ref(&d)).unwrap();
        let f = fd(&h, &d);
        assert!((g[0] - f).abs() < 1e-7, "{} vs {f}", g[0]);
    }

    #[test]
    fn a_defective_dominant_multiplier_has_no_derivative() {
        // Jordan block: λ = 0.8 twice with one eigenvector.
        let h = Matrix3::new(0.8, 1.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 0.1);
        assert!(radius_derivatives(&h, &[Matrix3::identity()]).is_none());
    }
}
