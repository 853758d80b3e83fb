//! The reported metrics of the benchmark (`docs/five_link_nlp.md`, Section 6) on a solution vector.
//!
//! Everything is evaluated by the model ([`FiveLink::node`](crate::models::five_link::FiveLink::node),
//! [`FiveLink::impact`](crate::models::five_link::FiveLink::impact)) at the
//! collocation points of the solution: the nodes, and for Hermite–Simpson also the interval
//! midpoints `(x_{m,k}, τ_{m,k})`. Integrals use the objective's quadrature, i.e. the weights of
//! [`Transcription::quadrature_weights`](stride_solvers::collocation::Transcription::quadrature_weights):
//! the trapezoid on the nodes for trap, Simpson with the midpoints for hs. Maxima and minima
//! run over all collocation points. The joint powers are the model's `τ_j q̇_j`, not the work
//! slacks `p − n` (they agree only where the work rows hold).
//!
//! Conventions (benchmark Section 9.1): the distance per step period is `D = 2 S_L`; the
//! `*_hipdist` variants use the hip's actual advance `S_L`.

use super::nlp::GaitNlp;
use super::GaitSpec;
use crate::models::five_link::{NodeOutputs, NL};
use serde::Serialize;

/// Leg length \[m\] of [`PlanMetrics::froude_leg065`]: the benchmark's alternative to
/// `l_1 + l_2`, the hip height of its cases.
pub const ALTERNATIVE_LEG_LENGTH: f64 = 0.65;

/// Why the metrics could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The solution vector has non-finite entries or the model failed on it.
    #[error("model evaluation failed at {0} (non-finite or singular)")]
    Evaluation(String),
}

/// One collocation point of a solution: a node, or the Hermite–Simpson midpoint of an interval.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    /// Time `t` \[s\] (`k h` at a node, `(k + ½) h` at a midpoint).
    pub t: f64,
    /// Node index, or the interval index of a midpoint.
    pub k: usize,
    /// Whether the point is an HS midpoint.
    pub midpoint: bool,
    /// Link angles `θ` \[rad\].
    pub theta: [f64; NL],
    /// Angular rates `θ̇` \[rad/s\].
    pub omega: [f64; NL],
    /// Joint torques `τ` \[N·m\].
    pub tau: [f64; NL],
    /// Model outputs at `(θ, θ̇, τ)`: accelerations, ground force, `Ḣ`, positions, powers.
    pub out: NodeOutputs<f64>,
    /// Weight of the point in the objective's quadrature \[s\].
    pub weight: f64,
}

impl Point {
    /// Signed friction ratio `F_x / F_z`.
    pub fn friction_ratio(&self) -> f64 {
        self.out.grf[0] / self.out.grf[1]
    }

    /// Normalized CMP–ZMP separation `|Ḣ / F_z| / L_f` for foot length `foot_length` \[m\].
    pub fn cmp_zmp_ratio(&self, foot_length: f64) -> f64 {
        (self.out.hdot / self.out.grf[1]).abs() / foot_length
    }
}

/// The collocation points of `w` in time order (node 0, midpoint 0, node 1, …), each with its
/// quadrature weight.
pub fn points(nlp: &GaitNlp, w: &[f64]) -> Result<Vec<Point>, MetricsError> {
    let spec = nlp.spec();
    let n = spec.intervals;
    let h = nlp.h();
    let (node_w, mid_w) = nlp
        .transcription()
        .quadrature_weights(&vec![h; n])
        .map_err(|e| MetricsError::Evaluation(e.to_string()))?;
    let point = |t: f64, k: usize, midpoint: bool, z: [f64; 15], weight: f64| {
        let theta: [f64; NL] = std::array::from_fn(|i| z[i]);
        let omega: [f64; NL] = std::array::from_fn(|i| z[NL + i]);
        let tau: [f64; NL] = std::array::from_fn(|i| z[2 * NL + i]);
        let at = || format!("{} {k}", if midpoint { "midpoint" } else { "node" });
        if !z.iter().all(|v| v.is_finite()) {
            return Err(MetricsError::Evaluation(at()));
        }
        let out = spec
            .model
            .node(&theta, &omega, &tau)
            .map_err(|_| MetricsError::Evaluation(at()))?;
        Ok(Point {
            t,
            k,
            midpoint,
            theta,
            omega,
            tau,
            out,
            weight,
        })
    };
    let mids = nlp
        .mid_outputs(w)
        .ok_or_else(|| MetricsError::Evaluation("the HS midpoints".into()))?;
    let mut pts = Vec::with_capacity(n + 1 + mids.len());
    for k in 0..=n {
        pts.push(point(
            k as f64 * h,
            k,
            false,
            nlp.node_input(w, k),
            node_w[k],
        )?);
        if let Some((z, _)) = mids.get(k) {
            pts.push(point((k as f64 + 0.5) * h, k, true, *z, mid_w[k])?);
        }
    }
    Ok(pts)
}

