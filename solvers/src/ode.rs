//! Dormand–Prince 5(4) integration with dense output and exact event location, generic over
//! the scalar type.
//!
//! The state is a fixed-size array `[S; N]` with `S: Real` (`f64` or a dual number). Step-size
//! control, the error norm, all accept/reject decisions and event root bracketing are performed
//! on real parts only, and the step size is an `f64`; the state and the time (`t0` plus the
//! accumulated steps) are propagated in `S`. With dual numbers the dual parts of the result are
//! therefore the derivatives of the *numerical* solution with respect to whatever the caller
//! seeded in `t0`, `y0` or inside the right-hand side. Event times are refined in dual
//! arithmetic with the implicit function theorem, so event times and event states carry correct
//! sensitivities as well.
//!
//! Time is in seconds (any consistent unit works); `t_end` is absolute, not a duration.

use crate::scalar::{re, Real};
use thiserror::Error;

// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, `dopri5`).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension of order 4 (Shampine / Hairer `dopri5` dense output).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
/// Maximum number of bracketing iterations when locating one event root.
const ROOT_MAX_ITER: usize = 200;
/// Half-width of the finite-difference stencil for the event slope, relative to the step size.
const SLOPE_STEP: f64 = 1e-2;

/// An event whose real part is below this absolute value (in the event function's unit) at the
/// start of an integration is disarmed: it cannot fire until its real part has once reached at
/// least this magnitude at the end of an accepted step. This prevents an event that the caller
/// has just handled (and restarted from) from re-firing immediately.
pub const EVENT_ARM_THRESHOLD: f64 = 1e-14;

/// Integrator settings. Tolerances are applied to real parts only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Relative tolerance (dimensionless), ≥ 0.
    pub rtol: f64,
    /// Absolute tolerance, in the units of the state components, ≥ 0 (`rtol` and `atol` not both 0).
    pub atol: f64,
    /// Initial step size in seconds; `None` selects it automatically (Hairer's `hinit`).
    pub h_init: Option<f64>,
    /// Maximum step size in seconds (> 0, may be infinite).
    pub h_max: f64,
    /// Minimum step size in seconds; a smaller step proposed by the controller is an error.
    /// The final step clipped to land on `t_end` may be smaller.
    pub h_min: f64,
    /// Maximum number of attempted steps (accepted plus rejected) per call.
    pub max_steps: usize,
    /// Absolute tolerance on event times in seconds (width of the final root bracket), > 0.
    pub event_time_tol: f64,
}

impl Default for Settings {
    /// rtol 1e-10, atol 1e-12, automatic initial step, unbounded step, h_min 1e-14 s,
    /// 100 000 steps, event time tolerance 1e-14 s.
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: 1e-12,
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 1e-14,
            max_steps: 100_000,
            event_time_tol: 1e-14,
        }
    }
}

/// Direction in which an event function must cross zero to fire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// g goes from < 0 to ≥ 0.
    Rising,
    /// g goes from > 0 to ≤ 0.
    Falling,
    /// Either of the above.
    Either,
}

impl Direction {
    /// Whether a change of the real event value from `start` (step start) to `end` (step end)
    /// is a crossing in this direction. The value at the step start must be nonzero.
    fn crossed(self, start: f64, end: f64) -> bool {
        let rising = start < 0.0 && end >= 0.0;
        let falling = start > 0.0 && end <= 0.0;
        match self {
            Direction::Rising => rising,
            Direction::Falling => falling,
            Direction::Either => rising || falling,
        }
    }
}

/// An ODE system `y' = rhs(t, y)` of dimension `N` with optional event functions.
pub trait OdeSystem<S: Real, const N: usize> {
    /// Model failure (e.g. a singular mass matrix); aborts the integration as [`OdeError::Model`].
    type Error;

    /// Time derivative of the state at time `t` (seconds), in state units per second.
    fn rhs(&mut self, t: S, y: &[S; N]) -> Result<[S; N], Self::Error>;

    /// Number of event functions (may be 0; then [`OdeSystem::events`] is never called).
    /// Read once per [`integrate`] call.
    fn event_count(&self) -> usize;

    /// Writes the event function values g_i(t, y) into `out` (`out.len() == event_count()`).
    /// They must be continuous in (t, y); an event fires where g_i crosses zero.
    fn events(&mut self, t: S, y: &[S; N], out: &mut [S]) -> Result<(), Self::Error>;

    /// Crossing direction of event `index`.
    fn direction(&self, index: usize) -> Direction;
}

/// One accepted step with its 4th-order DOPRI5 continuous extension.
///
/// The step starts at `t0()` and has real length `h` (seconds); `t1()` is its end, clipped to the
/// event time for the final segment of an integration stopped by an event. Dual parts of `t0()`
/// are those of the integration's start time.
#[derive(Debug, Clone, Copy)]
pub struct Segment<S, const N: usize> {
    t0: S,
    t1: S,
    h: f64,
    coef: [[S; N]; 5],
}

impl<S: Real, const N: usize> Segment<S, N> {
    fn new(t0: S, t1: S, h: f64, y0: &[S; N], y1: &[S; N], k: [&[S; N]; 7]) -> Self {
        let [k1, _, k3, k4, k5, k6, k7] = k;
        let c1: [S; N] = std::array::from_fn(|i| y1[i] - y0[i]);
        let c2: [S; N] = std::array::from_fn(|i| k1[i] * h - c1[i]);
        let c3: [S; N] = std::array::from_fn(|i| c1[i] - k7[i] * h - c2[i]);
        let c4: [S; N] = std::array::from_fn(|i| {
            (k1[i] * D1 + k3[i] * D3 + k4[i] * D4 + k5[i] * D5 + k6[i] * D6 + k7[i] * D7) * h
        });
        Self {
            t0,
            t1,
            h,
            coef: [*y0, c1, c2, c3, c4],
        }
    }

