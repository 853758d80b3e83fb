//! The thesis's printed numbers of its framework gait (Sec. 2.3.1: Tables 2.3 and 2.4,
//! Eq. 2.26, the cost of transport and Froude number of Sec. 2.3.1.1) beside ours.
//!
//! A printed value counts as *reproduced* when ours rounds to it, i.e. lies within half a unit
//! of its last printed digit (`0.14` is `[0.135, 0.145]`); otherwise the row says by how much
//! it is missed. "About 0.50" is read at its two printed decimals.

pub mod comparison;

use super::thesis_ch4::Interval;
use crate::models::five_link::NL;
use crate::planning::gcipm::FrameworkGait;
use crate::planning::metrics::PlanMetrics;
use serde::Serialize;

/// Table 2.3 at `t = 0` and `t = T⁻`: `X_hip, Z_hip, x_ankle, z_ankle, Ẋ_hip, Ż_hip, ẋ_ankle,
/// ż_ankle` \[m, m/s\] (the `t = T_S⁺` column repeats `t = 0`).
pub const TABLE_2_3: [[f64; 8]; 2] = [
    [-0.075, 0.65, -0.15, 0.0, 0.01, 0.01, 0.05, 0.05],
    [0.075, 0.65, 0.15, 0.0, -0.02, -0.03, -0.01, 0.00],
];

/// Row names of Table 2.3.
pub const TABLE_2_3_ROWS: [&str; 8] = [
    "X_hip [m]",
    "Z_hip [m]",
    "x_ankle [m]",
    "z_ankle [m]",
    "Ẋ_hip [m/s]",
    "Ż_hip [m/s]",
    "ẋ_ankle [m/s]",
    "ż_ankle [m/s]",
];

/// Table 2.4 at `A` and `B`: `θ_1, θ_2, θ_4, θ_5` \[rad\] then their rates \[rad/s\].
pub const TABLE_2_4: [[f64; 8]; 2] = [
    [0.20, -0.53, -3.45, -2.72, -0.01, 0.06, -0.26, 0.10],
    [0.43, -0.31, -3.68, -2.94, 0.10, -0.20, -0.18, 0.08],
];

/// Row names of Table 2.4.
pub const TABLE_2_4_ROWS: [&str; 8] = [
    "θ1 [rad]",
    "θ2 [rad]",
    "θ4 [rad]",
    "θ5 [rad]",
    "θ̇1 [rad/s]",
    "θ̇2 [rad/s]",
    "θ̇4 [rad/s]",
    "θ̇5 [rad/s]",
];

/// Links of Table 2.4's rows (0-based; the torso, link 3, is left out).
const TABLE_2_4_LINKS: [usize; 4] = [0, 1, 3, 4];

/// Eq. 2.26: `X_zmp = 0.14 t − 0.09`, `Ḣ_Gy = −0.09 t + 0.06`, as `(a, b, c, d)`.
pub const EQ_2_26: [f64; 4] = [0.14, -0.09, -0.09, 0.06];

/// Decimals printed for every value of Tables 2.3, 2.4 and Eq. 2.26.
pub const DECIMALS: i32 = 2;

/// Mechanical cost of transport "about 0.50" and Froude number "about 0.08" (Sec. 2.3.1.1).
pub const COT: f64 = 0.50;
/// See [`COT`].
pub const FROUDE: f64 = 0.08;

/// ZMP range on the GCIPM, "from −0.09 to 0.12" m, and on the biped, "from −0.08 to 0.13" m.
pub const ZMP_RANGE_GCIPM: [f64; 2] = [-0.09, 0.12];
/// See [`ZMP_RANGE_GCIPM`].
pub const ZMP_RANGE_BIPED: [f64; 2] = [-0.08, 0.13];
/// `Ḣ_Gy` on the GCIPM "varying from 0.06 to −0.08" N·m.
pub const HDOT_RANGE_GCIPM: [f64; 2] = [0.06, -0.08];
/// Upper bounds of the normalized CMP–ZMP separation: "less than 1 %" on the GCIPM, "less than
/// 2 %" on the biped.
pub const CMP_ZMP_BOUND: [f64; 2] = [0.01, 0.02];
/// "The biped will never slip provided that the ground-friction coefficient stays more than
/// 0.1" (Fig. 2.10).
pub const FRICTION_NEEDED: f64 = 0.1;
/// Sec. 2.3.1.1: for Froude 0.12 "the foot length needs to increase for about 20 %".
pub const FOOT_GROWTH: f64 = 0.20;

