//! Exact sensitivities of a limit cycle and its metrics to actuation parameters.
//!
//! One step map is evaluated at the fixed point `u*` on dual numbers carrying 3 state
//! directions and one direction per design parameter. That gives `H = ∂f/∂u`, `∂f/∂p`, and the
//! partial derivatives of the step's period, work and advance. The implicit function theorem at
//! the fixed point then gives `du*/dp = (I − H)⁻¹ ∂f/∂p` and the total derivative of every metric
//! `dm/dp = ∂m/∂p + ∂m/∂u · du*/dp`.

use crate::hybrid::simulate::{Failure, SimSettings, Walker};
use crate::hybrid::step_map;
use crate::models::flat_foot::{Actuation, Geometry};
use nalgebra::{Const, Matrix3, Vector3, U1};
use num_dual::DualSVec64;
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
#[derive(Debug, thiserror::Error)]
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

/// Sensitivities at the fixed point `u` of a walker, for the named actuation parameters.
pub fn sensitivities(
    geometry: &Geometry,
    actuation: &Actuation<f64>,
    fall_angle: f64,
    u: &[f64; 3],
    names: &[String],
    settings: &SimSettings,
) -> Result<Sensitivity, SensitivityError> {
    let mut act: Actuation<D> = actuation.lift();
    for (k, name) in names.iter().enumerate() {
        let dir = 3 + k;
        if k >= DIRECTIONS - 3 {
            return Err(SensitivityError::NotDifferentiable(name.clone()));
        }
        let seed = |v: f64| D::from_re(v).derivative(dir);
        match name.as_str() {
            "actuation.k_ft" => act.k_ft = seed(actuation.k_ft),
            "actuation.ratio" => act.ratio = seed(actuation.ratio),
            "actuation.k_h" => act.k_h = seed(actuation.k_h),
            "actuation.b_a" => act.b_a = seed(actuation.b_a),
            "actuation.tau_hip" => act.tau_hip = seed(actuation.tau_hip),
            other => return Err(SensitivityError::NotDifferentiable(other.to_string())),
        }
    }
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