    /// Start time of the segment (seconds).
    pub fn t0(&self) -> S {
        self.t0
    }

    /// End time of the segment (seconds): the step end, or the event time for the final segment.
    pub fn t1(&self) -> S {
        self.t1
    }

    /// State at time `t` (seconds) from the continuous extension (4th order in the step size).
    ///
    /// Valid on `[t0(), t1()]`; outside it the interpolating polynomial is extrapolated.
    /// `t` may carry dual parts: with `θ = (t − t0)/h` the result is the interpolant at `θ`, so
    /// dual parts of `t − t0()` enter through the interpolant's time derivative. In particular
    /// `eval(S::from(τ))` gives the state at the fixed absolute time `τ`.
    pub fn eval(&self, t: S) -> [S; N] {
        let th = (t - self.t0) / self.h;
        let om = S::from(1.0) - th;
        let [c0, c1, c2, c3, c4] = &self.coef;
        std::array::from_fn(|i| c0[i] + th * (c1[i] + om * (c2[i] + th * (c3[i] + om * c4[i]))))
    }

    /// State at real offset `tau` (seconds) after `t0()`; same as `eval(t0() + tau)` but with
    /// a real interpolation parameter (cheaper, and exact in the offset).
    fn eval_offset(&self, tau: f64) -> [S; N] {
        let th = tau / self.h;
        let om = 1.0 - th;
        let [c0, c1, c2, c3, c4] = &self.coef;
        std::array::from_fn(|i| c0[i] + (c1[i] + (c2[i] + (c3[i] + c4[i] * om) * th) * om) * th)
    }
}

/// Callback receiving every accepted [`Segment`] of an [`integrate`] call, in time order.
pub type Observer<'a, S, const N: usize> = dyn FnMut(&Segment<S, N>) + 'a;

/// Why an integration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The real part of the time reached `t_end` exactly.
    EndTime,
    /// Event `index` fired; the returned time and state are at its root.
    Event {
        /// Index of the event function (earliest root in time; lowest index on ties).
        index: usize,
    },
}

/// Work counters of one [`integrate`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (error too large or non-finite trial values).
    pub rejected: usize,
    /// Calls of [`OdeSystem::rhs`].
    pub rhs_evals: usize,
    /// Calls of [`OdeSystem::events`].
    pub event_evals: usize,
}

/// Result of a successful [`integrate`] call.
#[derive(Debug, Clone, Copy)]
pub struct Outcome<S, const N: usize> {
    /// Final time (seconds). At `Stop::EndTime` its real part is exactly `t_end` and its dual
    /// parts are those of `t0` (the step sequence shifts rigidly with the start time). At an
    /// event it is the event time with full sensitivities.
    pub t: S,
    /// State at `t`.
    pub y: [S; N],
    /// Why the integration stopped.
    pub stop: Stop,
    /// Work counters.
    pub stats: Stats,
}

/// Integration failure. Times and step sizes are real parts, in seconds.
#[derive(Debug, Error)]
pub enum OdeError<E> {
    /// The model (right-hand side or event functions) reported an error.
    #[error("model failure: {0}")]
    Model(E),
    /// The controller proposed a step smaller than `h_min` (or below the time resolution).
    #[error("step size {h:e} s too small at t = {t} s")]
    StepSizeTooSmall {
        /// Time of the failing step start.
        t: f64,
        /// Proposed step size.
        h: f64,
    },
    /// `max_steps` attempted steps did not reach `t_end` or an event.
    #[error("maximum number of steps reached at t = {t} s")]
    MaxSteps {
        /// Time reached.
        t: f64,
    },
    /// The initial state, a right-hand side or event value was not finite and could not be
    /// avoided by reducing the step.
    #[error("non-finite state, derivative or event value at t = {t} s")]
    NonFinite {
        /// Time of the last accepted state.
        t: f64,
    },
    /// Invalid settings or time span (e.g. `t_end` before `t0`, or a NaN `t_end`).
    #[error("invalid input: {reason}")]
    InvalidInput {
        /// What is wrong.
        reason: &'static str,
    },
}

fn all_finite<S: Real>(v: &[S]) -> bool {
    v.iter().all(|x| re(*x).is_finite())
}

/// `y + h·Σ a_j k_j`.
#[inline(always)]
fn combo<S: Real, const N: usize, const M: usize>(
    y: &[S; N],
    h: f64,
    a: [f64; M],
    k: [&[S; N]; M],
) -> [S; N] {
    std::array::from_fn(|i| {
        let mut acc = k[0][i] * a[0];
        for (aj, kj) in a.iter().zip(k.iter()).skip(1) {
            acc += kj[i] * *aj;
        }
        y[i] + acc * h
    })
}

fn validate(settings: &Settings, t0: f64, t_end: f64) -> Result<(), &'static str> {
    let s = settings;
    if !(s.rtol >= 0.0 && s.atol >= 0.0 && s.rtol.is_finite() && s.atol.is_finite()) {
        return Err("rtol and atol must be finite and non-negative");
    }
    if s.rtol == 0.0 && s.atol == 0.0 {
        return Err("rtol and atol must not both be zero");
    }
    if s.h_max.is_nan() || s.h_max <= 0.0 {
        return Err("h_max must be positive");
    }
    if !(s.h_min >= 0.0 && s.h_min.is_finite()) {
        return Err("h_min must be finite and non-negative");
    }
    if let Some(h) = s.h_init {
        if !(h > 0.0 && h.is_finite()) {
            return Err("h_init must be finite and positive");
        }
    }
    if s.event_time_tol.is_nan() || s.event_time_tol <= 0.0 {
        return Err("event_time_tol must be positive");
    }
    if t_end.is_nan() || t_end < t0 {
        return Err("t_end must not be NaN or before t0");
    }
    Ok(())
}

