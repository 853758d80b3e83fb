//! Re-integration of a solution's torques through the model (benchmark Sections 5 and 8).
//!
//! The torques are reconstructed as the transcription implies ([`TorqueProfile`]): piecewise
//! linear in time between the nodes for trap, the quadratic through `(τ_k, τ_{m,k}, τ_{k+1})`
//! on each interval for hs. From the first node's state `x_0` the single-support dynamics
//! `θ̈ = D(θ)⁻¹(Bτ(t) − h(θ, θ̇))` ([`FiveLink::node`]) are integrated over `[0, T]` by DOP853
//! at `rtol` = [`RTOL`], restarted at every node (where the torque has a kink). The biped is
//! open-loop unstable, so this replay departs from the nodes exponentially in time; a second
//! replay restarts every interval from its own node's state ([`PiecewiseReplay`]) and so
//! measures only what the transcription misses within the intervals.
//!
//! The work integrals are extra ODE states: per joint `∫|τ_j q̇_j| dt` and `∫max(τ_j q̇_j, 0) dt`,
//! and the net work `∫Σ_j τ_j q̇_j dt`. To keep the integrands smooth, every sign change of a
//! joint power is an event located on the dense output (the signed power `s_j τ_j q̇_j` falling
//! through zero); the integration restarts there with the new sign `s_j`, taken from the power,
//! or from its time derivative where the power is zero.

use super::nlp::GaitNlp;
use crate::mechanics::SolveError;
use crate::models::five_link::{joint_rates, FiveLink, NodeOutputs, NL, NX};
use serde::Serialize;
use stride_solvers::ode::{self, Direction, OdeSystem, Stop};

/// Relative tolerance of the re-integration.
pub const RTOL: f64 = 1e-10;
/// Absolute tolerance of the re-integration (rad, rad/s and J).
pub const ATOL: f64 = 1e-12;
/// Below this |power| \[W\] the sign of a joint power is taken from its time derivative.
const SIGN_THRESHOLD: f64 = 1e-9;
/// Power sign changes beyond this many in one interval are treated as chattering (an error).
const MAX_EVENTS_PER_INTERVAL: usize = 1000;

/// Index of `∫|τ_1 q̇_1| dt` in the ODE state (`θ`, `θ̇`, |work| ×5, positive work ×5, net).
const ABS_WORK: usize = NX;
/// Index of `∫max(τ_1 q̇_1, 0) dt`.
const POS_WORK: usize = NX + NL;
/// Index of `∫Σ τ_j q̇_j dt`.
const NET_WORK: usize = NX + 2 * NL;
/// Size of the ODE state.
const NS: usize = NX + 2 * NL + 1;

/// The torque history a solution implies: piecewise linear (trap) or piecewise quadratic
/// through the midpoint torques (hs), in N·m.
#[derive(Clone, Debug)]
pub struct TorqueProfile {
    h: f64,
    nodes: Vec<[f64; NL]>,
    mids: Vec<[f64; NL]>,
}

impl TorqueProfile {
    /// The torques of solution `w` of `nlp`.
    pub fn new(nlp: &GaitNlp, w: &[f64]) -> Self {
        let n = nlp.spec().intervals;
        let nodes = (0..=n)
            .map(|k| std::array::from_fn(|j| w[nlp.tau(k, j)]))
            .collect();
        let mids = match nlp.spec().scheme {
            super::Scheme::Trap => Vec::new(),
            super::Scheme::Hs => (0..n)
                .map(|k| std::array::from_fn(|j| w[nlp.tau_mid(k, j)]))
                .collect(),
        };
        Self {
            h: nlp.h(),
            nodes,
            mids,
        }
    }