/// One printed value beside ours.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// What is compared.
    pub quantity: String,
    /// The thesis's value as printed.
    pub thesis: f64,
    /// Ours.
    pub ours: f64,
    /// `ours − thesis`.
    pub difference: f64,
    /// Whether ours rounds to the printed value.
    pub reproduced: bool,
    /// Whether ours was imposed from the thesis's value (an input, not a result).
    pub imposed: bool,
}

impl Row {
    /// Compares `ours` with a value printed with `decimals` decimals.
    pub fn new(quantity: impl Into<String>, thesis: f64, decimals: i32, ours: f64) -> Self {
        Self {
            quantity: quantity.into(),
            thesis,
            ours,
            difference: ours - thesis,
            reproduced: Interval::printed(thesis, decimals).meets(Interval::exact(ours)),
            imposed: false,
        }
    }

    /// Marks the row as an input taken from the thesis.
    pub fn imposed(mut self) -> Self {
        self.imposed = true;
        self
    }
}

/// Table 2.3 (task-space boundary conditions at `t = 0` and `t = T⁻`).
pub fn table_2_3(gait: &FrameworkGait) -> Vec<Row> {
    let b = &gait.boundary;
    let mut rows = Vec::new();
    for (col, (label, state)) in [("t = 0", &b.start), ("t = T⁻", &b.before_impact)]
        .into_iter()
        .enumerate()
    {
        let ours: Vec<f64> = state.position[..4]
            .iter()
            .chain(&state.velocity[..4])
            .copied()
            .collect();
        for (i, name) in TABLE_2_3_ROWS.iter().enumerate() {
            let row = Row::new(
                format!("{name}, {label}"),
                TABLE_2_3[col][i],
                DECIMALS,
                ours[i],
            );
            // Positions are Table 2.1's; the velocities at t = 0 are Eq. 2.25's; at T⁻ they
            // are the problem's unless derived through the impact map.
            let given_at_end = gait.spec.pre_impact_velocity.is_some();
            rows.push(if i < 4 || col == 0 || given_at_end {
                row.imposed()
            } else {
                row
            });
        }
    }
    rows
}

/// Half-widths \[rad/s\] of the rates at `B` that the rounding of Table 2.3's velocities at `T⁻`
/// (two decimals, ±0.005 m/s each) allows: `Σ_j |(J*⁻¹)_ij| · 0.005` at the touchdown posture,
/// in the order of Table 2.4's rate rows.
pub fn rate_rounding_halfwidths(gait: &FrameworkGait) -> [f64; 4] {
    let model = &gait.spec.gait.model;
    let theta = gait.boundary.joint_before_impact.angles;
    let (_, jac, _) = crate::planning::gcipm::boundary::task_kinematics(model, &theta, &[0.0; NL]);
    let inv = jac.try_inverse().unwrap_or_else(nalgebra::SMatrix::zeros);
    TABLE_2_4_LINKS.map(|i| (0..4).map(|j| inv[(i, j)].abs() * 0.005).sum())
}

/// Table 2.4 (joint angles and rates at `A` and `B`).
pub fn table_2_4(gait: &FrameworkGait) -> Vec<Row> {
    let b = &gait.boundary;
    let mut rows = Vec::new();
    for (col, (label, state)) in [("A", &b.joint_start), ("B", &b.joint_before_impact)]
        .into_iter()
        .enumerate()
    {
        let pick = |v: &[f64; NL]| TABLE_2_4_LINKS.map(|i| v[i]);
        let ours: Vec<f64> = pick(&state.angles)
            .into_iter()
            .chain(pick(&state.rates))
            .collect();
        for (i, name) in TABLE_2_4_ROWS.iter().enumerate() {
            rows.push(Row::new(
                format!("{name} at {label}"),
                TABLE_2_4[col][i],
                DECIMALS,
                ours[i],
            ));
        }
    }
    rows
}