/// Hairer's automatic initial step (real parts only).
fn initial_step<S: Real, const N: usize, Sys: OdeSystem<S, N>>(
    sys: &mut Sys,
    t: S,
    y: &[S; N],
    f0: &[S; N],
    settings: &Settings,
    stats: &mut Stats,
) -> f64 {
    let sk: [f64; N] = std::array::from_fn(|i| settings.atol + settings.rtol * re(y[i]).abs());
    let dnf: f64 = (0..N).map(|i| (re(f0[i]) / sk[i]).powi(2)).sum();
    let dny: f64 = (0..N).map(|i| (re(y[i]) / sk[i]).powi(2)).sum();
    let h0 = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    }
    .min(settings.h_max);
    let y1 = combo(y, h0, [1.0], [f0]);
    stats.rhs_evals += 1;
    let f1 = match sys.rhs(t + h0, &y1) {
        Ok(f1) if all_finite(&f1) => f1,
        _ => return h0,
    };
    let der2 = (0..N)
        .map(|i| ((re(f1[i]) - re(f0[i])) / sk[i]).powi(2))
        .sum::<f64>()
        .sqrt()
        / h0;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    (100.0 * h0).min(h1).min(settings.h_max)
}

/// Evaluates the real part of one event function along the dense output of one segment.
struct EventProbe<'a, S, const N: usize, Sys> {
    sys: &'a mut Sys,
    seg: &'a Segment<S, N>,
    index: usize,
    buf: &'a mut [S],
    stats: &'a mut Stats,
}

impl<S: Real, const N: usize, Sys: OdeSystem<S, N>> EventProbe<'_, S, N, Sys> {
    /// Real part of the event at real offset `tau` (seconds) after the segment start.
    fn value(&mut self, tau: f64) -> Result<f64, OdeError<Sys::Error>> {
        let y = self.seg.eval_offset(tau);
        self.stats.event_evals += 1;
        self.sys
            .events(self.seg.t0 + tau, &y, self.buf)
            .map_err(OdeError::Model)?;
        let g = re(self.buf[self.index]);
        if g.is_finite() {
            Ok(g)
        } else {
            Err(OdeError::NonFinite { t: re(self.seg.t0) })
        }
    }

    /// Locates the root by the Illinois method on the real offset τ ∈ [0, h], given the real
    /// values `ga` at τ = 0 (nonzero) and `gb` at τ = h of opposite sign (or zero). Returns the
    /// offset on the post-crossing side of a bracket of width ≤ `tol`.
    fn root(&mut self, ga: f64, gb: f64, tol: f64) -> Result<f64, OdeError<Sys::Error>> {
        let (mut a, mut fa, mut b, mut fb) = (0.0, ga, self.seg.h, gb);
        if fb == 0.0 {
            return Ok(b);
        }
        // side: +1 if `a` was replaced last, -1 if `b` was replaced last.
        let mut side = 0i8;
        let mut width_ref = b - a;
        let mut stall = 0u8;
        for _ in 0..ROOT_MAX_ITER {
            if b - a <= tol {
                break;
            }
            let mut c = if stall >= 3 {
                stall = 0;
                0.5 * (a + b)
            } else {
                (a * fb - b * fa) / (fb - fa)
            };
            if !(c > a && c < b) {
                c = 0.5 * (a + b);
                if !(c > a && c < b) {
                    break; // no representable point strictly inside the bracket
                }
            }
            let fc = self.value(c)?;
            if fc == 0.0 {
                return Ok(c);
            }
            if (fc > 0.0) == (fb > 0.0) {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
            if b - a <= 0.5 * width_ref {
                width_ref = b - a;
                stall = 0;
            } else {
                stall += 1;
            }
        }
        Ok(b)
    }

    /// d re(g)/dt along the dense output at offset `tau` (fourth-order central difference with
    /// half-width `SLOPE_STEP·h`). Falls back to the secant `(gb − ga)/h` over the whole step if
    /// the stencil is not finite or disagrees in sign with the observed crossing.
    fn slope(&mut self, tau: f64, ga: f64, gb: f64) -> Result<f64, OdeError<Sys::Error>> {
        let d = SLOPE_STEP * self.seg.h;
        let (p1, m1) = (self.value(tau + d)?, self.value(tau - d)?);
        let (p2, m2) = (self.value(tau + 2.0 * d)?, self.value(tau - 2.0 * d)?);
        let slope = (8.0 * (p1 - m1) - (p2 - m2)) / (12.0 * d);
        let secant = (gb - ga) / self.seg.h;
        if slope.is_finite() && slope != 0.0 && (slope > 0.0) == (secant > 0.0) {
            Ok(slope)
        } else {
            Ok(secant)
        }
    }
}

