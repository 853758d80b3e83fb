//! The prototype's series-elastic hip (Sec. 4.2.1) and its controller timing (Secs. 4.3,
//! 4.4.1–4.4.2).
//!
//! # Series-elastic hip
//! A torsional spring of stiffness `k` acts between the thighs. Its neutral angle `ψ` is the
//! position of a geared DC motor that is **not backdrivable**: the spring cannot move it, so `ψ`
//! is a state of its own that only the motor changes. In the step frame the spring acts on the
//! relative thigh angle `δ = φ1t − φ2t` (stance thigh minus swing thigh, positive when the swing
//! thigh is ahead) with potential `V_s = ½ k (δ − ψ)²` and an optional viscous hip friction
//! `b δ̇`. The motor's mechanical power into the spring is `P = ∂V_s/∂ψ · ψ̇ = k (ψ − δ) ψ̇`.
//!
//! # Servo model (our choice; the thesis gives only a 0.2 s settling time and a 22 W motor)
//! A first-order position servo towards the set point `ψ_ref`, `v = (ψ_ref − ψ)/τ_s`, whose rate
//! is scaled down smoothly so that the mechanical power stays below `P_max`:
//! `ψ̇ = v / √(1 + (k (ψ − δ) v / P_max)²)`, hence `|P| < P_max` at all times. With `τ_s = 0.05 s`
//! the unlimited servo settles to 2 % in `4 τ_s = 0.2 s`; the power limit can only lengthen that.
//! `P_max` is the motor's 22 W times the motor and gearbox efficiencies (0.88 × 0.60): the limit
//! applies to the electrical input. Before the motor starts, `ψ` is held (`ψ̇ = 0`).
//!
//! # Timing, measured from heel strike (the foot-contact switch)
//! * the opposite leg's solenoid pulls its latch bolt after `release_delay` and holds it for
//!   `solenoid_time` (0.15 s in Sec. 4.4.2); the swing knee is free from the pull on;
//! * the motor starts after `motor_delay` (Sec. 4.4.2: "firstly the solenoid … is activated for
//!   about 0.15 s, and the hip-actuation will then be activated"), driving `ψ` from `−A` (the last
//!   step's `+A`, seen from the relabelled legs) to `ψ_ref = +A`.
//!
//! These timers are states of the hybrid system (a clock reset at heel strike); their events are
//! located exactly, with dual-number sensitivities to the delays.

use stride_solvers::Real;

/// Series-elastic hip actuation. Generic over the scalar so that sensitivities with respect to
/// stiffness, amplitude and delays come from dual numbers.
#[derive(Clone, Copy, Debug)]
pub struct HipActuation<S> {
    /// Spring stiffness `k` \[N·m/rad\].
    pub stiffness: S,
    /// Set point `A` of the neutral angle in the step frame \[rad\].
    pub amplitude: S,
    /// Viscous hip friction `b` \[N·m·s/rad\].
    pub damping: S,
    /// Servo time constant `τ_s` \[s\] (> 0).
    pub time_constant: f64,
    /// Largest mechanical power of the motor `P_max` \[W\] (> 0, may be infinite).
    pub power_limit: f64,
    /// Motor start after heel strike \[s\].
    pub motor_delay: S,
}

impl<S: Real> HipActuation<S> {
    /// Generalized hip torque on the relative angle `δ` \[N·m\]: `−k (δ − ψ) − b δ̇`.
    pub fn torque(&self, delta: S, delta_rate: S, psi: S) -> S {
        -(self.stiffness * (delta - psi)) - self.damping * delta_rate
    }

    /// Spring energy `½ k (δ − ψ)²` \[J\].
    pub fn spring_energy(&self, delta: S, psi: S) -> S {
        let s = delta - psi;
        self.stiffness * s * s * 0.5
    }

    /// Servo rate `ψ̇` \[rad/s\] while the motor runs towards `+A`.
    pub fn servo_rate(&self, delta: S, psi: S) -> S {
        let v = (self.amplitude - psi) / self.time_constant;
        if self.power_limit.is_infinite() {
            return v;
        }
        let p = self.stiffness * (psi - delta) * v / self.power_limit;
        v / (p * p + 1.0).sqrt()
    }

    /// Motor mechanical power into the spring `k (ψ − δ) ψ̇` \[W\].
    pub fn power(&self, delta: S, psi: S, psi_rate: S) -> S {
        self.stiffness * (psi - delta) * psi_rate
    }

    /// Torque on the relative angle `δ` \[N·m\], servo rate `ψ̇` \[rad/s\] and motor power
    /// \[W\] at `(δ, δ̇, ψ)`, with the motor running or holding `ψ`.
    pub fn drive(&self, delta: S, delta_rate: S, psi: S, running: bool) -> HipDrive<S> {
        let torque = self.torque(delta, delta_rate, psi);
        if !running {
            let zero = S::from(0.0);
            return HipDrive {
                torque,
                psi_rate: zero,
                power: zero,
            };
        }
        let psi_rate = self.servo_rate(delta, psi);
        HipDrive {
            torque,
            psi_rate,
            power: self.power(delta, psi, psi_rate),
        }
    }
}

/// What the series-elastic hip does at one state (see [`HipActuation::drive`]).
#[derive(Clone, Copy, Debug)]
pub struct HipDrive<S> {
    /// Generalized torque on `δ`: `+` on the stance thigh, `−` on the swing thigh \[N·m\].
    pub torque: S,
    /// Servo rate `ψ̇` \[rad/s\] (0 while the motor holds).
    pub psi_rate: S,
    /// Motor mechanical power into the spring \[W\] (0 while the motor holds).
    pub power: S,
}

/// Rates of the motor-work integrals at motor power `p` \[W\]: signed, positive part, absolute
/// value.
pub fn work_rates<S: Real>(p: S) -> [S; 3] {
    [
        p,
        if stride_solvers::re(p) > 0.0 {
            p
        } else {
            S::from(0.0)
        },
        p.abs(),
    ]
}

/// Knee-latch control of the swing knee.
#[derive(Clone, Copy, Debug)]
pub enum KneeControl<S> {
    /// Knees locked for good (a compass walker).
    Locked,
    /// Spring-loaded latches: the swing knee's latch is pulled `release_delay` after heel strike
    /// and held open for `solenoid_time`; at full extension a plastic knee strike follows, and
    /// the latch engages once the bolt is out (Sec. 4.2.2).
    Latched {
        /// Solenoid pull after heel strike \[s\] (≥ 0).
        release_delay: S,
        /// Solenoid on-time \[s\] (≥ 0; 0: the bolt is out again at once, Chen's knee lock).
        solenoid_time: S,
    },
}