/// Eq. 2.26 and the gait's headline numbers (Sec. 2.3.1): profiles, ranges, CoT, Froude.
pub fn gait_numbers(gait: &FrameworkGait, metrics: &PlanMetrics) -> Vec<Row> {
    let p = &gait.profiles;
    let t_end = gait.spec.gait.period;
    let ours = p.coefficients();
    let names = [
        "a of X_zmp = a t + b [m/s]",
        "b [m]",
        "c of Ḣ_Gy = c t + d [N·m/s]",
        "d [N·m]",
    ];
    let mut rows: Vec<Row> = (0..4)
        .map(|i| Row::new(names[i], EQ_2_26[i], DECIMALS, ours[i]))
        .collect();
    rows.extend([
        Row::new(
            "GCIPM ZMP at t = 0 [m]",
            ZMP_RANGE_GCIPM[0],
            2,
            p.zmp_at(0.0),
        ),
        Row::new(
            "GCIPM ZMP at t = T [m]",
            ZMP_RANGE_GCIPM[1],
            2,
            p.zmp_at(t_end),
        ),
        Row::new(
            "GCIPM Ḣ_Gy at t = 0 [N·m]",
            HDOT_RANGE_GCIPM[0],
            2,
            p.momentum_rate_at(0.0),
        ),
        Row::new(
            "GCIPM Ḣ_Gy at t = T [N·m]",
            HDOT_RANGE_GCIPM[1],
            2,
            p.momentum_rate_at(t_end),
        ),
        Row::new(
            "biped ZMP, smallest [m]",
            ZMP_RANGE_BIPED[0],
            2,
            metrics.zmp_min,
        ),
        Row::new(
            "biped ZMP, largest [m]",
            ZMP_RANGE_BIPED[1],
            2,
            metrics.zmp_max,
        ),
        Row::new("mechanical CoT (per 2 S_L)", COT, 2, metrics.cot_mech),
        // Fixed by the inputs S_L and T (not a result of the planner).
        Row::new(
            "Froude number (2 S_L/T, leg 0.7 m)",
            FROUDE,
            2,
            metrics.froude,
        )
        .imposed(),
    ]);
    rows
}

/// The largest `|Ḣ_Gy / F_z| / L_f` of the GCIPM itself: its own `Ḣ` over its vertical
/// ground force `(M + 2m) g + M Z̈_hip + m z̈_ankle`, the measure of "less than 1 %" in
/// Sec. 2.3.1.
pub fn gcipm_cmp_zmp_ratio(gait: &FrameworkGait) -> f64 {
    let model = &gait.spec.gait.model;
    let gcipm = crate::planning::gcipm::pendulum::Gcipm::of(model);
    gait.nodes
        .iter()
        .map(|n| {
            let acc = crate::planning::gcipm::joint_space::task_motion(&gait.paths, n)[2];
            let fz = model.weight() + gcipm.hip_mass * acc[1] + gcipm.swing_leg_mass * acc[3];
            (gait.profiles.momentum_rate_at(n.t) / fz).abs() / model.foot_length()
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::Row;

    #[test]
    fn a_value_is_reproduced_when_it_rounds_to_the_printed_digits() {
        assert!(Row::new("a", 0.14, 2, 0.1383).reproduced);
        assert!(Row::new("a", 0.14, 2, 0.1449).reproduced);
        assert!(!Row::new("a", 0.14, 2, 0.1451).reproduced);
        assert!(!Row::new("b", -0.09, 2, -0.1003).reproduced);
        assert!(Row::new("x", -0.075, 3, -0.07500001).reproduced);
        let r = Row::new("c", -0.09, 2, -0.1121);
        assert!((r.difference + 0.0221).abs() < 1e-12 && !r.imposed && r.imposed().imposed);
    }
}