    /// Torque `τ(t)` \[N·m\] and its rate `τ̇(t)` \[N·m/s\] by the polynomial of interval `k`
    /// (`t` in `[k h, (k+1) h]`; extrapolated outside).
    pub fn on_interval(&self, k: usize, t: f64) -> ([f64; NL], [f64; NL]) {
        let s = t / self.h - k as f64;
        let (a, b) = (&self.nodes[k], &self.nodes[k + 1]);
        match self.mids.get(k) {
            None => (
                std::array::from_fn(|j| a[j] + s * (b[j] - a[j])),
                std::array::from_fn(|j| (b[j] - a[j]) / self.h),
            ),
            Some(m) => {
                // Lagrange basis on s = 0, ½, 1 and its derivative with respect to s.
                let l = [
                    2.0 * (s - 0.5) * (s - 1.0),
                    -4.0 * s * (s - 1.0),
                    2.0 * s * (s - 0.5),
                ];
                let dl = [4.0 * s - 3.0, 4.0 - 8.0 * s, 4.0 * s - 1.0];
                (
                    std::array::from_fn(|j| l[0] * a[j] + l[1] * m[j] + l[2] * b[j]),
                    std::array::from_fn(|j| (dl[0] * a[j] + dl[1] * m[j] + dl[2] * b[j]) / self.h),
                )
            }
        }
    }
}

/// Max-norm difference of two states `x = (θ, θ̇)`, angles and rates separately.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StateDeviation {
    /// `max_i |θ_i − θ'_i|` \[rad\].
    pub angle_rad: f64,
    /// `max_i |θ̇_i − θ̇'_i|` \[rad/s\].
    pub rate_rad_s: f64,
}

impl StateDeviation {
    fn between(a: &[f64; NX], b: &[f64; NX]) -> Self {
        let max = |r: std::ops::Range<usize>| r.map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
        Self {
            angle_rad: max(0..NL),
            rate_rad_s: max(NL..NX),
        }
    }

    fn max(self, other: Self) -> Self {
        Self {
            angle_rad: self.angle_rad.max(other.angle_rad),
            rate_rad_s: self.rate_rad_s.max(other.rate_rad_s),
        }
    }
}

/// What the re-integrated torques do.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reintegration {
    /// Relative tolerance used.
    pub rtol: f64,
    /// Re-integrated mechanical cost of transport `Σ_j ∫|τ_j q̇_j| dt / (W · 2 S_L)` \[-\].
    pub cot_mech: f64,
    /// Re-integrated positive-work cost of transport \[-\].
    pub cot_positive_work: f64,
    /// Per joint `∫|τ_j q̇_j| dt` \[J\].
    pub joint_abs_work: [f64; NL],
    /// Per joint `∫max(τ_j q̇_j, 0) dt` \[J\].
    pub joint_positive_work: [f64; NL],
    /// Net work `∫Σ_j τ_j q̇_j dt` \[J\].
    pub net_work: f64,
    /// Change of the mechanical energy `E(x(T)) − E(x_0)` \[J\] (equals `net_work` up to the
    /// integration error).
    pub energy_change: f64,
    /// `x(T) − x_N`: re-integrated final state against the last node.
    pub final_state_deviation: StateDeviation,
    /// Largest `x(t_k) − x_k` over all nodes.
    pub max_node_deviation: StateDeviation,
    /// Joint-power sign changes located.
    pub power_sign_changes: usize,
    /// Accepted integration steps.
    pub steps: usize,
    /// The replay restarted at every node.
    pub piecewise: PiecewiseReplay,
    /// Re-integrated state `(θ, θ̇)` at every node time `t_k` \[rad, rad/s\].
    #[serde(skip)]
    pub node_states: Vec<[f64; NX]>,
}

/// The torques replayed interval by interval, each interval from its own node's state `x_k`:
/// free of the exponential growth of the open-loop error over the step (the biped is
/// unstable), it shows what the transcription gets wrong within the intervals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PiecewiseReplay {
    /// `Σ_k Σ_j ∫_{t_k}^{t_k+1} |τ_j q̇_j| dt / (W · 2 S_L)` \[-\].
    pub cot_mech: f64,
    /// The same with positive work only \[-\].
    pub cot_positive_work: f64,
    /// Largest `x(t_{k+1}) − x_{k+1}` of an interval integrated from `x_k`.
    pub max_interval_deviation: StateDeviation,
}

/// Why the re-integration failed (typically: the replayed motion diverges).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("re-integration failed in interval {interval} (t = {t:.6} s): {reason}")]
pub struct ReintegrationError {
    /// Interval index.
    pub interval: usize,
    /// Time reached \[s\].
    pub t: f64,
    /// Cause.
    pub reason: String,
}

