//! Boundary conditions of the framework (Sec. 2.2.6.1): the postures of Table 2.1 and the
//! velocities at `t = T⁻` that the impact map turns into the chosen initial velocities
//! (Eq. 2.23).
//!
//! The task-space variables are `𝕏 = (X_hip, Z_hip, x_ankle, z_ankle, θ_3)` (Eq. 2.9), with
//! the five-link model's conventions (origin at the stance ankle, angles from the upward
//! vertical). Their Jacobian `J*` with respect to the link angles comes from the model's
//! kinematics by automatic differentiation ([`crate::mechanics::point_states`]).
//!
//! Eq. 2.23 in steps, with `Δ` the plastic impact map of the model (post-impact rates as a
//! linear function of the pre-impact ones at the touchdown posture `θ_B`) and `S` the
//! relabelling of the rates (the order of the links reversed):
//! 1. `θ̇_A = J*(θ_A)⁻¹ 𝕏̇(0)`, the rates that start the step;
//! 2. `θ̇_B = Δ⁻¹ S⁻¹ θ̇_A`, the rates right before touchdown that the impact and the
//!    relabelling turn into `θ̇_A` (the thesis's matrix `A` of Eq. 2.22 is `Δ⁻¹ S⁻¹`);
//! 3. `𝕏̇(T⁻) = J*(θ_B) θ̇_B`.

use super::FrameworkError;
use crate::mechanics::point_states;
use crate::models::five_link::{FiveLink, Impact, SingleSupport, HIP, NL, SWING_ANKLE};
use nalgebra::{SMatrix, SVector};
use num_dual::DualSVec64;
use serde::Serialize;

/// Names and units of the task-space velocities, in order.
pub const TASK_RATE_NAMES: [&str; NL] = [
    "Ẋ_hip [m/s]",
    "Ż_hip [m/s]",
    "ẋ_ankle [m/s]",
    "ż_ankle [m/s]",
    "θ̇3 [rad/s]",
];

/// Task-space position and velocity at one instant \[m, rad; m/s, rad/s\].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TaskState {
    /// `𝕏`.
    pub position: [f64; NL],
    /// `𝕏̇`.
    pub velocity: [f64; NL],
}

/// Joint-space state \[rad, rad/s\].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JointState {
    /// Link angles `θ`.
    pub angles: [f64; NL],
    /// Rates `θ̇`.
    pub rates: [f64; NL],
}

/// The boundary conditions of Table 2.3 and the joint states at `A` and `B` (Table 2.4).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct BoundaryConditions {
    /// `t = 0`.
    pub start: TaskState,
    /// `t = T⁻`, right before touchdown.
    pub before_impact: TaskState,
    /// `t = T_S⁺`, after impact and relabelling (equal to `start` when the map is exact).
    pub after_switch: TaskState,
    /// Joint state at `A` (`t = 0`).
    pub joint_start: JointState,
    /// Joint state at `B` (`t = T⁻`).
    pub joint_before_impact: JointState,
    /// Impulse of the ground on the landing foot `(Λ_x, Λ_z)` \[N·s\].
    pub impulse: [f64; 2],
    /// Velocity of the old stance ankle right after touchdown \[m/s\] (`v_z ≥ 0`: it lifts off).
    pub old_stance_velocity: [f64; 2],
    /// Kinetic energy lost in the touchdown \[J\].
    pub impact_energy_loss: f64,
}

/// Task-space position `𝕏(θ)`, Jacobian `J* = ∂𝕏/∂θ` and `J̇* θ̇` at `(θ, θ̇)`.
pub fn task_kinematics(
    model: &FiveLink,
    angles: &[f64; NL],
    rates: &[f64; NL],
) -> ([f64; NL], SMatrix<f64, NL, NL>, [f64; NL]) {
    let pts = point_states(&SingleSupport(model), angles, rates);
    let mut jac = SMatrix::<f64, NL, NL>::zeros();
    let mut position = [0.0; NL];
    let mut bias = [0.0; NL];
    for (row, (point, axis)) in [(HIP, 0), (HIP, 1), (SWING_ANKLE, 0), (SWING_ANKLE, 1)]
        .into_iter()
        .enumerate()
    {
        position[row] = pts.pos[point][axis];
        bias[row] = pts.jdot_qdot[point][axis];
        for c in 0..NL {
            jac[(row, c)] = pts.jac[point][axis][c];
        }
    }
    position[4] = angles[2];
    jac[(4, 2)] = 1.0;
    (position, jac, bias)
}

/// Rates `θ̇ = J*⁻¹ 𝕏̇` of a task velocity at posture `θ`.
pub fn joint_rates(
    model: &FiveLink,
    angles: &[f64; NL],
    task_velocity: &[f64; NL],
) -> Result<[f64; NL], FrameworkError> {
    let (_, jac, _) = task_kinematics(model, angles, &[0.0; NL]);
    let v = jac
        .lu()
        .solve(&SVector::<f64, NL>::from(*task_velocity))
        .ok_or(FrameworkError::SingularTaskJacobian)?;
    Ok(v.into())
}

/// The plastic impact map `Δ` at touchdown posture `θ`: `θ̇⁺ = Δ θ̇⁻` (linear in the
/// pre-impact rates; its columns by forward-mode AD of [`FiveLink::impact`]).
pub fn impact_map(
    model: &FiveLink,
    angles: &[f64; NL],
) -> Result<SMatrix<f64, NL, NL>, FrameworkError> {
    let theta: [DualSVec64<NL>; NL] = angles.map(DualSVec64::from_re);
    let omega: [DualSVec64<NL>; NL] =
        std::array::from_fn(|i| DualSVec64::from_re(0.0).derivative(i));
    let imp = model
        .impact(&theta, &omega)
        .map_err(|e| FrameworkError::Impact(e.to_string()))?;
    let mut delta = SMatrix::<f64, NL, NL>::zeros();
    for (r, rate) in imp.rates.iter().enumerate() {
        if let Some(d) = &rate.eps.0 {
            for c in 0..NL {
                delta[(r, c)] = d[c];
            }
        }
    }
    Ok(delta)
}

