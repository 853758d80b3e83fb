//! Step 5 of the framework (Sec. 2.2.6.2) and the checks of Sec. 2.3.1 on the full biped:
//! inverse kinematics with the knees forward, joint rates and accelerations through the
//! task-space Jacobian, and inverse-dynamics torques on the five-link model.
//!
//! At each node the task-space motion is known to second order: `X, Ẋ, Ẍ` and `x, ẋ, ẍ` from
//! the BVP, the heights through the paths (second-order dual numbers give `Ż = Z'Ẋ` and
//! `Z̈ = Z''Ẋ² + Z'Ẍ`), `θ_3 ≡ 0` (Eq. 2.10). Then `θ` by
//! [`FiveLink::posture`], `θ̇ = J*⁻¹ 𝕏̇`, `θ̈ = J*⁻¹ (𝕏̈ − J̇* θ̇)` and `τ = B⁻¹ (D θ̈ + h)`.

use super::boundary::task_kinematics;
use super::bvp::FrameworkNode;
use super::pendulum::Paths;
use super::FrameworkError;
use crate::models::five_link::{FiveLink, NL};
use crate::planning::metrics::Point;
use nalgebra::SVector;
use num_dual::Dual2_64;

/// Task-space position, velocity and acceleration of a framework node.
pub fn task_motion(paths: &Paths, node: &FrameworkNode) -> [[f64; NL]; 3] {
    let jet = |j: &[f64; 3]| Dual2_64::new(j[0], j[1], j[2]);
    let z_hip = paths.hip.height(jet(&node.hip));
    let z_ankle = paths.ankle.height(jet(&node.ankle));
    [
        [node.hip[0], z_hip.re, node.ankle[0], z_ankle.re, 0.0],
        [node.hip[1], z_hip.v1, node.ankle[1], z_ankle.v1, 0.0],
        [node.hip[2], z_hip.v2, node.ankle[2], z_ankle.v2, 0.0],
    ]
}

/// The full-biped motion of the framework nodes (`N + 1` of them, `N` even), each as a
/// [`Point`] with its composite-Simpson weight.
pub fn joint_motion(
    model: &FiveLink,
    paths: &Paths,
    nodes: &[FrameworkNode],
) -> Result<Vec<Point>, FrameworkError> {
    let n = nodes.len() - 1;
    let h = nodes[n].t / n as f64;
    nodes
        .iter()
        .enumerate()
        .map(|(k, node)| {
            let [pos, vel, acc] = task_motion(paths, node);
            let theta = model
                .posture([pos[0], pos[1]], [pos[2], pos[3]])
                .ok_or(FrameworkError::UnreachableNode(k))?;
            let (_, jac, _) = task_kinematics(model, &theta, &[0.0; NL]);
            let lu = jac.lu();
            let omega: [f64; NL] = lu
                .solve(&SVector::from(vel))
                .ok_or(FrameworkError::SingularTaskJacobian)?
                .into();
            let (_, _, bias) = task_kinematics(model, &theta, &omega);
            let rhs: [f64; NL] = std::array::from_fn(|i| acc[i] - bias[i]);
            let alpha: [f64; NL] = lu
                .solve(&SVector::from(rhs))
                .ok_or(FrameworkError::SingularTaskJacobian)?
                .into();
            let tau = model.inverse_dynamics(&theta, &omega, &alpha);
            let out = model
                .node(&theta, &omega, &tau)
                .map_err(|e| FrameworkError::Dynamics(format!("node {k}: {e}")))?;
            let simpson = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            Ok(Point {
                t: node.t,
                k,
                midpoint: false,
                theta,
                omega,
                tau,
                out,
                weight: simpson * h / 3.0,
            })
        })
        .collect()
}