/// The dynamics under the torque profile, with the work integrals.
struct Replay<'a> {
    model: &'a FiveLink,
    torque: &'a TorqueProfile,
    /// Current interval.
    k: usize,
    /// Sign of each joint power on the current stretch.
    sign: [f64; NL],
}

impl Replay<'_> {
    /// Model outputs at `(t, y)` under the torques of the current interval.
    fn outputs(&self, t: f64, y: &[f64; NS]) -> Result<NodeOutputs<f64>, SolveError> {
        let (tau, _) = self.torque.on_interval(self.k, t);
        let theta = std::array::from_fn(|i| y[i]);
        let omega = std::array::from_fn(|i| y[NL + i]);
        self.model.node(&theta, &omega, &tau)
    }

    /// Sets the power signs for the stretch starting at `(t, y)`.
    fn set_signs(&mut self, t: f64, y: &[f64; NS]) -> Result<(), SolveError> {
        let out = self.outputs(t, y)?;
        let (tau, rate) = self.torque.on_interval(self.k, t);
        let qd = joint_rates(&std::array::from_fn(|i| y[NL + i]));
        let qdd = joint_rates(&out.accel);
        for j in 0..NL {
            let p = out.power[j];
            let dp = rate[j] * qd[j] + tau[j] * qdd[j];
            let decisive = if p.abs() > SIGN_THRESHOLD { p } else { dp };
            self.sign[j] = if decisive < 0.0 { -1.0 } else { 1.0 };
        }
        Ok(())
    }
}

impl OdeSystem<f64, NS> for Replay<'_> {
    type Error = SolveError;

    fn rhs(&mut self, t: f64, y: &[f64; NS]) -> Result<[f64; NS], SolveError> {
        let out = self.outputs(t, y)?;
        let mut dy = [0.0; NS];
        for i in 0..NL {
            dy[i] = y[NL + i];
            dy[NL + i] = out.accel[i];
            let p = out.power[i];
            dy[ABS_WORK + i] = self.sign[i] * p;
            dy[POS_WORK + i] = if self.sign[i] > 0.0 { p } else { 0.0 };
            dy[NET_WORK] += p;
        }
        Ok(dy)
    }

    fn event_count(&self) -> usize {
        NL
    }

    /// `sign_j · τ_j q̇_j`, positive on the current stretch: it fires when the power falls
    /// through zero (a restart exactly at a root cannot fire again, whatever the rounding of
    /// the power there).
    fn events(&mut self, t: f64, y: &[f64; NS], out: &mut [f64]) -> Result<(), SolveError> {
        let power = self.outputs(t, y)?.power;
        for (o, (p, s)) in out.iter_mut().zip(power.iter().zip(&self.sign)) {
            *o = s * p;
        }
        Ok(())
    }

    fn direction(&self, _index: usize) -> Direction {
        Direction::Falling
    }
}

/// What one replay produced.
struct Run {
    /// Work integrals `(|work| ×5, positive work ×5, net)` \[J\] over `[0, T]`.
    work: [f64; NS - NX],
    /// State at the end of every interval.
    ends: Vec<[f64; NX]>,
    steps: usize,
    sign_changes: usize,
}

impl Run {
    /// `(cot_mech, cot_positive_work)` for weight × distance `wd` \[N·m\].
    fn cost_of_transport(&self, wd: f64) -> (f64, f64) {
        let sum = |r: std::ops::Range<usize>| self.work[r].iter().sum::<f64>() / wd;
        (sum(0..NL), sum(NL..2 * NL))
    }
}

/// State `x_k = (θ_k, θ̇_k)` of node `k` of `w`.
fn node_state(nlp: &GaitNlp, w: &[f64], k: usize) -> [f64; NX] {
    std::array::from_fn(|i| {
        if i < NL {
            w[nlp.theta(k, i)]
        } else {
            w[nlp.omega(k, i - NL)]
        }
    })
}

