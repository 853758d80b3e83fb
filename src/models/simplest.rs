//! The simplest walking model of Garcia, Chatterjee, Ruina and Coleman (1998).
//!
//! Point feet, a hip mass `M` and infinitesimal foot masses (`m/M → 0`), legs of length `l`,
//! walking down a slope `γ`. Time is in units of `√(l/g)`. Coordinates: `θ` the stance-leg angle
//! from the slope normal (positive forward at the start of a step), `φ` the angle between the
//! legs, so the swing leg's angle is `θ − φ`. Equations of motion (their Eq. 4–5):
//!
//! ```text
//! θ̈ = sin(θ − γ),     φ̈ = sin(θ − γ) + sin φ (θ̇² − cos(θ − γ))
//! ```
//!
//! Heel strike when `φ − 2θ = 0`; the swing foot scuffs the slope near mid-stance, which is
//! ignored by the same rule as for the flat-foot walker: the strike counts only after the swing
//! leg has passed the stance leg (`φ` falling through 0) with `θ < 0`. Plastic impact with
//! leg exchange: `θ⁺ = −θ⁻`, `θ̇⁺ = cos 2θ⁻ · θ̇⁻`, `φ⁺ = −2θ⁻`, `φ̇⁺ = cos 2θ⁻ (1 − cos 2θ⁻) θ̇⁻`.
//! The Poincaré section is right after heel strike, where `φ = 2θ` and `φ̇ = (1 − cos 2θ) θ̇`, so
//! the independent states are `(θ, θ̇)`.

use stride_solvers::ode::{self, Direction, OdeSystem};
use stride_solvers::return_map::ReturnMap;
use stride_solvers::{re, Real};

/// Garcia's simplest walker on slope `slope` \[rad\].
#[derive(Clone, Debug)]
pub struct SimplestWalker {
    /// Slope angle γ \[rad\].
    pub slope: f64,
    /// Integrator settings.
    pub ode: ode::Settings,
    /// Longest step [√(l/g) time units] before giving up.
    pub max_step_time: f64,
}

/// Why a step of the simplest walker failed.
#[derive(Clone, Debug, thiserror::Error)]
pub enum SimplestFailure {
    /// The stance leg fell past horizontal.
    #[error("fall at t = {t:.3}: stance leg angle beyond ±π/2")]
    Fall {
        /// Time.
        t: f64,
    },
    /// No heel strike in time.
    #[error("no heel strike within {t:.1} time units")]
    NoStrike {
        /// Time reached.
        t: f64,
    },
    /// Integrator failure.
    #[error("integration failure: {0}")]
    Integration(String),
}

/// Step outcome with its period.
#[derive(Clone, Copy, Debug)]
pub struct SimplestStep<S> {
    /// `(θ, θ̇)` right after the next heel strike.
    pub u_next: [S; 2],
    /// Step period in units of `√(l/g)`.
    pub period: S,
    /// Pre-impact stance angle (so step length along the slope is `2 sin|θ⁻|` leg lengths).
    pub theta_minus: S,
}

struct Swing {
    slope: f64,
    passed: bool,
}

impl<S: Real> OdeSystem<S, 4> for Swing {
    type Error = std::convert::Infallible;
    fn rhs(&mut self, _t: S, y: &[S; 4]) -> Result<[S; 4], Self::Error> {
        let s = (y[0] - self.slope).sin();
        let c = (y[0] - self.slope).cos();
        Ok([y[1], s, y[3], s + y[2].sin() * (y[1] * y[1] - c)])
    }
    fn event_count(&self) -> usize {
        2
    }
    fn events(&mut self, _t: S, y: &[S; 4], out: &mut [S]) -> Result<(), Self::Error> {
        // 0: passing (φ through 0) before it, heel strike (φ − 2θ) after; 1: fall.
        out[0] = if self.passed { y[2] - y[0] * 2.0 } else { y[2] };
        out[1] = S::from(std::f64::consts::FRAC_PI_2.powi(2)) - y[0] * y[0];
        Ok(())
    }
    fn direction(&self, index: usize) -> Direction {
        match (index, self.passed) {
            (0, false) => Direction::Falling,
            (0, true) => Direction::Either,
            _ => Direction::Falling,
        }
    }
}

impl SimplestWalker {
    /// One step from the section state `(θ, θ̇)`.
    pub fn step<S: Real>(&self, u: &[S; 2]) -> Result<SimplestStep<S>, SimplestFailure> {
        let (th, w) = (u[0], u[1]);
        let mut y = [th, w, th * 2.0, (S::from(1.0) - (th * 2.0).cos()) * w];
        let mut t = S::from(0.0);
        let mut sys = Swing {
            slope: self.slope,
            passed: false,
        };
        for _ in 0..8 {
            let out = ode::integrate(&mut sys, t, y, self.max_step_time, &self.ode, None)
                .map_err(|e| SimplestFailure::Integration(e.to_string()))?;
            t = out.t;
            y = out.y;
            match out.stop {
                ode::Stop::EndTime => return Err(SimplestFailure::NoStrike { t: re(t) }),
                ode::Stop::Event { index: 1 } => return Err(SimplestFailure::Fall { t: re(t) }),
                ode::Stop::Event { .. } if !sys.passed => sys.passed = true,
                ode::Stop::Event { .. } if re(y[0]) >= 0.0 => {}
                ode::Stop::Event { .. } => {
                    let c = (y[0] * 2.0).cos();
                    return Ok(SimplestStep {
                        u_next: [-y[0], c * y[1]],
                        period: t,
                        theta_minus: y[0],
                    });
                }
            }
        }
        Err(SimplestFailure::NoStrike { t: re(t) })
    }
}

impl ReturnMap<2> for SimplestWalker {
    type Failure = SimplestFailure;
    fn apply<S: Real>(&self, u: [S; 2]) -> Result<[S; 2], SimplestFailure> {
        self.step(&u).map(|s| s.u_next)
    }
}