/// The metrics of benchmark Section 6 (plus per-joint work and torque peaks).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanMetrics {
    /// Mechanical cost of transport `Σ_j ∫|τ_j q̇_j| dt / (W · 2 S_L)` \[-\].
    pub cot_mech: f64,
    /// The same per hip distance `S_L`: `Σ_j ∫|τ_j q̇_j| dt / (W · S_L)` \[-\].
    pub cot_mech_hipdist: f64,
    /// Positive work only: `Σ_j ∫max(τ_j q̇_j, 0) dt / (W · 2 S_L)` \[-\].
    pub cot_positive_work: f64,
    /// `∫ Σ_j τ_j² dt` \[N²·m²·s\].
    pub int_tau2: f64,
    /// Froude number `(2 S_L / T) / √(g (l_1 + l_2))` \[-\].
    pub froude: f64,
    /// Froude number with leg length [`ALTERNATIVE_LEG_LENGTH`] \[-\].
    pub froude_leg065: f64,
    /// Froude number at the hip speed `S_L / T`: `(S_L / T) / √(g (l_1 + l_2))` \[-\].
    pub froude_hipdist: f64,
    /// Smallest ZMP `−τ_1 / F_z` \[m\] from the stance ankle.
    pub zmp_min: f64,
    /// Largest ZMP \[m\].
    pub zmp_max: f64,
    /// Largest `|ZMP|` \[m\].
    pub zmp_max_excursion: f64,
    /// Largest normalized CMP–ZMP separation `|Ḣ / F_z| / L_f` \[-\].
    pub cmp_zmp_ratio_max: f64,
    /// Largest `|F_x / F_z|` \[-\].
    pub friction_ratio_max: f64,
    /// Smallest `F_z / W` \[-\].
    pub min_fz_over_weight: f64,
    /// Touchdown impulse of the ground on the landing foot `(Λ_x, Λ_z)` \[N·s\].
    pub impact_impulse: [f64; 2],
    /// Vertical velocity of the old stance ankle right after touchdown \[m/s\] (≥ 0: it lifts
    /// off).
    pub impact_old_stance_vz: f64,
    /// Kinetic energy lost in the touchdown impact \[J\].
    #[serde(rename = "impact_ke_loss_J")]
    pub impact_ke_loss_j: f64,
    /// Swing-ankle velocity right before touchdown `(v_x, v_z)` \[m/s\].
    pub touchdown_swing_velocity: [f64; 2],
    /// Positive work per joint `∫max(τ_j q̇_j, 0) dt` \[J\] (stance ankle, stance knee, stance hip,
    /// swing hip, swing knee).
    pub joint_positive_work: [f64; NL],
    /// Absolute work per joint `∫|τ_j q̇_j| dt` \[J\].
    pub joint_abs_work: [f64; NL],
    /// Peak torque per joint `max |τ_j|` \[N·m\].
    pub joint_torque_peak: [f64; NL],
}