/// Integrates the torques of `w` interval by interval, from `x_0` (or, with `from_nodes`,
/// from every node's own state `x_k`).
fn replay(nlp: &GaitNlp, w: &[f64], from_nodes: bool) -> Result<Run, ReintegrationError> {
    let n = nlp.spec().intervals;
    let h = nlp.h();
    let torque = TorqueProfile::new(nlp, w);
    let mut y = [0.0; NS];
    let mut sys = Replay {
        model: &nlp.spec().model,
        torque: &torque,
        k: 0,
        sign: [1.0; NL],
    };
    let mut settings = ode::Settings {
        rtol: RTOL,
        atol: ATOL,
        ..ode::Settings::default()
    };
    let mut run = Run {
        work: [0.0; NS - NX],
        ends: Vec::with_capacity(n),
        steps: 0,
        sign_changes: 0,
    };
    for k in 0..n {
        if k == 0 || from_nodes {
            y[..NX].copy_from_slice(&node_state(nlp, w, k));
        }
        sys.k = k;
        let mut t = k as f64 * h;
        let t_end = (k + 1) as f64 * h;
        let fail = |t: f64, reason: String| ReintegrationError {
            interval: k,
            t,
            reason,
        };
        for events in 0.. {
            if events > MAX_EVENTS_PER_INTERVAL {
                return Err(fail(t, "joint powers change sign without end".into()));
            }
            sys.set_signs(t, &y).map_err(|e| fail(t, e.to_string()))?;
            let o = ode::integrate(&mut sys, t, y, t_end, &settings, None)
                .map_err(|e| fail(t, e.to_string()))?;
            run.steps += o.stats.accepted;
            settings.h_init = o.next_h_init();
            (t, y) = (o.t, o.y);
            match o.stop {
                Stop::EndTime => break,
                Stop::Event { .. } => run.sign_changes += 1,
            }
        }
        run.ends.push(std::array::from_fn(|i| y[i]));
    }
    run.work.copy_from_slice(&y[NX..]);
    Ok(run)
}