/// Integrates `sys` from `(t0, y0)` until the real time reaches `t_end` (seconds, absolute,
/// `≥ re(t0)`, may be `f64::INFINITY`) or an event fires.
///
/// * Steps: DOPRI5 with FSAL, Hairer error norm `sqrt(mean((err_i/sc_i)²))`,
///   `sc_i = atol + rtol·max(|y0_i|, |y1_i|)` on real parts, safety 0.9, step factor in
///   [0.2, 10], no increase right after a rejection. The last step is clipped to land exactly on
///   `t_end` (a step that would end within 1 % of `t_end` is stretched to it). Trial steps with
///   non-finite values are rejected with factor 0.2; if that drives the step below `h_min` the
///   result is [`OdeError::NonFinite`]. Dual parts are not checked for finiteness.
/// * Events: evaluated at the end of each accepted step. Event i fires in a step when its real
///   part goes from a nonzero value at the step start to the other side of zero (or exactly zero)
///   at the step end in the allowed [`Direction`]. An event with `|re g| < EVENT_ARM_THRESHOLD`
///   at `t0` is disarmed until it has once reached that magnitude at a step end. Sign changes
///   that revert within one step are not detected (bound `h_max` if that matters). The root of
///   each firing event is bracketed on the dense output to `event_time_tol`; the earliest one
///   stops the integration. Its time is then refined in dual arithmetic by the implicit function
///   theorem (`t* = t_r − (g − re g)/ġ`, iterated `S::NDERIV` times so that nested duals get exact
///   higher derivatives), and the state is `seg.eval(t*)`. The real part of `t*` is the
///   bracketed root (on the post-crossing side).
/// * `observer` is called with every accepted segment, the last one clipped at the event time.
///
/// No heap allocation per step; event buffers are allocated once per call.
pub fn integrate<S: Real, const N: usize, Sys: OdeSystem<S, N>>(
    sys: &mut Sys,
    t0: S,
    y0: [S; N],
    t_end: f64,
    settings: &Settings,
    mut observer: Option<&mut Observer<'_, S, N>>,
) -> Result<Outcome<S, N>, OdeError<Sys::Error>> {
    let mut stats = Stats::default();
    if !re(t0).is_finite() || !all_finite(&y0) {
        return Err(OdeError::NonFinite { t: re(t0) });
    }
    validate(settings, re(t0), t_end).map_err(|reason| OdeError::InvalidInput { reason })?;

    let mut t = t0;
    let mut y = y0;

    let m = sys.event_count();
    let directions: Vec<Direction> = (0..m).map(|i| sys.direction(i)).collect();
    let mut g_buf = vec![S::from(0.0); m];
    let mut scratch = vec![S::from(0.0); m];
    let mut g_prev = vec![0.0; m];
    let mut armed = vec![false; m];
    if m > 0 {
        stats.event_evals += 1;
        sys.events(t, &y, &mut g_buf).map_err(OdeError::Model)?;
        if !all_finite(&g_buf) {
            return Err(OdeError::NonFinite { t: re(t) });
        }
        for i in 0..m {
            g_prev[i] = re(g_buf[i]);
            armed[i] = g_prev[i].abs() >= EVENT_ARM_THRESHOLD;
        }
    }

    if re(t) >= t_end {
        return Ok(Outcome {
            t,
            y,
            stop: Stop::EndTime,
            stats,
        });
    }

    stats.rhs_evals += 1;
    let mut k1 = sys.rhs(t, &y).map_err(OdeError::Model)?;
    if !all_finite(&k1) {
        return Err(OdeError::NonFinite { t: re(t) });
    }
    let mut h = match settings.h_init {
        Some(h) => h.min(settings.h_max),
        None => initial_step(sys, t, &y, &k1, settings, &mut stats),
    };
    let mut last_rejected = false;

    loop {
        let t_re = re(t);
        if stats.accepted + stats.rejected >= settings.max_steps {
            return Err(OdeError::MaxSteps { t: t_re });
        }
        let remaining = t_end - t_re;
        let hits_end = 1.01 * h >= remaining;
        let hs = if hits_end { remaining } else { h };
        if !hits_end && (h < settings.h_min || t_re + h == t_re) {
            return Err(OdeError::StepSizeTooSmall { t: t_re, h });
        }

        let k2 = sys
            .rhs(t + C2 * hs, &combo(&y, hs, [A21], [&k1]))
            .map_err(OdeError::Model)?;
        let k3 = sys
            .rhs(t + C3 * hs, &combo(&y, hs, [A31, A32], [&k1, &k2]))
            .map_err(OdeError::Model)?;
        let k4 = sys
            .rhs(
                t + C4 * hs,
                &combo(&y, hs, [A41, A42, A43], [&k1, &k2, &k3]),
            )
            .map_err(OdeError::Model)?;
        let k5 = sys
            .rhs(
                t + C5 * hs,
                &combo(&y, hs, [A51, A52, A53, A54], [&k1, &k2, &k3, &k4]),
            )
            .map_err(OdeError::Model)?;
        let k6 = sys
            .rhs(
                t + hs,
                &combo(&y, hs, [A61, A62, A63, A64, A65], [&k1, &k2, &k3, &k4, &k5]),
            )
            .map_err(OdeError::Model)?;
        let y1 = combo(&y, hs, [B1, B3, B4, B5, B6], [&k1, &k3, &k4, &k5, &k6]);
        let t_new = if hits_end { t - t_re + t_end } else { t + hs };
        let k7 = sys.rhs(t_new, &y1).map_err(OdeError::Model)?;
        stats.rhs_evals += 6;

        let mut err_sq = 0.0;
        for i in 0..N {
            let e = hs
                * (E1 * re(k1[i])
                    + E3 * re(k3[i])
                    + E4 * re(k4[i])
                    + E5 * re(k5[i])
                    + E6 * re(k6[i])
                    + E7 * re(k7[i]));
            let sc = settings.atol + settings.rtol * re(y[i]).abs().max(re(y1[i]).abs());
            err_sq += (e / sc).powi(2);
        }
        let err = (err_sq / N.max(1) as f64).sqrt();

        if !(err.is_finite() && all_finite(&y1) && all_finite(&k7)) {
            stats.rejected += 1;
            last_rejected = true;
            h = FAC_MIN * hs;
            if h < settings.h_min {
                return Err(OdeError::NonFinite { t: t_re });
            }
            continue;
        }

        if err > 1.0 {
            stats.rejected += 1;
            last_rejected = true;
            h = hs * (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, 1.0);
            continue;
        }

        // Accepted step.
        stats.accepted += 1;
        let mut fac = (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, FAC_MAX);
        if last_rejected {
            fac = fac.min(1.0);
        }
        last_rejected = false;
        h = (hs * fac).min(settings.h_max);

        let mut earliest: Option<(f64, usize)> = None;
        let mut segment: Option<Segment<S, N>> = None;
        if m > 0 {
            stats.event_evals += 1;
            sys.events(t_new, &y1, &mut g_buf)
                .map_err(OdeError::Model)?;
            if !all_finite(&g_buf) {
                return Err(OdeError::NonFinite { t: t_re });
            }
            for i in 0..m {
                let gb = re(g_buf[i]);
                if armed[i] && directions[i].crossed(g_prev[i], gb) {
                    let seg = segment.get_or_insert_with(|| {
                        Segment::new(t, t_new, hs, &y, &y1, [&k1, &k2, &k3, &k4, &k5, &k6, &k7])
                    });
                    let tau = EventProbe {
                        sys: &mut *sys,
                        seg,
                        index: i,
                        buf: &mut scratch,
                        stats: &mut stats,
                    }
                    .root(g_prev[i], gb, settings.event_time_tol)?;
                    if earliest.is_none_or(|(best, _)| tau < best) {
                        earliest = Some((tau, i));
                    }
                }
            }
        }

        if let (Some((tau, index)), Some(mut seg)) = (earliest, segment) {
            let mut ts = seg.t0 + tau;
            if S::NDERIV > 0 {
                let gdot = EventProbe {
                    sys: &mut *sys,
                    seg: &seg,
                    index,
                    buf: &mut scratch,
                    stats: &mut stats,
                }
                .slope(tau, g_prev[index], re(g_buf[index]))?;
                for _ in 0..S::NDERIV {
                    let ys = seg.eval(ts);
                    stats.event_evals += 1;
                    sys.events(ts, &ys, &mut scratch).map_err(OdeError::Model)?;
                    let gs = scratch[index];
                    ts -= (gs - re(gs)) / gdot;
                }
            }
            let y_event = seg.eval(ts);
            seg.t1 = ts;
            if let Some(obs) = observer.as_mut() {
                obs(&seg);
            }
            return Ok(Outcome {
                t: ts,
                y: y_event,
                stop: Stop::Event { index },
                stats,
            });
        }

        if let Some(obs) = observer.as_mut() {
            let seg = Segment::new(t, t_new, hs, &y, &y1, [&k1, &k2, &k3, &k4, &k5, &k6, &k7]);
            obs(&seg);
        }
        for i in 0..m {
            g_prev[i] = re(g_buf[i]);
            if g_prev[i].abs() >= EVENT_ARM_THRESHOLD {
                armed[i] = true;
            }
        }
        t = t_new;
        y = y1;
        k1 = k7;
        if hits_end {
            return Ok(Outcome {
                t,
                y,
                stop: Stop::EndTime,
                stats,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualSVec64, HyperDual64};
    use std::f64::consts::{FRAC_PI_2, LN_2, PI};

    /// y' = −k y with an optional falling event y − level.
    struct Decay<S> {
        k: S,
        level: Option<f64>,
    }

    impl<S: Real> OdeSystem<S, 1> for Decay<S> {
        type Error = String;
        fn rhs(&mut self, _t: S, y: &[S; 1]) -> Result<[S; 1], String> {
            Ok([-(self.k * y[0])])
        }
        fn event_count(&self) -> usize {
            usize::from(self.level.is_some())
        }
        fn events(&mut self, _t: S, y: &[S; 1], out: &mut [S]) -> Result<(), String> {
            out[0] = y[0] - self.level.unwrap_or(0.0);
            Ok(())
        }
        fn direction(&self, _index: usize) -> Direction {
            Direction::Falling
        }
    }

    /// x'' = −x as [x, v], with the events x (direction `dir`) and, optionally, v (Falling).
    struct Oscillator {
        dir: Option<Direction>,
        velocity_event: bool,
    }

    impl<S: Real> OdeSystem<S, 2> for Oscillator {
        type Error = String;
        fn rhs(&mut self, _t: S, y: &[S; 2]) -> Result<[S; 2], String> {
            Ok([y[1], -y[0]])
        }
        fn event_count(&self) -> usize {
            usize::from(self.dir.is_some()) + usize::from(self.velocity_event)
        }
        fn events(&mut self, _t: S, y: &[S; 2], out: &mut [S]) -> Result<(), String> {
            let mut i = 0;
            if self.dir.is_some() {
                out[0] = y[0];
                i = 1;
            }
            if self.velocity_event {
                out[i] = y[1];
            }
            Ok(())
        }
        fn direction(&self, index: usize) -> Direction {
            match (index, self.dir) {
                (0, Some(d)) => d,
                _ => Direction::Falling,
            }
        }
    }

    fn osc(dir: Option<Direction>) -> Oscillator {
        Oscillator {
            dir,
            velocity_event: false,
        }
    }

    fn tight() -> Settings {
        Settings {
            rtol: 1e-12,
            atol: 1e-14,
            ..Settings::default()
        }
    }

    #[test]
    fn exponential_decay_accuracy_and_fsal() {
        let mut sys = Decay {
            k: 1.0,
            level: None,
        };
        let out = integrate(&mut sys, 0.0, [1.0], 5.0, &Settings::default(), None).unwrap();
        assert_eq!(out.stop, Stop::EndTime);
        assert_eq!(out.t, 5.0);
        assert!((out.y[0] - (-5.0f64).exp()).abs() < 1e-8 * (-5.0f64).exp());
        let s = out.stats;
        assert!(s.accepted > 5 && s.accepted < 500, "{s:?}");
        // One rhs at t0, one for the initial-step probe, six per attempted step (FSAL).
        assert_eq!(s.rhs_evals, 2 + 6 * (s.accepted + s.rejected));
        assert_eq!(s.event_evals, 0);
    }

    #[test]
    fn harmonic_oscillator_ten_periods() {
        let t_end = 20.0 * PI;
        let out = integrate(
            &mut osc(None),
            0.0,
            [1.0, 0.0],
            t_end,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert_eq!(out.t, t_end);
        let [x, v] = out.y;
        assert!(
            (x - t_end.cos()).abs() < 1e-8,
            "x error {}",
            x - t_end.cos()
        );
        assert!(
            (v + t_end.sin()).abs() < 1e-8,
            "v error {}",
            v + t_end.sin()
        );
        let energy_drift = (x * x + v * v - 1.0).abs();
        assert!(energy_drift < 1e-8, "energy drift {energy_drift}");
    }

    #[test]
    fn dense_output_is_accurate_and_segments_are_contiguous() {
        let t_end = 4.0 * PI;
        let mut segs: Vec<Segment<f64, 2>> = Vec::new();
        let mut obs = |s: &Segment<f64, 2>| segs.push(*s);
        let out = integrate(
            &mut osc(None),
            0.0,
            [1.0, 0.0],
            t_end,
            &Settings::default(),
            Some(&mut obs),
        )
        .unwrap();
        assert_eq!(segs.len(), out.stats.accepted);
        assert_eq!(segs[0].t0(), 0.0);
        assert_eq!(segs.last().unwrap().t1(), t_end);
        let mut worst = 0.0f64;
        for (i, s) in segs.iter().enumerate() {
            if i > 0 {
                assert_eq!(s.t0(), segs[i - 1].t1());
            }
            for th in [0.1, 0.3, 0.5, 0.77, 0.95] {
                let t = s.t0() + th * (s.t1() - s.t0());
                let [x, v] = s.eval(t);
                worst = worst.max((x - t.cos()).abs()).max((v + t.sin()).abs());
            }
        }
        assert!(worst < 1e-8, "dense output error {worst}");
        assert!(worst > 0.0);
    }

    #[test]
    fn event_at_quarter_period() {
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            0.0,
            [1.0, 0.0],
            10.0,
            &tight(),
            None,
        )
        .unwrap();
        assert_eq!(out.stop, Stop::Event { index: 0 });
        assert!(
            (out.t - FRAC_PI_2).abs() < 1e-12,
            "t error {}",
            out.t - FRAC_PI_2
        );
        assert!(out.y[0].abs() < 1e-12);
        assert!((out.y[1] + 1.0).abs() < 1e-12);
        // Post-crossing side of the bracket.
        assert!(out.y[0] <= 1e-15);
    }

    #[test]
    fn event_at_quarter_period_default_settings() {
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            0.0,
            [1.0, 0.0],
            10.0,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert!(
            (out.t - FRAC_PI_2).abs() < 1e-10,
            "t error {}",
            out.t - FRAC_PI_2
        );
    }

    #[test]
    fn direction_handling() {
        let run =
            |dir| integrate(&mut osc(Some(dir)), 0.0, [1.0, 0.0], 10.0, &tight(), None).unwrap();
        // x = cos t: falls through 0 at π/2, rises at 3π/2.
        assert!((run(Direction::Falling).t - FRAC_PI_2).abs() < 1e-12);
        assert!((run(Direction::Rising).t - 3.0 * FRAC_PI_2).abs() < 1e-12);
        assert!((run(Direction::Either).t - FRAC_PI_2).abs() < 1e-12);
        // Rising never happens before t_end = 4: the integration ends at t_end.
        let out = integrate(
            &mut osc(Some(Direction::Rising)),
            0.0,
            [1.0, 0.0],
            4.0,
            &tight(),
            None,
        )
        .unwrap();
        assert_eq!(out.stop, Stop::EndTime);
        assert_eq!(out.t, 4.0);
    }

    #[test]
    fn earliest_of_several_events_wins() {
        // Events: x (Rising) and v (Falling).
        let mut sys = Oscillator {
            dir: Some(Direction::Rising),
            velocity_event: true,
        };
        // From (1, 0): x = cos t rises at 3π/2; v = −sin t starts at 0 (disarmed), rises at π
        // and falls only at 2π, so event 0 wins.
        let out = integrate(&mut sys, 0.0, [1.0, 0.0], 10.0, &tight(), None).unwrap();
        assert_eq!(out.stop, Stop::Event { index: 0 });
        assert!((out.t - 3.0 * FRAC_PI_2).abs() < 1e-12);
        // From (0, 1): x = sin t (disarmed at 0) rises at 2π; v = cos t falls at π/2.
        let out = integrate(&mut sys, 0.0, [0.0, 1.0], 10.0, &tight(), None).unwrap();
        assert_eq!(out.stop, Stop::Event { index: 1 });
        assert!((out.t - FRAC_PI_2).abs() < 1e-12, "{}", out.t);
    }

    #[test]
    fn no_refire_at_start() {
        // Start exactly on x = 0 moving down: Either would fire at t = 0⁺ without the rule; the
        // event is disarmed until |x| grows, so the next crossing (rising, at t = π) fires.
        let out = integrate(
            &mut osc(Some(Direction::Either)),
            0.0,
            [0.0, -1.0],
            10.0,
            &tight(),
            None,
        )
        .unwrap();
        assert!((out.t - PI).abs() < 1e-12, "{}", out.t);
        // Just above zero (below the arm threshold) and falling: no immediate refire; the next
        // falling crossing is one period later.
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            0.0,
            [1e-16, -1.0],
            10.0,
            &tight(),
            None,
        )
        .unwrap();
        assert!((out.t - 2.0 * PI).abs() < 1e-11, "{}", out.t);
        // Above the threshold the event is armed from the start and fires at once.
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            0.0,
            [1e-6, -1.0],
            10.0,
            &tight(),
            None,
        )
        .unwrap();
        assert!((out.t - 1e-6f64.atan()).abs() < 1e-13, "{}", out.t);
    }

    #[test]
    fn observer_sees_segment_clipped_at_event() {
        let mut last: Option<Segment<f64, 2>> = None;
        let mut count = 0;
        let mut obs = |s: &Segment<f64, 2>| {
            last = Some(*s);
            count += 1;
        };
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            0.0,
            [1.0, 0.0],
            10.0,
            &tight(),
            Some(&mut obs),
        )
        .unwrap();
        let seg = last.unwrap();
        assert_eq!(count, out.stats.accepted);
        assert_eq!(seg.t1(), out.t);
        assert!(seg.t0() < out.t);
        assert_eq!(seg.eval(seg.t1()), out.y);
    }

    #[test]
    fn end_time_is_hit_exactly() {
        let t0 = 0.1;
        let t_end = 1.234_567_890_123;
        let out = integrate(
            &mut Decay {
                k: 2.0,
                level: None,
            },
            t0,
            [3.0],
            t_end,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert_eq!(out.t, t_end);
        assert!((out.y[0] - 3.0 * (-2.0 * (t_end - t0)).exp()).abs() < 1e-9);
        // Degenerate span: immediate return.
        let out = integrate(
            &mut Decay {
                k: 2.0,
                level: None,
            },
            t0,
            [3.0],
            t0,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert_eq!((out.t, out.y, out.stop), (t0, [3.0], Stop::EndTime));
        assert_eq!(out.stats.rhs_evals, 0);
    }

    #[test]
    fn until_event_with_infinite_end_time_and_step_limits() {
        let mut sys = Decay {
            k: 1.0,
            level: Some(0.25),
        };
        let s = Settings {
            h_max: 0.01,
            ..Settings::default()
        };
        let out = integrate(&mut sys, 0.0, [1.0], f64::INFINITY, &s, None).unwrap();
        assert!((out.t - 4.0f64.ln()).abs() < 1e-10);
        assert!(out.stats.accepted >= 138, "{:?}", out.stats);
        let s = Settings {
            max_steps: 5,
            ..Settings::default()
        };
        let mut sys = Decay {
            k: 1.0,
            level: None,
        };
        assert!(matches!(
            integrate(&mut sys, 0.0, [1.0], f64::INFINITY, &s, None),
            Err(OdeError::MaxSteps { .. })
        ));
    }

    #[test]
    fn failures_are_reported_not_panicked() {
        struct Blowup;
        impl OdeSystem<f64, 1> for Blowup {
            type Error = String;
            fn rhs(&mut self, t: f64, y: &[f64; 1]) -> Result<[f64; 1], String> {
                if t > 5.0 {
                    return Err(format!("out of domain at {t}"));
                }
                Ok([y[0] * y[0]])
            }
            fn event_count(&self) -> usize {
                0
            }
            fn events(&mut self, _: f64, _: &[f64; 1], _: &mut [f64]) -> Result<(), String> {
                Ok(())
            }
            fn direction(&self, _: usize) -> Direction {
                Direction::Either
            }
        }
        let s = Settings::default();
        // y' = y², y(0) = 1 blows up at t = 1.
        let r = integrate(&mut Blowup, 0.0, [1.0], 2.0, &s, None);
        assert!(
            matches!(
                r,
                Err(OdeError::StepSizeTooSmall { t, .. } | OdeError::NonFinite { t })
                    if (t - 1.0).abs() < 1e-3
            ),
            "{r:?}"
        );
        // y' = y², y(0) = 0 stays at 0; the model fails beyond t = 5.
        let r = integrate(&mut Blowup, 0.0, [0.0], 10.0, &s, None);
        assert!(
            matches!(r, Err(OdeError::Model(ref m)) if m.contains("out of domain")),
            "{r:?}"
        );
        let r = integrate(&mut Blowup, 0.0, [f64::NAN], 1.0, &s, None);
        assert!(matches!(r, Err(OdeError::NonFinite { .. })));
        let r = integrate(&mut Blowup, 1.0, [0.0], 0.5, &s, None);
        assert!(matches!(r, Err(OdeError::InvalidInput { .. })));
        let bad = Settings {
            rtol: 0.0,
            atol: 0.0,
            ..s
        };
        let r = integrate(&mut Blowup, 0.0, [0.0], 0.5, &bad, None);
        assert!(matches!(r, Err(OdeError::InvalidInput { .. })));
        assert!(r.unwrap_err().to_string().contains("both be zero"));
    }

    #[test]
    fn sensitivity_to_initial_state() {
        let (k, y0, t_end) = (0.7, 2.0, 3.0);
        let mut sys = Decay {
            k: Dual64::from(k),
            level: None,
        };
        let out = integrate(
            &mut sys,
            Dual64::from(0.0),
            [Dual64::new(y0, 1.0)],
            t_end,
            &Settings::default(),
            None,
        )
        .unwrap();
        let exact = (-k * t_end).exp();
        assert!((out.y[0].re - y0 * exact).abs() < 1e-9);
        assert!(
            (out.y[0].eps - exact).abs() < 1e-8 * exact,
            "{}",
            out.y[0].eps - exact
        );
    }

    #[test]
    fn sensitivity_to_parameter() {
        let (k, y0, t_end) = (0.7, 2.0, 3.0);
        let mut sys = Decay {
            k: Dual64::new(k, 1.0),
            level: None,
        };
        let out = integrate(
            &mut sys,
            Dual64::from(0.0),
            [Dual64::from(y0)],
            t_end,
            &Settings::default(),
            None,
        )
        .unwrap();
        let exact = -t_end * y0 * (-k * t_end).exp();
        assert!((out.y[0].eps - exact).abs() < 1e-8 * exact.abs());
        assert_eq!(out.t.eps, 0.0);
    }

    #[test]
    fn event_time_sensitivity_to_parameter() {
        let (k, y0) = (0.7, 1.0);
        let mut sys = Decay {
            k: Dual64::new(k, 1.0),
            level: Some(0.5),
        };
        let out = integrate(
            &mut sys,
            Dual64::from(0.0),
            [Dual64::from(y0)],
            f64::INFINITY,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert_eq!(out.stop, Stop::Event { index: 0 });
        // t* = ln(2)/k, dt*/dk = −ln(2)/k² (= ln(0.5)/k²).
        assert!((out.t.re - LN_2 / k).abs() < 1e-10);
        let exact = -LN_2 / (k * k);
        assert!(
            (out.t.eps - exact).abs() < 1e-8 * exact.abs(),
            "{}",
            out.t.eps - exact
        );
        // y(t*) = 0.5 whatever k is.
        assert!((out.y[0].re - 0.5).abs() < 1e-12);
        assert!(out.y[0].eps.abs() < 1e-8, "{}", out.y[0].eps);
    }

    #[test]
    fn two_direction_sensitivities() {
        let (k, y0, level) = (1.3, 2.0, 0.5);
        let dk = DualSVec64::<2>::from_re(k).derivative(1);
        let dy0 = DualSVec64::<2>::from_re(y0).derivative(0);
        let grad = |x: DualSVec64<2>| x.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
        // Fixed end time.
        let t_end = 1.5;
        let out = integrate(
            &mut Decay { k: dk, level: None },
            DualSVec64::<2>::from(0.0),
            [dy0],
            t_end,
            &Settings::default(),
            None,
        )
        .unwrap();
        let e = (-k * t_end).exp();
        let g = grad(out.y[0]);
        assert!((g[0] - e).abs() < 1e-8 * e);
        assert!((g[1] + t_end * y0 * e).abs() < 1e-8 * t_end * y0 * e);
        // Event y = level: t* = ln(y0/level)/k.
        let out = integrate(
            &mut Decay {
                k: dk,
                level: Some(level),
            },
            DualSVec64::<2>::from(0.0),
            [dy0],
            f64::INFINITY,
            &Settings::default(),
            None,
        )
        .unwrap();
        let l = (y0 / level).ln();
        let g = grad(out.t);
        assert!((out.t.re - l / k).abs() < 1e-10);
        assert!((g[0] - 1.0 / (k * y0)).abs() < 1e-8 / (k * y0), "{g}");
        assert!((g[1] + l / (k * k)).abs() < 1e-8 * l / (k * k), "{g}");
        let gy = grad(out.y[0]);
        assert!(gy.amax() < 1e-8, "{gy}");
    }

    #[test]
    fn oscillator_event_state_sensitivities() {
        // Seeds: x0 (0) and v0 (1). At the root of x: dt*/dx0 = 0, dt*/dv0 = 1/x0;
        // v* = −x0 sin t* + v0 cos t*: dv*/dx0 = −1, dv*/dv0 = 0; x* ≡ 0.
        let x0 = DualSVec64::<2>::from_re(1.0).derivative(0);
        let v0 = DualSVec64::<2>::from_re(0.0).derivative(1);
        let out = integrate(
            &mut osc(Some(Direction::Falling)),
            DualSVec64::<2>::from(0.0),
            [x0, v0],
            10.0,
            &tight(),
            None,
        )
        .unwrap();
        let grad = |x: DualSVec64<2>| x.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
        let (gt, gx, gv) = (grad(out.t), grad(out.y[0]), grad(out.y[1]));
        assert!((gt[0]).abs() < 1e-9 && (gt[1] - 1.0).abs() < 1e-9, "{gt}");
        assert!(gx.amax() < 1e-9, "{gx}");
        assert!((gv[0] + 1.0).abs() < 1e-9 && gv[1].abs() < 1e-9, "{gv}");
    }

    #[test]
    fn start_time_sensitivity() {
        // Autonomous decay started at a dual t0: the event time shifts one-to-one, the event
        // state does not move; at the end time the final time carries t0's dual part.
        let (k, t0) = (0.9, 0.3);
        let mut sys = Decay {
            k: Dual64::from(k),
            level: Some(0.5),
        };
        let out = integrate(
            &mut sys,
            Dual64::new(t0, 1.0),
            [Dual64::from(1.0)],
            f64::INFINITY,
            &Settings::default(),
            None,
        )
        .unwrap();
        assert!((out.t.eps - 1.0).abs() < 1e-9, "{}", out.t.eps);
        assert!(out.y[0].eps.abs() < 1e-9);

        let t_end = 2.0;
        let mut last = None;
        let mut obs = |s: &Segment<Dual64, 1>| last = Some(*s);
        let mut sys = Decay {
            k: Dual64::from(k),
            level: None,
        };
        let out = integrate(
            &mut sys,
            Dual64::new(t0, 1.0),
            [Dual64::from(1.0)],
            t_end,
            &Settings::default(),
            Some(&mut obs),
        )
        .unwrap();
        assert_eq!(out.t.re, t_end);
        assert_eq!(out.t.eps, 1.0);
        assert!(out.y[0].eps.abs() < 1e-9);
        // At the fixed absolute time t_end: y = exp(−k (t_end − t0)), dy/dt0 = k y.
        let y_fixed = last.unwrap().eval(Dual64::from(t_end));
        let y = (-k * (t_end - t0)).exp();
        assert!((y_fixed[0].re - y).abs() < 1e-9);
        assert!(
            (y_fixed[0].eps - k * y).abs() < 1e-8,
            "{}",
            y_fixed[0].eps - k * y
        );
    }

    #[test]
    fn second_order_event_sensitivity_with_hyperdual() {
        // t* = L/k with L = ln(y0/level): d²t*/dk² = 2L/k³.
        let (k, y0, level) = (0.8, 1.0, 0.5);
        let mut sys = Decay {
            k: HyperDual64::new(k, 1.0, 1.0, 0.0),
            level: Some(level),
        };
        let out = integrate(
            &mut sys,
            HyperDual64::from(0.0),
            [HyperDual64::from(y0)],
            f64::INFINITY,
            &Settings::default(),
            None,
        )
        .unwrap();
        let l = (y0 / level).ln();
        assert!((out.t.eps1 + l / (k * k)).abs() < 1e-8);
        let d2 = 2.0 * l / (k * k * k);
        assert!(
            (out.t.eps1eps2 - d2).abs() < 1e-6 * d2,
            "{}",
            out.t.eps1eps2 - d2
        );
        assert!(out.y[0].eps1eps2.abs() < 1e-6, "{}", out.y[0].eps1eps2);
    }
}