/// The rates right before touchdown at `θ_B` that impact and relabelling turn into `θ̇_A`.
pub fn pre_impact_rates(
    model: &FiveLink,
    touchdown: &[f64; NL],
    start_rates: &[f64; NL],
) -> Result<[f64; NL], FrameworkError> {
    let delta = impact_map(model, touchdown)?;
    // Relabelling reverses the link order, so S⁻¹ = S.
    let mut post = *start_rates;
    post.reverse();
    let pre = delta
        .lu()
        .solve(&SVector::<f64, NL>::from(post))
        .ok_or(FrameworkError::ImpactNotInvertible)?;
    Ok(pre.into())
}

/// Table 2.1's postures (knee-forward inverse kinematics) and the velocities for step length
/// `S_L`, hip height `Z_hip*` and initial task velocity `𝕏̇(0)`: at `T⁻` either Eq. 2.23's
/// (`pre_impact_velocity` `None`) or the given task velocity, whose impact and relabelling
/// then show in [`BoundaryConditions::after_switch`] how far from periodic it is.
pub fn boundary_conditions(
    model: &FiveLink,
    step_length: f64,
    hip_height: f64,
    initial_velocity: &[f64; NL],
    pre_impact_velocity: Option<&[f64; NL]>,
) -> Result<BoundaryConditions, FrameworkError> {
    let sl = step_length;
    let reach = |hip: [f64; 2], ankle: [f64; 2], at: &'static str| {
        model
            .posture(hip, ankle)
            .ok_or(FrameworkError::Unreachable(at))
    };
    let theta_a = reach([-sl / 2.0, hip_height], [-sl, 0.0], "t = 0")?;
    let theta_b = reach([sl / 2.0, hip_height], [sl, 0.0], "t = T⁻")?;
    let omega_a = joint_rates(model, &theta_a, initial_velocity)?;
    let omega_b = match pre_impact_velocity {
        None => pre_impact_rates(model, &theta_b, &omega_a)?,
        Some(v) => joint_rates(model, &theta_b, v)?,
    };
    let task = |theta: &[f64; NL], omega: &[f64; NL]| {
        let (position, jac, _) = task_kinematics(model, theta, omega);
        TaskState {
            position,
            velocity: (jac * SVector::<f64, NL>::from(*omega)).into(),
        }
    };
    let impact: Impact<f64> = model
        .impact(&theta_b, &omega_b)
        .map_err(|e| FrameworkError::Impact(e.to_string()))?;
    let theta_switched = crate::models::five_link::relabel_angles(&theta_b);
    let mut omega_switched = impact.rates;
    omega_switched.reverse();
    Ok(BoundaryConditions {
        start: task(&theta_a, &omega_a),
        before_impact: task(&theta_b, &omega_b),
        after_switch: task(&theta_switched, &omega_switched),
        joint_start: JointState {
            angles: theta_a,
            rates: omega_a,
        },
        joint_before_impact: JointState {
            angles: theta_b,
            rates: omega_b,
        },
        impulse: impact.impulse,
        old_stance_velocity: impact.old_stance_velocity,
        impact_energy_loss: impact.energy_before - impact.energy_after,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::gcipm::THESIS_INITIAL_VELOCITY;

    fn reference() -> BoundaryConditions {
        boundary_conditions(
            &FiveLink::default(),
            0.15,
            0.65,
            &THESIS_INITIAL_VELOCITY,
            None,
        )
        .unwrap()
    }

    #[test]
    fn the_impact_and_relabelling_return_the_initial_state() {
        let bc = reference();
        for i in 0..NL {
            assert!((bc.after_switch.position[i] - bc.start.position[i]).abs() < 1e-12);
            assert!(
                (bc.after_switch.velocity[i] - bc.start.velocity[i]).abs() < 1e-12,
                "{i}"
            );
            assert!((bc.start.velocity[i] - THESIS_INITIAL_VELOCITY[i]).abs() < 1e-14);
        }
        // Table 2.1's postures.
        let p = bc.start.position;
        assert!((p[0] + 0.075).abs() < 1e-12 && (p[1] - 0.65).abs() < 1e-12);
        assert!((p[2] + 0.15).abs() < 1e-12 && p[3].abs() < 1e-12 && p[4] == 0.0);
        let q = bc.before_impact.position;
        assert!((q[0] - 0.075).abs() < 1e-12 && (q[2] - 0.15).abs() < 1e-12 && q[3].abs() < 1e-12);
    }

    #[test]
    fn task_jacobian_matches_central_differences() {
        let model = FiveLink::default();
        let theta = [0.2, -0.5, 0.05, -3.4, -2.7];
        let (_, jac, _) = task_kinematics(&model, &theta, &[0.0; NL]);
        for c in 0..NL {
            let mut plus = theta;
            let mut minus = theta;
            plus[c] += 1e-6;
            minus[c] -= 1e-6;
            let (pp, _, _) = task_kinematics(&model, &plus, &[0.0; NL]);
            let (pm, _, _) = task_kinematics(&model, &minus, &[0.0; NL]);
            for r in 0..NL {
                let fd = (pp[r] - pm[r]) / 2e-6;
                assert!((jac[(r, c)] - fd).abs() < 1e-8, "({r}, {c})");
            }
        }
    }
}