/// The metrics of the solution whose collocation points are `points` (from [`points`]).
pub fn metrics(spec: &GaitSpec, points: &[Point]) -> Result<PlanMetrics, MetricsError> {
    let model = &spec.model;
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return Err(MetricsError::Evaluation("an empty solution".into()));
    };
    debug_assert!(!first.midpoint && !last.midpoint);
    let integral = |f: &dyn Fn(&Point) -> f64| points.iter().map(|p| p.weight * f(p)).sum::<f64>();
    let per_joint = |f: fn(f64) -> f64| -> [f64; NL] {
        std::array::from_fn(|j| integral(&|p: &Point| f(p.out.power[j])))
    };
    let joint_positive_work = per_joint(|p| p.max(0.0));
    let joint_abs_work = per_joint(f64::abs);
    let max = |f: &dyn Fn(&Point) -> f64| points.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    let min = |f: &dyn Fn(&Point) -> f64| points.iter().map(f).fold(f64::INFINITY, f64::min);

    let weight = model.weight();
    let cost = |work: f64, distance: f64| work / (weight * distance);
    let abs_work: f64 = joint_abs_work.iter().sum();
    let froude = |distance: f64, leg: f64| distance / spec.period / (model.gravity * leg).sqrt();

    let impact = model
        .impact(&last.theta, &last.omega)
        .map_err(|_| MetricsError::Evaluation("the touchdown impact".into()))?;
    Ok(PlanMetrics {
        cot_mech: cost(abs_work, spec.distance()),
        cot_mech_hipdist: cost(abs_work, spec.step_length),
        cot_positive_work: cost(joint_positive_work.iter().sum(), spec.distance()),
        int_tau2: integral(&|p| p.tau.iter().map(|t| t * t).sum()),
        froude: froude(spec.distance(), model.leg_length()),
        froude_leg065: froude(spec.distance(), ALTERNATIVE_LEG_LENGTH),
        froude_hipdist: froude(spec.step_length, model.leg_length()),
        zmp_min: min(&|p| p.out.zmp()),
        zmp_max: max(&|p| p.out.zmp()),
        zmp_max_excursion: max(&|p| p.out.zmp().abs()),
        cmp_zmp_ratio_max: max(&|p| p.cmp_zmp_ratio(model.foot_length())),
        friction_ratio_max: max(&|p| p.friction_ratio().abs()),
        min_fz_over_weight: min(&|p| p.out.grf[1] / weight),
        impact_impulse: impact.impulse,
        impact_old_stance_vz: impact.old_stance_velocity[1],
        impact_ke_loss_j: impact.energy_before - impact.energy_after,
        touchdown_swing_velocity: impact.touchdown_velocity,
        joint_positive_work,
        joint_abs_work,
        joint_torque_peak: std::array::from_fn(|j| max(&|p| p.tau[j].abs())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::five_link::joint_rates;
    use crate::planning::guess::initial_guess;
    use crate::planning::Scheme;

    fn guess_points(spec: GaitSpec) -> (GaitNlp, Vec<f64>, Vec<Point>) {
        let nlp = GaitNlp::new(spec).unwrap();
        let w = initial_guess(&nlp).unwrap();
        let pts = points(&nlp, &w).unwrap();
        (nlp, w, pts)
    }

    #[test]
    fn froude_numbers_match_section_9() {
        // Sec. 9.1: (0.3/1.5)/√(9.81·0.7) = 0.076, 0.079 with leg 0.65; Sec. 9.2: 0.114 / 0.119.
        for (spec, fr, fr65) in [
            (GaitSpec::reference(4, Scheme::Trap), 0.076, 0.079),
            (GaitSpec::fast(4, Scheme::Trap), 0.114, 0.119),
        ] {
            let (_, _, pts) = guess_points(spec.clone());
            let m = metrics(&spec, &pts).unwrap();
            assert!((m.froude - fr).abs() < 5e-4, "{}", m.froude);
            assert!((m.froude_leg065 - fr65).abs() < 5e-4, "{}", m.froude_leg065);
            assert!((m.froude_hipdist - m.froude / 2.0).abs() < 1e-15);
        }
    }

    #[test]
    fn trapezoidal_cot_is_the_work_integral_of_the_node_powers() {
        let spec = GaitSpec::reference(20, Scheme::Trap);
        let (nlp, w, pts) = guess_points(spec.clone());
        assert_eq!(pts.len(), 21);
        let m = metrics(&spec, &pts).unwrap();
        // Trapezoid of Σ_j |τ_j (Bᵀω)_j| straight from the variables.
        let h = spec.period / 20.0;
        let node_abs = |k: usize| -> f64 {
            let om = std::array::from_fn(|i| w[nlp.omega(k, i)]);
            let rates = joint_rates(&om);
            (0..NL).map(|j| (w[nlp.tau(k, j)] * rates[j]).abs()).sum()
        };
        let work: f64 = (0..20)
            .map(|k| h / 2.0 * (node_abs(k) + node_abs(k + 1)))
            .sum();
        let direct = work / (spec.model.weight() * 0.3);
        assert!(
            (m.cot_mech - direct).abs() < 1e-13 * direct,
            "{} vs {direct}",
            m.cot_mech
        );
        assert!((m.cot_mech_hipdist - 2.0 * m.cot_mech).abs() < 1e-14);
        assert!(m.cot_positive_work < m.cot_mech && m.cot_positive_work > 0.0);
        // The guess's slacks are the positive and negative parts of the powers, so the slack
        // objective term equals the |work| integral too.
        let slacks: f64 = pts
            .iter()
            .map(|p| {
                let k = p.k;
                p.weight
                    * (0..NL)
                        .map(|j| w[nlp.pos_work(k, j)] + w[nlp.neg_work(k, j)])
                        .sum::<f64>()
            })
            .sum();
        assert!((slacks - work).abs() < 1e-12 * work);
        // Per-joint peaks and work add up.
        assert!((m.joint_abs_work.iter().sum::<f64>() - work).abs() < 1e-12 * work);
        for j in 0..NL {
            let peak = (0..=20).map(|k| w[nlp.tau(k, j)].abs()).fold(0.0, f64::max);
            assert_eq!(m.joint_torque_peak[j], peak);
        }
    }

    #[test]
    fn simpson_uses_the_midpoints() {
        let spec = GaitSpec::reference(8, Scheme::Hs);
        let (nlp, w, pts) = guess_points(spec.clone());
        assert_eq!(pts.len(), 17);
        assert!(pts.windows(2).all(|p| p[1].t > p[0].t));
        let h = nlp.h();
        // ∫ τ² by Simpson from the node torques and the midpoint torque variables.
        let tau2 = |k: usize, mid: bool| -> f64 {
            (0..NL)
                .map(|j| {
                    w[if mid {
                        nlp.tau_mid(k, j)
                    } else {
                        nlp.tau(k, j)
                    }]
                    .powi(2)
                })
                .sum()
        };
        let direct: f64 = (0..8)
            .map(|k| h / 6.0 * (tau2(k, false) + 4.0 * tau2(k, true) + tau2(k + 1, false)))
            .sum();
        let m = metrics(&spec, &pts).unwrap();
        assert!((m.int_tau2 - direct).abs() < 1e-12 * direct);
        // Midpoints carry the midpoint torque variables and lie halfway in time.
        let mid = pts.iter().find(|p| p.midpoint && p.k == 3).unwrap();
        assert_eq!(mid.tau[2], w[nlp.tau_mid(3, 2)]);
        assert!((mid.t - 3.5 * h).abs() < 1e-15);
    }

    #[test]
    fn ground_metrics_and_impact_are_the_models() {
        let spec = GaitSpec::reference(20, Scheme::Trap);
        let (nlp, w, pts) = guess_points(spec.clone());
        let m = metrics(&spec, &pts).unwrap();
        let zmps: Vec<f64> = pts.iter().map(|p| -p.tau[0] / p.out.grf[1]).collect();
        let lo = zmps.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = zmps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!((m.zmp_min, m.zmp_max), (lo, hi));
        assert_eq!(m.zmp_max_excursion, lo.abs().max(hi.abs()));
        assert!(m.min_fz_over_weight > 0.0 && m.friction_ratio_max >= 0.0);
        // The impulse is the NLP's impact atom.
        let imp = nlp.impact_outputs(&w).unwrap();
        assert_eq!(m.impact_impulse, [imp[NL], imp[NL + 1]]);
        assert!(m.impact_ke_loss_j >= 0.0, "a plastic impact loses energy");
        let mut bad = w.clone();
        bad[nlp.theta(4, 1)] = f64::NAN;
        assert!(points(&nlp, &bad).is_err());
    }
}