/// Replays the torques of solution `w` over `[0, T]`, once from `x_0` and once restarted from
/// every node (see the [module documentation](self)).
pub fn reintegrate(nlp: &GaitNlp, w: &[f64]) -> Result<Reintegration, ReintegrationError> {
    let spec = nlp.spec();
    let model = &spec.model;
    let n = spec.intervals;
    let wd = model.weight() * spec.distance();
    let full = replay(nlp, w, false)?;
    let pieces = replay(nlp, w, true)?;
    let x0 = node_state(nlp, w, 0);
    let node_states: Vec<[f64; NX]> = std::iter::once(x0)
        .chain(full.ends.iter().copied())
        .collect();
    let energy = |x: &[f64; NX]| {
        model.energy(
            &std::array::from_fn(|i| x[i]),
            &std::array::from_fn(|i| x[NL + i]),
        )
    };
    // Largest deviation of `states[i]` from node `i + offset`.
    let largest = |states: &[[f64; NX]], offset: usize| {
        states
            .iter()
            .enumerate()
            .map(|(i, x)| StateDeviation::between(x, &node_state(nlp, w, i + offset)))
            .fold(StateDeviation::default(), StateDeviation::max)
    };
    let (cot_mech, cot_positive_work) = full.cost_of_transport(wd);
    let (piece_cot, piece_positive) = pieces.cost_of_transport(wd);
    Ok(Reintegration {
        rtol: RTOL,
        cot_mech,
        cot_positive_work,
        joint_abs_work: std::array::from_fn(|j| full.work[j]),
        joint_positive_work: std::array::from_fn(|j| full.work[NL + j]),
        net_work: full.work[2 * NL],
        energy_change: energy(&node_states[n]) - energy(&x0),
        final_state_deviation: StateDeviation::between(&node_states[n], &node_state(nlp, w, n)),
        max_node_deviation: largest(&node_states, 0),
        power_sign_changes: full.sign_changes,
        steps: full.steps,
        piecewise: PiecewiseReplay {
            cot_mech: piece_cot,
            cot_positive_work: piece_positive,
            max_interval_deviation: largest(&pieces.ends, 1),
        },
        node_states,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::guess::initial_guess;
    use crate::planning::{GaitSpec, Scheme};

    fn guess(spec: GaitSpec) -> (GaitNlp, Vec<f64>) {
        let nlp = GaitNlp::new(spec).unwrap();
        let w = initial_guess(&nlp).unwrap();
        (nlp, w)
    }

    #[test]
    fn torque_profiles_interpolate_the_torque_variables() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let (nlp, w) = guess(GaitSpec::reference(6, scheme));
            let p = TorqueProfile::new(&nlp, &w);
            let h = nlp.h();
            for k in 0..6 {
                let (a, _) = p.on_interval(k, k as f64 * h);
                let (b, _) = p.on_interval(k, (k + 1) as f64 * h);
                let (m, rate) = p.on_interval(k, (k as f64 + 0.5) * h);
                for j in 0..NL {
                    assert!((a[j] - w[nlp.tau(k, j)]).abs() < 1e-12);
                    assert!((b[j] - w[nlp.tau(k + 1, j)]).abs() < 1e-12);
                    let mid = match scheme {
                        Scheme::Trap => 0.5 * (w[nlp.tau(k, j)] + w[nlp.tau(k + 1, j)]),
                        Scheme::Hs => w[nlp.tau_mid(k, j)],
                    };
                    assert!((m[j] - mid).abs() < 1e-12);
                    // The rate is the derivative of the value.
                    let d = 1e-6 * h;
                    let t = (k as f64 + 0.3) * h;
                    let fd =
                        (p.on_interval(k, t + d).0[j] - p.on_interval(k, t - d).0[j]) / (2.0 * d);
                    let (_, r) = p.on_interval(k, t);
                    assert!(
                        (fd - r[j]).abs() < 1e-6 * r[j].abs().max(1.0),
                        "{fd} {}",
                        r[j]
                    );
                    assert!(rate[j].is_finite());
                }
            }
        }
    }

    /// The bare dynamics under a torque profile, for an independent reference path.
    struct Bare<'a>(&'a FiveLink, &'a TorqueProfile, usize);

    impl OdeSystem<f64, NX> for Bare<'_> {
        type Error = SolveError;
        fn rhs(&mut self, t: f64, y: &[f64; NX]) -> Result<[f64; NX], SolveError> {
            let (tau, _) = self.1.on_interval(self.2, t);
            let th = std::array::from_fn(|i| y[i]);
            let om = std::array::from_fn(|i| y[NL + i]);
            let a = self.0.acceleration(&th, &om, &tau)?;
            Ok(std::array::from_fn(|i| {
                if i < NL {
                    y[NL + i]
                } else {
                    a[i - NL]
                }
            }))
        }
        fn event_count(&self) -> usize {
            0
        }
        fn events(&mut self, _: f64, _: &[f64; NX], _: &mut [f64]) -> Result<(), SolveError> {
            Ok(())
        }
        fn direction(&self, _: usize) -> Direction {
            Direction::Either
        }
    }

    /// The guess of a 0.4 s step. The open-loop replay of a guess departs from it (the biped
    /// is unstable and the guess is not dynamically consistent): at T = 1.5 s it tumbles; a
    /// 0.4 s step stays within 0.3 rad of its guess.
    fn short_step(scheme: Scheme) -> (GaitNlp, Vec<f64>) {
        guess(GaitSpec {
            period: 0.4,
            ..GaitSpec::reference(20, scheme)
        })
    }

    #[test]
    fn replay_of_an_exact_trajectory_reproduces_its_nodes() {
        // Zero perturbation: put the replayed states into the nodes. Then both replays follow
        // the same path, the piecewise one finds no defect and the same work.
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let (nlp, mut w) = short_step(scheme);
            let r = reintegrate(&nlp, &w).unwrap();
            assert!(
                r.piecewise.max_interval_deviation.angle_rad > 1e-3,
                "the guess has defects"
            );
            for (k, x) in r.node_states.iter().enumerate() {
                for i in 0..NL {
                    w[nlp.theta(k, i)] = x[i];
                    w[nlp.omega(k, i)] = x[NL + i];
                }
            }
            let exact = reintegrate(&nlp, &w).unwrap();
            for dev in [
                exact.max_node_deviation,
                exact.final_state_deviation,
                exact.piecewise.max_interval_deviation,
            ] {
                assert!(dev.angle_rad < 1e-9 && dev.rate_rad_s < 1e-8, "{dev:?}");
            }
            for cot in [exact.cot_mech, exact.piecewise.cot_mech] {
                assert!(
                    (cot - r.cot_mech).abs() < 1e-9 * r.cot_mech,
                    "{cot} vs {}",
                    r.cot_mech
                );
            }
            assert!((exact.piecewise.cot_positive_work - r.cot_positive_work).abs() < 1e-9);
        }
    }

    #[test]
    fn replayed_work_matches_a_direct_quadrature_and_the_energy_balance() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let (nlp, w) = short_step(scheme);
            let r = reintegrate(&nlp, &w).unwrap();
            assert!(
                r.max_node_deviation.angle_rad < 0.3,
                "{:?}",
                r.max_node_deviation
            );
            println!(
                "{scheme:?}: CoT {}, {} sign changes",
                r.cot_mech, r.power_sign_changes
            );
            // Energy balance: ΔE = ∫ τ·q̇ dt along the re-integrated path.
            assert!(
                (r.energy_change - r.net_work).abs() < 1e-8,
                "ΔE {} vs net work {}",
                r.energy_change,
                r.net_work
            );
            assert!(r.power_sign_changes > 0, "the guess's powers change sign");
            // Reference: each interval again from the replay's state at its start, by DOPRI5
            // sampled 1000 times, then the trapezoid of |τ_j q̇_j| over the samples (kinks at
            // the sign changes cost O(δt²)). Restarting per interval keeps the open-loop
            // divergence of the two integrations from compounding.
            let model = &nlp.spec().model;
            let torque = TorqueProfile::new(&nlp, &w);
            let settings = ode::Settings {
                method: ode::Method::Dopri5,
                rtol: 1e-12,
                atol: 1e-13,
                ..ode::Settings::default()
            };
            let (h, sub) = (nlp.h(), 1000);
            let mut work = [0.0; NL];
            let power = |k: usize, t: f64, y: &[f64; NX]| -> [f64; NL] {
                let (tau, _) = torque.on_interval(k, t);
                let rates = joint_rates(&std::array::from_fn(|i| y[NL + i]));
                std::array::from_fn(|j| (tau[j] * rates[j]).abs())
            };
            for k in 0..20 {
                let mut sys = Bare(model, &torque, k);
                let dt = h / sub as f64;
                let mut y = r.node_states[k];
                let mut p0 = power(k, k as f64 * h, &y);
                for i in 0..sub {
                    let t0 = k as f64 * h + i as f64 * dt;
                    y = ode::integrate(&mut sys, t0, y, t0 + dt, &settings, None)
                        .unwrap()
                        .y;
                    let p1 = power(k, t0 + dt, &y);
                    for j in 0..NL {
                        work[j] += 0.5 * dt * (p0[j] + p1[j]);
                    }
                    p0 = p1;
                }
                let end = &r.node_states[k + 1];
                let dev = StateDeviation::between(&y, end);
                let size = StateDeviation::between(end, &[0.0; NX]);
                assert!(
                    dev.angle_rad < 1e-9 * (1.0 + size.angle_rad)
                        && dev.rate_rad_s < 1e-9 * (1.0 + size.rate_rad_s),
                    "interval {k}: {dev:?}"
                );
            }
            let total: f64 = work.iter().sum();
            for j in 0..NL {
                assert!(
                    (work[j] - r.joint_abs_work[j]).abs() < 1e-7 * total,
                    "joint {j}: quadrature {} vs replay {}",
                    work[j],
                    r.joint_abs_work[j]
                );
                assert!(r.joint_positive_work[j] <= r.joint_abs_work[j] + 1e-15);
            }
            let cot = total / (model.weight() * nlp.spec().distance());
            assert!((r.cot_mech - cot).abs() < 1e-7 * cot);
            assert!(r.max_node_deviation.angle_rad >= r.final_state_deviation.angle_rad);
        }
    }
}
