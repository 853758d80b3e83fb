//! Embedded Runge–Kutta integration (Dormand–Prince 8(5,3) or 5(4)) with dense output and exact
//! event location, generic over the scalar type.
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
//! Two pairs are available through [`Settings::method`]: [`Method::Dop853`] (default; 8th order,
//! the cheapest at tight tolerances) and [`Method::Dopri5`] (5th order). Both run through one
//! embedded Runge–Kutta driver (stage loop, error norm, dense-output builder) over their
//! Butcher tableaux (`crate::tableau::Tableau`, coefficients in `dopri5.rs` and `dop853.rs`).
//!
//! Time is in seconds (any consistent unit works); `t_end` is absolute, not a duration.

use crate::error::{positive, SettingsError, POSITIVE};
use crate::scalar::{re, Real};
use crate::tableau::{ErrorEstimate, Row, Tableau};
use crate::{dop853, dopri5};
use thiserror::Error;

/// Safety factor of the step-size controller (both pairs, as in `dopri5.f` and `dop853.f`).
const SAFETY: f64 = 0.9;
/// Step-size factor after a trial step with non-finite values (both methods).
const FAC_NON_FINITE: f64 = 0.2;
/// Maximum number of bracketing iterations when locating one event root.
const ROOT_MAX_ITER: usize = 200;
/// Half-width of the finite-difference stencil for the event slope, relative to the step size.
const SLOPE_STEP: f64 = 1e-2;

/// An event whose real part is below this absolute value (in the event function's unit) at the
/// start of an integration is disarmed: it cannot fire until its real part has once reached at
/// least this magnitude at the end of an accepted step. This prevents an event that the caller
/// has just handled (and restarted from) from re-firing immediately.
pub const EVENT_ARM_THRESHOLD: f64 = 1e-14;

/// Runge–Kutta pair used by [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Dormand–Prince 5(4) (`dopri5`): 6 right-hand-side evaluations per attempted step (FSAL),
    /// 4th-order dense output at no extra cost.
    Dopri5,
    /// Dormand–Prince 8(5,3) (`dop853`): 11 right-hand-side evaluations per attempted step plus
    /// 1 per accepted step (FSAL), error estimate combining the 5th- and 3rd-order embedded
    /// solutions. Its 7th-order dense output needs 3 more evaluations per step; they are spent
    /// only on steps whose dense output is used (a step in which an armed event changes sign, and
    /// every step when an observer is given).
    #[default]
    Dop853,
}

/// Integrator settings. Tolerances are applied to real parts only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Runge–Kutta pair.
    pub method: Method,
    /// Relative tolerance (dimensionless), ≥ 0.
    pub rtol: f64,
    /// Absolute tolerance, in the units of the state components, ≥ 0 (`rtol` and `atol` not both 0).
    pub atol: f64,
    /// Initial step size in seconds; `None` selects it automatically (Hairer's `hinit`, one extra
    /// right-hand-side evaluation). When restarting after an event, [`Outcome::last_step`] of the
    /// previous call is a good value.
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
    /// DOP853, rtol 1e-10, atol 1e-12, automatic initial step, unbounded step, h_min 1e-14 s,
    /// 100 000 steps, event time tolerance 1e-14 s.
    fn default() -> Self {
        Self {
            method: Method::Dop853,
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
impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        let tol = |v: f64| v >= 0.0 && v.is_finite();
        let non_negative = "finite and non-negative";
        check("rtol", self.rtol, tol(self.rtol), non_negative)?;
        check("atol", self.atol, tol(self.atol), non_negative)?;
        let both = self.rtol != 0.0 || self.atol != 0.0;
        check("atol", self.atol, both, "non-zero when rtol is zero")?;
        check("h_max", self.h_max, self.h_max > 0.0, "positive")?;
        check("h_min", self.h_min, tol(self.h_min), non_negative)?;
        if let Some(h) = self.h_init {
            check("h_init", h, positive(h), POSITIVE)?;
        }
        let e = self.event_time_tol;
        check("event_time_tol", e, e > 0.0, "positive")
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

/// Maximum number of coefficient arrays of a [`Segment`] (8 for DOP853, 5 for DOPRI5).
pub(crate) const MAX_COEF: usize = 8;

/// One accepted step with its continuous extension: 7th order for [`Method::Dop853`], 4th order
/// for [`Method::Dopri5`].
///
/// The step starts at `t0()` and has real length `h` (seconds); `t1()` is its end, clipped to the
/// event time for the final segment of an integration stopped by an event. Dual parts of `t0()`
/// are those of the integration's start time.
///
/// Internally the interpolant is `c0 + θ(c1 + θ'(c2 + θ(c3 + θ'(c4 + θ(c5 + θ'(c6 + θ c7))))))`
/// with `θ = (t − t0)/h`, `θ' = 1 − θ` (Hairer's form; DOPRI5 uses `c0…c4`).
#[derive(Debug, Clone, Copy)]
pub struct Segment<S, const N: usize> {
    t0: S,
    t1: S,
    h: f64,
    /// Number of coefficient arrays in use (≤ `MAX_COEF`).
    len: usize,
    coef: [[S; N]; MAX_COEF],
}

impl<S: Real, const N: usize> Segment<S, N> {
    /// Start time of the segment (seconds).
    pub fn t0(&self) -> S {
        self.t0
    }

    /// End time of the segment (seconds): the step end, or the event time for the final segment.
    pub fn t1(&self) -> S {
        self.t1
    }

    /// State at time `t` (seconds) from the continuous extension (7th order in the step size for
    /// DOP853, 4th order for DOPRI5).
    ///
    /// Valid on `[t0(), t1()]`; outside it the interpolating polynomial is extrapolated.
    /// `t` may carry dual parts: with `θ = (t − t0)/h` the result is the interpolant at `θ`, so
    /// dual parts of `t − t0()` enter through the interpolant's time derivative. In particular
    /// `eval(S::from(τ))` gives the state at the fixed absolute time `τ`.
    pub fn eval(&self, t: S) -> [S; N] {
        let th = (t - self.t0) / self.h;
        let om = S::from(1.0) - th;
        let c = &self.coef[..self.len.clamp(1, MAX_COEF)];
        std::array::from_fn(|i| {
            let Some((last, inner)) = c.split_last() else {
                return S::from(0.0);
            };
            let mut acc = last[i];
            // Multiplier between c_j and c_{j+1}: θ' for odd j, θ for even j.
            for (j, cj) in inner.iter().enumerate().skip(1).rev() {
                acc = cj[i] + if j % 2 == 1 { om * acc } else { th * acc };
            }
            if inner.is_empty() {
                acc
            } else {
                inner[0][i] + th * acc
            }
        })
    }

    /// State at real offset `tau` (seconds) after `t0()`; same as `eval(t0() + tau)` but with
    /// a real interpolation parameter (cheaper, and exact in the offset).
    fn eval_offset(&self, tau: f64) -> [S; N] {
        let th = tau / self.h;
        let om = 1.0 - th;
        let c = &self.coef[..self.len.clamp(1, MAX_COEF)];
        std::array::from_fn(|i| {
            let Some((last, inner)) = c.split_last() else {
                return S::from(0.0);
            };
            let mut acc = last[i];
            for (j, cj) in inner.iter().enumerate().skip(1).rev() {
                acc = cj[i] + acc * if j % 2 == 1 { om } else { th };
            }
            if inner.is_empty() {
                acc
            } else {
                inner[0][i] + acc * th
            }
        })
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

debug_display!(Stop);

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
    /// Step size (seconds) the controller proposes after the last accepted step, ≤ `h_max`.
    /// It refers to the whole last step, not to its part before an event: pass it as
    /// [`Settings::h_init`] when restarting after an event (see [`Outcome::next_h_init`]) to skip
    /// the initial-step probe. If the last step was shortened to land on `t_end`, the growth
    /// limit of the controller is lifted up to the step that had been planned before shortening.
    /// `0.0` if no step was taken and `h_init` was `None` (zero-length span).
    pub last_step: f64,
}

impl<S, const N: usize> Outcome<S, N> {
    /// `Some(last_step)` if it is a valid [`Settings::h_init`] (finite and positive).
    pub fn next_h_init(&self) -> Option<f64> {
        (self.last_step > 0.0 && self.last_step.is_finite()).then_some(self.last_step)
    }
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
    /// Invalid settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
}

fn all_finite<S: Real>(v: &[S]) -> bool {
    v.iter().all(|x| re(*x).is_finite())
}

fn validate<E>(settings: &Settings, t0: f64, t_end: f64) -> Result<(), OdeError<E>> {
    settings.validate()?;
    if t_end.is_nan() || t_end < t0 {
        return Err(OdeError::InvalidInput {
            reason: "t_end must not be NaN or before t0",
        });
    }
    Ok(())
}

/// Hairer's automatic initial step (real parts only); `expo` is `1/order` of the method.
fn initial_step<S: Real, const N: usize, Sys: OdeSystem<S, N>>(
    sys: &mut Sys,
    t: S,
    y: &[S; N],
    f0: &[S; N],
    settings: &Settings,
    expo: f64,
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
    let y1: [S; N] = std::array::from_fn(|i| y[i] + f0[i] * h0);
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
        (0.01 / der12).powf(expo)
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

/// `Σ_j w_j k_j[i]` over a sparse row, summed in the row's order.
#[inline(always)]
fn weighted<S: Real, const N: usize, const K: usize>(row: Row, k: &[[S; N]; K], i: usize) -> S {
    let ((j0, w0), rest) = row.split_first().expect("tableau rows are not empty");
    let mut acc = k[*j0][i] * *w0;
    for &(j, w) in rest {
        acc += k[j][i] * w;
    }
    acc
}

/// `Σ_j w_j re(k_j[i])` over a sparse row, summed in the row's order.
#[inline(always)]
fn weighted_re<S: Real, const N: usize, const K: usize>(
    row: Row,
    k: &[[S; N]; K],
    i: usize,
) -> f64 {
    let ((j0, w0), rest) = row.split_first().expect("tableau rows are not empty");
    let mut acc = w0 * re(k[*j0][i]);
    for &(j, w) in rest {
        acc += w * re(k[j][i]);
    }
    acc
}

/// Argument `y + h·Σ_j w_j k_j` of a stage (or the new state, for the weights `b`).
#[inline(always)]
fn stage_state<S: Real, const N: usize, const K: usize>(
    y: &[S; N],
    h: f64,
    row: Row,
    k: &[[S; N]; K],
) -> [S; N] {
    std::array::from_fn(|i| y[i] + weighted(row, k, i) * h)
}

/// Error scale `atol + rtol·max(|y0_i|, |y1_i|)` on real parts.
#[inline(always)]
fn err_scale<S: Real>(settings: &Settings, y0: S, y1: S) -> f64 {
    settings.atol + settings.rtol * re(y0).abs().max(re(y1).abs())
}

/// Real error norm of a trial step of size `h` from `y` to `y1` with stages `k`, as described by
/// [`ErrorEstimate`] (≤ 1: accept; non-finite stages give a non-finite norm).
fn error_norm<S: Real, const N: usize, const K: usize>(
    tab: &Tableau<K>,
    settings: &Settings,
    h: f64,
    y: &[S; N],
    y1: &[S; N],
    k: &[[S; N]; K],
) -> f64 {
    let n = N.max(1) as f64;
    match tab.error {
        ErrorEstimate::Single(e) => {
            let mut err_sq = 0.0;
            for i in 0..N {
                let ei = h * weighted_re(e, k, i);
                err_sq += (ei / err_scale(settings, y[i], y1[i])).powi(2);
            }
            (err_sq / n).sqrt()
        }
        ErrorEstimate::Combined { er, bhh } => {
            let (mut err5, mut err3) = (0.0, 0.0);
            for i in 0..N {
                let sk = err_scale(settings, y[i], y1[i]);
                let mut e3 = weighted_re(tab.b(), k, i);
                for &(j, w) in bhh {
                    e3 -= w * re(k[j][i]);
                }
                let e5 = weighted_re(er, k, i);
                err3 += (e3 / sk).powi(2);
                err5 += (e5 / sk).powi(2);
            }
            let mut deno = err5 + 0.01 * err3;
            if deno <= 0.0 {
                deno = 1.0;
            }
            h * err5 / (n * deno).sqrt()
        }
    }
}

/// Calls the right-hand side, counting the evaluation and mapping a model error.
#[inline(always)]
fn f<S: Real, const N: usize, Sys: OdeSystem<S, N>>(
    sys: &mut Sys,
    t: S,
    y: &[S; N],
    stats: &mut Stats,
) -> Result<[S; N], OdeError<Sys::Error>> {
    stats.rhs_evals += 1;
    sys.rhs(t, y).map_err(OdeError::Model)
}

/// Evaluates the stages `first..last` of a step of real size `h` from `(t, y)` into `k` (the
/// stages before `first` are already in `k`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stages<S: Real, const N: usize, const K: usize, Sys: OdeSystem<S, N>>(
    tab: &Tableau<K>,
    sys: &mut Sys,
    t: S,
    y: &[S; N],
    h: f64,
    k: &mut [[S; N]; K],
    range: std::ops::Range<usize>,
    stats: &mut Stats,
) -> Result<(), OdeError<Sys::Error>> {
    for i in range {
        let yi = stage_state(y, h, tab.a[i], k);
        k[i] = f(sys, t + tab.c[i] * h, &yi, stats)?;
    }
    Ok(())
}

/// Dense output of an accepted step of real size `h` from `(t, y)` to `(t_new, y1)` with the
/// stages `k` of the step and its FSAL stage; evaluates the extra dense-output stages into `k`.
/// `None` if one of them is not finite.
#[allow(clippy::too_many_arguments)]
fn segment<S: Real, const N: usize, const K: usize, Sys: OdeSystem<S, N>>(
    tab: &Tableau<K>,
    sys: &mut Sys,
    t: S,
    t_new: S,
    h: f64,
    y: &[S; N],
    y1: &[S; N],
    k: &mut [[S; N]; K],
    stats: &mut Stats,
) -> Result<Option<Segment<S, N>>, OdeError<Sys::Error>> {
    let extra = tab.fsal + 1..K;
    stages(tab, sys, t, y, h, k, extra.clone(), stats)?;
    if !k[extra].iter().all(|ki| all_finite(ki)) {
        return Ok(None);
    }
    let mut coef = [[S::from(0.0); N]; MAX_COEF];
    coef[0] = *y;
    coef[1] = std::array::from_fn(|i| y1[i] - y[i]);
    coef[2] = std::array::from_fn(|i| k[0][i] * h - coef[1][i]);
    coef[3] = std::array::from_fn(|i| coef[1][i] - k[tab.fsal][i] * h - coef[2][i]);
    for (c, &row) in coef[4..].iter_mut().zip(tab.dense) {
        *c = std::array::from_fn(|i| weighted(row, k, i) * h);
    }
    Ok(Some(Segment {
        t0: t,
        t1: t_new,
        h,
        len: 4 + tab.dense.len(),
        coef,
    }))
}

/// Integrates `sys` from `(t0, y0)` until the real time reaches `t_end` (seconds, absolute,
/// `≥ re(t0)`, may be `f64::INFINITY`) or an event fires.
///
/// * Steps: the pair of [`Settings::method`] with FSAL, Hairer error norm
///   `sqrt(mean((err_i/sc_i)²))`, `sc_i = atol + rtol·max(|y0_i|, |y1_i|)` on real parts
///   (DOP853: Hairer's combination of the 5th- and 3rd-order estimates), safety 0.9, step factor
///   `0.9·err^(−1/5)` in [0.2, 10] (DOPRI5) or `0.9·err^(−1/8)` in [0.333, 6] (DOP853), no
///   increase right after a rejection. The last step is clipped to land exactly on `t_end` (a
///   step that would end within 1 % of `t_end` is stretched to it). Trial steps with non-finite
///   values (including the extra DOP853 dense-output stages when they are needed) are rejected
///   with factor 0.2; if that drives the step below `h_min` the result is
///   [`OdeError::NonFinite`]. Dual parts are not checked for finiteness.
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
///   With DOP853 an observer costs 3 extra right-hand-side evaluations per step.
/// * `Outcome::last_step` is the controller's proposal for a following step (see there).
///
/// Both pairs run through one driver over their `Tableau`s. No heap allocation per step; the
/// stages live in a fixed array, event buffers are allocated once per call.
pub fn integrate<S: Real, const N: usize, Sys: OdeSystem<S, N>>(
    sys: &mut Sys,
    t0: S,
    y0: [S; N],
    t_end: f64,
    settings: &Settings,
    observer: Option<&mut Observer<'_, S, N>>,
) -> Result<Outcome<S, N>, OdeError<Sys::Error>> {
    match settings.method {
        Method::Dopri5 => run(&dopri5::TABLEAU, sys, t0, y0, t_end, settings, observer),
        Method::Dop853 => run(&dop853::TABLEAU, sys, t0, y0, t_end, settings, observer),
    }
}

/// [`integrate`] with the pair `tab`.
fn run<S: Real, const N: usize, const K: usize, Sys: OdeSystem<S, N>>(
    tab: &Tableau<K>,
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
    validate::<Sys::Error>(settings, re(t0), t_end)?;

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
            last_step: settings.h_init.map_or(0.0, |h| h.min(settings.h_max)),
        });
    }

    // Stages of the current step; k[0] = f(t, y) (the previous step's FSAL stage).
    let mut k = [[S::from(0.0); N]; K];
    k[0] = f(sys, t, &y, &mut stats)?;
    if !all_finite(&k[0]) {
        return Err(OdeError::NonFinite { t: re(t) });
    }
    let mut h = match settings.h_init {
        Some(h) => h.min(settings.h_max),
        None => initial_step(sys, t, &y, &k[0], settings, tab.hinit_expo, &mut stats),
    };
    let mut last_rejected = false;
    // Whether the FSAL stage is evaluated before the error test (DOPRI5) or only for a step
    // that passed it (DOP853).
    let fsal = tab.fsal;
    let fsal_in_error = tab.error.uses(fsal);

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
        let t_new = if hits_end { t - t_re + t_end } else { t + hs };

        // Rejects the trial step because of non-finite values.
        macro_rules! reject_non_finite {
            () => {{
                stats.rejected += 1;
                last_rejected = true;
                h = FAC_NON_FINITE * hs;
                if h < settings.h_min {
                    return Err(OdeError::NonFinite { t: t_re });
                }
                continue;
            }};
        }

        stages(tab, sys, t, &y, hs, &mut k, 1..fsal, &mut stats)?;
        let y1 = stage_state(&y, hs, tab.b(), &k);
        if fsal_in_error {
            k[fsal] = f(sys, t_new, &y1, &mut stats)?;
        }
        let err = error_norm(tab, settings, hs, &y, &y1, &k);
        if !(err.is_finite() && all_finite(&y1)) {
            reject_non_finite!();
        }
        if err > 1.0 {
            stats.rejected += 1;
            last_rejected = true;
            h = hs * (SAFETY * err.powf(-tab.expo)).clamp(tab.fac_min, 1.0);
            continue;
        }
        if !fsal_in_error {
            k[fsal] = f(sys, t_new, &y1, &mut stats)?;
        }
        if !all_finite(&k[fsal]) {
            reject_non_finite!();
        }

        // Events at the step end; the dense output is built only if it is used.
        let mut crossing = false;
        if m > 0 {
            stats.event_evals += 1;
            sys.events(t_new, &y1, &mut g_buf)
                .map_err(OdeError::Model)?;
            if !all_finite(&g_buf) {
                return Err(OdeError::NonFinite { t: t_re });
            }
            crossing = (0..m).any(|i| armed[i] && directions[i].crossed(g_prev[i], re(g_buf[i])));
        }
        let segment = if crossing || observer.is_some() {
            match segment(tab, sys, t, t_new, hs, &y, &y1, &mut k, &mut stats)? {
                Some(seg) => Some(seg),
                None => reject_non_finite!(),
            }
        } else {
            None
        };

        // Accepted step.
        stats.accepted += 1;
        let fac_free = SAFETY * err.powf(-tab.expo);
        let mut fac = fac_free.clamp(tab.fac_min, tab.fac_max);
        if last_rejected {
            fac = fac.min(1.0);
        }
        last_rejected = false;
        let h_planned = h;
        h = (hs * fac).min(settings.h_max);
        let last_step = if hits_end && hs < h_planned {
            // The step was shortened to land on t_end: do not let the growth limit turn the short
            // step into a small proposal.
            h.max(h_planned.min(hs * fac_free)).min(settings.h_max)
        } else {
            h
        };

        let mut earliest: Option<(f64, usize)> = None;
        if let (true, Some(seg)) = (crossing, segment.as_ref()) {
            for i in 0..m {
                let gb = re(g_buf[i]);
                if armed[i] && directions[i].crossed(g_prev[i], gb) {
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
                last_step,
            });
        }

        if let (Some(obs), Some(seg)) = (observer.as_mut(), segment.as_ref()) {
            obs(seg);
        }
        for i in 0..m {
            g_prev[i] = re(g_buf[i]);
            if g_prev[i].abs() >= EVENT_ARM_THRESHOLD {
                armed[i] = true;
            }
        }
        t = t_new;
        y = y1;
        k[0] = k[fsal];
        if hits_end {
            return Ok(Outcome {
                t,
                y,
                stop: Stop::EndTime,
                stats,
                last_step,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualSVec64, HyperDual64};
    use std::f64::consts::{FRAC_PI_2, LN_2, PI};

    const METHODS: [Method; 2] = [Method::Dopri5, Method::Dop853];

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

    /// Pendulum θ'' = −(g/l)·sin θ as [θ, ω], with an optional event θ (Either direction);
    /// `g_over_l` may carry a dual part (parameter sensitivity).
    struct Pendulum<S> {
        g_over_l: S,
        event: bool,
    }

    impl<S: Real> OdeSystem<S, 2> for Pendulum<S> {
        type Error = String;
        fn rhs(&mut self, _t: S, y: &[S; 2]) -> Result<[S; 2], String> {
            Ok([y[1], -(self.g_over_l * y[0].sin())])
        }
        fn event_count(&self) -> usize {
            usize::from(self.event)
        }
        fn events(&mut self, _t: S, y: &[S; 2], out: &mut [S]) -> Result<(), String> {
            out[0] = y[0];
            Ok(())
        }
        fn direction(&self, _index: usize) -> Direction {
            Direction::Either
        }
    }

    /// A system without events, `y' = f(t, y)`, from its right-hand side `f`.
    #[derive(Clone, Copy)]
    struct Eventless<const N: usize>(fn(f64, &[f64; N]) -> Result<[f64; N], String>);

    impl<const N: usize> OdeSystem<f64, N> for Eventless<N> {
        type Error = String;
        fn rhs(&mut self, t: f64, y: &[f64; N]) -> Result<[f64; N], String> {
            (self.0)(t, y)
        }
        fn event_count(&self) -> usize {
            0
        }
        fn events(&mut self, _: f64, _: &[f64; N], _: &mut [f64]) -> Result<(), String> {
            Ok(())
        }
        fn direction(&self, _: usize) -> Direction {
            Direction::Either
        }
    }

    /// Kepler problem [x, y, vx, vy] with μ = 1.
    fn kepler(_t: f64, y: &[f64; 4]) -> Result<[f64; 4], String> {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        Ok([y[2], y[3], -y[0] / r3, -y[1] / r3])
    }

    /// Exact Kepler orbit with semi-major axis 1 and eccentricity `e`, at perihelion at t = 0
    /// (period 2π).
    fn kepler_exact(e: f64, t: f64) -> [f64; 4] {
        let mut ea = t;
        for _ in 0..50 {
            ea -= (ea - e * ea.sin() - t) / (1.0 - e * ea.cos());
        }
        let (s, c) = ea.sin_cos();
        let b = (1.0 - e * e).sqrt();
        let d = 1.0 - e * c;
        [c - e, b * s, -s / d, b * c / d]
    }

    /// Max-norm distance.
    fn max_diff<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    fn base(method: Method) -> Settings {
        Settings {
            method,
            ..Settings::default()
        }
    }

    fn tight(method: Method) -> Settings {
        Settings {
            rtol: 1e-12,
            atol: 1e-14,
            ..base(method)
        }
    }

    /// Fixed steps `h` (h_init = h_max = h and tolerances that never reject).
    fn fixed(method: Method, h: f64) -> Settings {
        Settings {
            rtol: 1.0,
            atol: 1.0,
            h_init: Some(h),
            h_max: h,
            ..base(method)
        }
    }

    #[test]
    fn default_method_is_dop853() {
        assert_eq!(Settings::default().method, Method::Dop853);
        assert_eq!(Method::default(), Method::Dop853);
    }

    #[test]
    fn exponential_decay_accuracy_and_fsal() {
        for m in METHODS {
            let mut sys = Decay {
                k: 1.0,
                level: None,
            };
            let out = integrate(&mut sys, 0.0, [1.0], 5.0, &base(m), None).unwrap();
            assert_eq!(out.stop, Stop::EndTime);
            assert_eq!(out.t, 5.0);
            let exact = (-5.0f64).exp();
            assert!((out.y[0] - exact).abs() < 1e-8 * exact, "{m:?}");
            let s = out.stats;
            assert!(s.accepted > 5 && s.accepted < 500, "{m:?} {s:?}");
            // One rhs at t0, one for the initial-step probe, then per attempted step (FSAL):
            // DOPRI5 6; DOP853 11, plus 1 for the end derivative of an accepted step.
            let per_step = match m {
                Method::Dopri5 => 6 * (s.accepted + s.rejected),
                Method::Dop853 => 11 * (s.accepted + s.rejected) + s.accepted,
            };
            assert_eq!(s.rhs_evals, 2 + per_step, "{m:?} {s:?}");
            assert_eq!(s.event_evals, 0);
            assert!(out.last_step > 0.0 && out.next_h_init() == Some(out.last_step));
        }
    }

    #[test]
    fn harmonic_oscillator_ten_periods() {
        let t_end = 20.0 * PI;
        for m in METHODS {
            let out = integrate(&mut osc(None), 0.0, [1.0, 0.0], t_end, &base(m), None).unwrap();
            assert_eq!(out.t, t_end);
            let [x, v] = out.y;
            assert!(
                (x - t_end.cos()).abs() < 1e-8,
                "{m:?} x error {}",
                x - t_end.cos()
            );
            assert!(
                (v + t_end.sin()).abs() < 1e-8,
                "{m:?} v error {}",
                v + t_end.sin()
            );
            let energy_drift = (x * x + v * v - 1.0).abs();
            assert!(energy_drift < 1e-8, "{m:?} energy drift {energy_drift}");
        }
    }

    #[test]
    fn dense_output_is_accurate_and_segments_are_contiguous() {
        let t_end = 4.0 * PI;
        for m in METHODS {
            let mut segs: Vec<Segment<f64, 2>> = Vec::new();
            let mut obs = |s: &Segment<f64, 2>| segs.push(*s);
            let out = integrate(
                &mut osc(None),
                0.0,
                [1.0, 0.0],
                t_end,
                &base(m),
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
                // The interpolant reproduces the step end points.
                let end = s.eval(s.t1());
                let next = segs.get(i + 1).map_or(out.y, |n| n.eval(n.t0()));
                assert!((end[0] - next[0]).abs() < 1e-15 && (end[1] - next[1]).abs() < 1e-15);
                for th in [0.1, 0.3, 0.5, 0.77, 0.95] {
                    let t = s.t0() + th * (s.t1() - s.t0());
                    let [x, v] = s.eval(t);
                    worst = worst.max((x - t.cos()).abs()).max((v + t.sin()).abs());
                }
            }
            let bound = match m {
                Method::Dopri5 => 1e-8,
                Method::Dop853 => 1e-9,
            };
            assert!(worst < bound, "{m:?} dense output error {worst}");
            assert!(worst > 0.0);
        }
    }

    #[test]
    fn dop853_dense_output_on_eccentric_kepler_orbit() {
        // Nonlinear, strongly varying step sizes (e = 0.6), default tolerances, one period.
        let e = 0.6;
        let mut segs: Vec<Segment<f64, 4>> = Vec::new();
        let mut obs = |s: &Segment<f64, 4>| segs.push(*s);
        let y0 = kepler_exact(e, 0.0);
        let out = integrate(
            &mut Eventless(kepler),
            0.0,
            y0,
            2.0 * PI,
            &base(Method::Dop853),
            Some(&mut obs),
        )
        .unwrap();
        assert_eq!(segs.len(), out.stats.accepted);
        let (mut global_dense, mut global_nodes, mut local) = (0.0f64, 0.0f64, 0.0f64);
        let reference = Settings {
            rtol: 1e-14,
            atol: 1e-15,
            ..base(Method::Dop853)
        };
        for s in &segs {
            let (t0, t1) = (s.t0(), s.t1());
            global_nodes = global_nodes.max(max_diff(&s.eval(t1), &kepler_exact(e, t1)));
            for th in [0.13, 0.37, 0.5, 0.71, 0.93] {
                let t = t0 + th * (t1 - t0);
                let (y, ex) = (s.eval(t), kepler_exact(e, t));
                // Interpolation error proper: against an accurate solution from the segment's
                // start state (free of the global error accumulated before the segment).
                let loc =
                    integrate(&mut Eventless(kepler), t0, s.eval(t0), t, &reference, None).unwrap();
                global_dense = global_dense.max(max_diff(&y, &ex));
                local = local.max(max_diff(&y, &loc.y));
            }
        }
        println!(
            "Kepler e = {e}, {} steps: interpolation error {local:e}; global error {global_dense:e} \
             (interior), {global_nodes:e} (nodes)",
            segs.len()
        );
        assert!(local < 1e-9, "interpolation error {local}");
        // The interpolant adds nothing noticeable to the global error.
        assert!(
            global_dense < 1.2 * global_nodes + 1e-11,
            "{global_dense} {global_nodes}"
        );
        assert!(global_dense < 1e-8, "{global_dense}");
    }

    /// Observed orders `log2(e(h)/e(h/2))` for `n0`, 2`n0`, 4`n0` fixed steps on a Kepler orbit
    /// (e = 0.3) over [0, 2.5]: (at the end point, worst interior dense-output point).
    fn observed_orders(m: Method, n0: usize) -> Vec<(f64, f64)> {
        let e = 0.3;
        let errs: Vec<(f64, f64)> = [n0, 2 * n0, 4 * n0]
            .iter()
            .map(|&n| {
                let t_end = 2.5;
                let h = t_end / n as f64;
                let mut dense = 0.0f64;
                let mut obs = |s: &Segment<f64, 4>| {
                    for th in [0.25, 0.5, 0.75] {
                        let t = s.t0() + th * (s.t1() - s.t0());
                        dense = dense.max(max_diff(&s.eval(t), &kepler_exact(e, t)));
                    }
                };
                let out = integrate(
                    &mut Eventless(kepler),
                    0.0,
                    kepler_exact(e, 0.0),
                    t_end,
                    &fixed(m, h),
                    Some(&mut obs),
                )
                .unwrap();
                assert_eq!(out.stats.rejected, 0);
                assert_eq!(out.stats.accepted, n, "{m:?}");
                let end = max_diff(&out.y, &kepler_exact(e, t_end));
                (end, dense)
            })
            .collect();
        errs.windows(2)
            .map(|w| ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2()))
            .collect()
    }

    #[test]
    fn fixed_step_convergence_orders() {
        // DOP853: 8th order at the nodes; the 7th-order interpolant's local error O(h^8) keeps
        // the dense output at the same order. DOPRI5: 5th order, dense output O(h^5) locally.
        for (m, n0, order) in [(Method::Dop853, 10, 8.0), (Method::Dopri5, 40, 5.0)] {
            for (end, dense) in observed_orders(m, n0) {
                assert!((end - order).abs() < 0.6, "{m:?} end-point order {end}");
                assert!(dense > order - 1.1, "{m:?} dense order {dense}");
            }
        }
    }

    #[test]
    fn dop853_uses_fewer_rhs_evaluations_on_a_pendulum() {
        // Amplitude 2 rad (strongly nonlinear), about 10 periods (T ≈ 8.35 s for g/l = 1).
        let t_end = 83.5;
        let count = |m: Method, rtol: f64| {
            let s = Settings {
                rtol,
                atol: rtol * 1e-2,
                ..base(m)
            };
            let mut sys = Pendulum {
                g_over_l: 1.0_f64,
                event: false,
            };
            let out = integrate(&mut sys, 0.0, [2.0, 0.0], t_end, &s, None).unwrap();
            (out.stats, out.y)
        };
        for rtol in [1e-8, 1e-10, 1e-12] {
            let (s5, y5) = count(Method::Dopri5, rtol);
            let (s8, y8) = count(Method::Dop853, rtol);
            println!(
                "pendulum rtol {rtol:e}: DOPRI5 {} rhs ({} acc, {} rej), DOP853 {} rhs ({} acc, {} rej)",
                s5.rhs_evals, s5.accepted, s5.rejected, s8.rhs_evals, s8.accepted, s8.rejected
            );
            // Both solve the same problem.
            assert!((y5[0] - y8[0]).abs() < 2e3 * rtol, "{y5:?} {y8:?}");
            if rtol <= 1e-10 {
                assert!(
                    (s8.rhs_evals as f64) < 0.6 * s5.rhs_evals as f64,
                    "rtol {rtol}: DOP853 {} vs DOPRI5 {}",
                    s8.rhs_evals,
                    s5.rhs_evals
                );
            }
        }
    }

    #[test]
    fn dense_stages_are_evaluated_lazily() {
        let t_end = 20.0;
        let s = base(Method::Dop853);
        let formula = |st: Stats| 2 + 11 * (st.accepted + st.rejected) + st.accepted;
        // No events, no observer: no dense stages.
        let mut sys = Pendulum {
            g_over_l: 1.0_f64,
            event: false,
        };
        let plain = integrate(&mut sys, 0.0, [1.0, 0.0], t_end, &s, None).unwrap();
        assert_eq!(plain.stats.rhs_evals, formula(plain.stats));
        // An event that does not fire before t_end (θ stays positive on [0, 1]): none either.
        let mut sys = Pendulum {
            g_over_l: 1.0_f64,
            event: true,
        };
        let out = integrate(&mut sys, 0.0, [1.0, 0.0], 1.0, &s, None).unwrap();
        assert_eq!(out.stop, Stop::EndTime);
        assert_eq!(out.stats.rhs_evals, formula(out.stats));
        // A firing event: 3 extra evaluations in the step that contains it.
        let out = integrate(&mut sys, 0.0, [1.0, 0.0], t_end, &s, None).unwrap();
        assert!(matches!(out.stop, Stop::Event { index: 0 }));
        assert_eq!(out.stats.rhs_evals, formula(out.stats) + 3);
        // An observer: 3 extra evaluations per step.
        let mut n = 0;
        let mut obs = |_: &Segment<f64, 2>| n += 1;
        let mut sys = Pendulum {
            g_over_l: 1.0_f64,
            event: false,
        };
        let out = integrate(&mut sys, 0.0, [1.0, 0.0], t_end, &s, Some(&mut obs)).unwrap();
        assert_eq!(
            out.stats.rhs_evals,
            formula(out.stats) + 3 * out.stats.accepted
        );
        assert_eq!(
            out.stats,
            Stats {
                rhs_evals: out.stats.rhs_evals,
                ..plain.stats
            }
        );
        assert_eq!(out.y, plain.y);
        assert_eq!(n, out.stats.accepted);
    }

    #[test]
    fn last_step_restarts_without_probe() {
        for m in METHODS {
            // Pendulum with θ = 0 events: integrate event to event, restarting from the event
            // state (the event is disarmed at the restart) with and without h_init.
            let run = |reuse: bool| {
                let mut sys = Pendulum {
                    g_over_l: 1.0_f64,
                    event: true,
                };
                let (mut t, mut y) = (0.0_f64, [1.0_f64, 0.0]);
                let mut s = base(m);
                let (mut rhs, mut times) = (0, Vec::new());
                for _ in 0..6 {
                    let out = integrate(&mut sys, t, y, 100.0, &s, None).unwrap();
                    assert!(matches!(out.stop, Stop::Event { index: 0 }));
                    assert!(out.last_step > 0.0 && out.last_step <= s.h_max);
                    rhs += out.stats.rhs_evals;
                    (t, y) = (out.t, out.y);
                    times.push(t);
                    if reuse {
                        s.h_init = out.next_h_init();
                    }
                }
                (rhs, times)
            };
            let (rhs_probe, t_probe) = run(false);
            let (rhs_reuse, t_reuse) = run(true);
            // Zeros of θ at T/4, 3T/4, …: T = 4 K(sin(θ0/2)), K(k) = π / (2 AGM(1, √(1 − k²))).
            let (mut a, mut b) = (1.0f64, (1.0 - 0.5f64.sin().powi(2)).sqrt());
            for _ in 0..10 {
                (a, b) = (0.5 * (a + b), (a * b).sqrt());
            }
            let period = 4.0 * PI / (2.0 * a);
            for (i, t) in t_reuse.iter().enumerate() {
                let exact = (0.25 + 0.5 * i as f64) * period;
                assert!((t - exact).abs() < 1e-8, "{m:?} {i}: {t} vs {exact}");
            }
            for (a, b) in t_probe.iter().zip(&t_reuse) {
                assert!((a - b).abs() < 1e-9, "{m:?}");
            }
            assert!(rhs_reuse < rhs_probe, "{m:?} {rhs_reuse} {rhs_probe}");
            println!("{m:?}: 6 event-separated segments, {rhs_probe} rhs with probe, {rhs_reuse} with h_init = last_step");
        }
        // h_max bounds last_step; a zero-length span takes no step.
        let s = Settings {
            h_max: 0.05,
            ..Settings::default()
        };
        let mut sys = Decay {
            k: 1.0,
            level: None,
        };
        let out = integrate(&mut sys, 0.0, [1.0], 1.0, &s, None).unwrap();
        assert!(out.last_step > 0.0 && out.last_step <= 0.05);
        let out = integrate(&mut sys, 1.0, [1.0], 1.0, &s, None).unwrap();
        assert_eq!((out.last_step, out.next_h_init()), (0.0, None));
    }

    #[test]
    fn last_step_is_not_spoiled_by_landing_on_t_end() {
        // Stop a hair after a step end: the shortened last step must not shrink the proposal.
        let mut sys = Decay {
            k: 1.0,
            level: None,
        };
        let s = base(Method::Dop853);
        let long = integrate(&mut sys, 0.0, [1.0], 3.0, &s, None).unwrap();
        let h = long.last_step;
        let short = integrate(&mut sys, 0.0, [1.0], 3.0 + 1e-9, &s, None).unwrap();
        assert!(short.last_step > 0.1 * h, "{} vs {h}", short.last_step);
    }

    #[test]
    fn event_at_quarter_period() {
        for m in METHODS {
            let out = integrate(
                &mut osc(Some(Direction::Falling)),
                0.0,
                [1.0, 0.0],
                10.0,
                &tight(m),
                None,
            )
            .unwrap();
            assert_eq!(out.stop, Stop::Event { index: 0 });
            assert!(
                (out.t - FRAC_PI_2).abs() < 1e-12,
                "{m:?} t error {}",
                out.t - FRAC_PI_2
            );
            assert!(out.y[0].abs() < 1e-12);
            assert!((out.y[1] + 1.0).abs() < 1e-12);
            // Post-crossing side of the bracket.
            assert!(out.y[0] <= 1e-15);
        }
    }

    #[test]
    fn event_at_quarter_period_default_settings() {
        for m in METHODS {
            let out = integrate(
                &mut osc(Some(Direction::Falling)),
                0.0,
                [1.0, 0.0],
                10.0,
                &base(m),
                None,
            )
            .unwrap();
            assert!(
                (out.t - FRAC_PI_2).abs() < 1e-10,
                "{m:?} t error {}",
                out.t - FRAC_PI_2
            );
        }
    }

    #[test]
    fn direction_handling() {
        for m in METHODS {
            let run = |dir| {
                integrate(&mut osc(Some(dir)), 0.0, [1.0, 0.0], 10.0, &tight(m), None).unwrap()
            };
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
                &tight(m),
                None,
            )
            .unwrap();
            assert_eq!(out.stop, Stop::EndTime);
            assert_eq!(out.t, 4.0);
        }
    }

    #[test]
    fn earliest_of_several_events_wins() {
        for m in METHODS {
            // Events: x (Rising) and v (Falling).
            let mut sys = Oscillator {
                dir: Some(Direction::Rising),
                velocity_event: true,
            };
            // From (1, 0): x = cos t rises at 3π/2; v = −sin t starts at 0 (disarmed), rises at
            // π and falls only at 2π, so event 0 wins.
            let out = integrate(&mut sys, 0.0, [1.0, 0.0], 10.0, &tight(m), None).unwrap();
            assert_eq!(out.stop, Stop::Event { index: 0 });
            assert!((out.t - 3.0 * FRAC_PI_2).abs() < 1e-12);
            // From (0, 1): x = sin t (disarmed at 0) rises at 2π; v = cos t falls at π/2.
            let out = integrate(&mut sys, 0.0, [0.0, 1.0], 10.0, &tight(m), None).unwrap();
            assert_eq!(out.stop, Stop::Event { index: 1 });
            assert!((out.t - FRAC_PI_2).abs() < 1e-12, "{m:?} {}", out.t);
        }
    }

    #[test]
    fn no_refire_at_start() {
        for m in METHODS {
            // Start exactly on x = 0 moving down: Either would fire at t = 0⁺ without the rule;
            // the event is disarmed until |x| grows, so the next crossing (rising, at t = π)
            // fires.
            let out = integrate(
                &mut osc(Some(Direction::Either)),
                0.0,
                [0.0, -1.0],
                10.0,
                &tight(m),
                None,
            )
            .unwrap();
            assert!((out.t - PI).abs() < 1e-12, "{m:?} {}", out.t);
            // Just above zero (below the arm threshold) and falling: no immediate refire; the
            // next falling crossing is one period later.
            let out = integrate(
                &mut osc(Some(Direction::Falling)),
                0.0,
                [1e-16, -1.0],
                10.0,
                &tight(m),
                None,
            )
            .unwrap();
            assert!((out.t - 2.0 * PI).abs() < 1e-11, "{m:?} {}", out.t);
            // Above the threshold the event is armed from the start and fires at once.
            let out = integrate(
                &mut osc(Some(Direction::Falling)),
                0.0,
                [1e-6, -1.0],
                10.0,
                &tight(m),
                None,
            )
            .unwrap();
            assert!((out.t - 1e-6f64.atan()).abs() < 1e-13, "{m:?} {}", out.t);
        }
    }

    #[test]
    fn observer_sees_segment_clipped_at_event() {
        for m in METHODS {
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
                &tight(m),
                Some(&mut obs),
            )
            .unwrap();
            let seg = last.unwrap();
            assert_eq!(count, out.stats.accepted);
            assert_eq!(seg.t1(), out.t);
            assert!(seg.t0() < out.t);
            assert_eq!(seg.eval(seg.t1()), out.y);
        }
    }

    #[test]
    fn end_time_is_hit_exactly() {
        for m in METHODS {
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
                &base(m),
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
                &base(m),
                None,
            )
            .unwrap();
            assert_eq!((out.t, out.y, out.stop), (t0, [3.0], Stop::EndTime));
            assert_eq!(out.stats.rhs_evals, 0);
        }
    }

    #[test]
    fn until_event_with_infinite_end_time_and_step_limits() {
        for m in METHODS {
            let mut sys = Decay {
                k: 1.0,
                level: Some(0.25),
            };
            let s = Settings {
                h_max: 0.01,
                ..base(m)
            };
            let out = integrate(&mut sys, 0.0, [1.0], f64::INFINITY, &s, None).unwrap();
            assert!((out.t - 4.0f64.ln()).abs() < 1e-10);
            assert!(out.stats.accepted >= 138, "{m:?} {:?}", out.stats);
            assert!(out.last_step <= 0.01);
            let s = Settings {
                max_steps: 5,
                ..base(m)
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
    }

    #[test]
    fn failures_are_reported_not_panicked() {
        let mut blowup = Eventless::<1>(|t, y| {
            if t > 5.0 {
                return Err(format!("out of domain at {t}"));
            }
            Ok([y[0] * y[0]])
        });
        for m in METHODS {
            let s = base(m);
            // y' = y², y(0) = 1 blows up at t = 1.
            let r = integrate(&mut blowup, 0.0, [1.0], 2.0, &s, None);
            assert!(
                matches!(
                    r,
                    Err(OdeError::StepSizeTooSmall { t, .. } | OdeError::NonFinite { t })
                        if (t - 1.0).abs() < 1e-3
                ),
                "{m:?} {r:?}"
            );
            // y' = y², y(0) = 0 stays at 0; the model fails beyond t = 5.
            let r = integrate(&mut blowup, 0.0, [0.0], 10.0, &s, None);
            assert!(
                matches!(r, Err(OdeError::Model(ref m)) if m.contains("out of domain")),
                "{m:?} {r:?}"
            );
            let r = integrate(&mut blowup, 0.0, [f64::NAN], 1.0, &s, None);
            assert!(matches!(r, Err(OdeError::NonFinite { .. })));
            let r = integrate(&mut blowup, 1.0, [0.0], 0.5, &s, None);
            assert!(matches!(r, Err(OdeError::InvalidInput { .. })));
            let bad = Settings {
                rtol: 0.0,
                atol: 0.0,
                ..s
            };
            let r = integrate(&mut blowup, 0.0, [0.0], 0.5, &bad, None);
            assert!(matches!(r, Err(OdeError::Settings(ref e)) if e.field == "atol"));
            assert!(r
                .unwrap_err()
                .to_string()
                .contains("non-zero when rtol is zero"));
            let bad = Settings {
                h_max: f64::NAN,
                ..s
            };
            assert_eq!(bad.validate().unwrap_err().field, "h_max");
            let bad = Settings {
                event_time_tol: 0.0,
                ..s
            };
            assert_eq!(bad.validate().unwrap_err().field, "event_time_tol");
            assert_eq!(Stop::Event { index: 2 }.to_string(), "Event { index: 2 }");
        }
    }

    #[test]
    fn non_finite_values_only_in_part_of_the_domain_are_avoided() {
        // y' = −y is only defined for y ≥ 0 (NaN below) but its solution stays positive: trial
        // steps whose stages leave the domain (a huge initial step) are rejected, not fatal;
        // with an observer too, whose dense stages are checked as well.
        let mut sqrtish = Eventless::<1>(|_t, y| Ok([if y[0] < 0.0 { f64::NAN } else { -y[0] }]));
        for m in METHODS {
            for with_obs in [false, true] {
                let mut obs = |_: &Segment<f64, 1>| {};
                let o: Option<&mut Observer<'_, f64, 1>> =
                    if with_obs { Some(&mut obs) } else { None };
                let s = Settings {
                    h_init: Some(10.0),
                    ..base(m)
                };
                let out = integrate(&mut sqrtish, 0.0, [1.0], 10.0, &s, o).unwrap();
                let exact = (-10.0f64).exp();
                assert!((out.y[0] - exact).abs() < 1e-8 * exact, "{m:?} {:?}", out.y);
                assert!(out.stats.rejected > 0);
            }
        }
    }

    #[test]
    fn sensitivity_to_initial_state() {
        let (k, y0, t_end) = (0.7, 2.0, 3.0);
        for m in METHODS {
            let mut sys = Decay {
                k: Dual64::from(k),
                level: None,
            };
            let out = integrate(
                &mut sys,
                Dual64::from(0.0),
                [Dual64::new(y0, 1.0)],
                t_end,
                &base(m),
                None,
            )
            .unwrap();
            let exact = (-k * t_end).exp();
            assert!((out.y[0].re - y0 * exact).abs() < 1e-9);
            assert!(
                (out.y[0].eps - exact).abs() < 1e-8 * exact,
                "{m:?} {}",
                out.y[0].eps - exact
            );
        }
    }

    #[test]
    fn sensitivity_to_parameter() {
        let (k, y0, t_end) = (0.7, 2.0, 3.0);
        for m in METHODS {
            let mut sys = Decay {
                k: Dual64::new(k, 1.0),
                level: None,
            };
            let out = integrate(
                &mut sys,
                Dual64::from(0.0),
                [Dual64::from(y0)],
                t_end,
                &base(m),
                None,
            )
            .unwrap();
            let exact = -t_end * y0 * (-k * t_end).exp();
            assert!((out.y[0].eps - exact).abs() < 1e-8 * exact.abs(), "{m:?}");
            assert_eq!(out.t.eps, 0.0);
        }
    }

    #[test]
    fn event_time_sensitivity_to_parameter() {
        let (k, y0) = (0.7, 1.0);
        for m in METHODS {
            let mut sys = Decay {
                k: Dual64::new(k, 1.0),
                level: Some(0.5),
            };
            let out = integrate(
                &mut sys,
                Dual64::from(0.0),
                [Dual64::from(y0)],
                f64::INFINITY,
                &base(m),
                None,
            )
            .unwrap();
            assert_eq!(out.stop, Stop::Event { index: 0 });
            // t* = ln(2)/k, dt*/dk = −ln(2)/k² (= ln(0.5)/k²).
            assert!((out.t.re - LN_2 / k).abs() < 1e-10);
            let exact = -LN_2 / (k * k);
            assert!(
                (out.t.eps - exact).abs() < 1e-8 * exact.abs(),
                "{m:?} {}",
                out.t.eps - exact
            );
            // y(t*) = 0.5 whatever k is.
            assert!((out.y[0].re - 0.5).abs() < 1e-12);
            assert!(out.y[0].eps.abs() < 1e-8, "{m:?} {}", out.y[0].eps);
        }
    }

    #[test]
    fn two_direction_sensitivities() {
        let (k, y0, level) = (1.3, 2.0, 0.5);
        let dk = DualSVec64::<2>::from_re(k).derivative(1);
        let dy0 = DualSVec64::<2>::from_re(y0).derivative(0);
        let grad = |x: DualSVec64<2>| x.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
        for m in METHODS {
            // Fixed end time.
            let t_end = 1.5;
            let out = integrate(
                &mut Decay { k: dk, level: None },
                DualSVec64::<2>::from(0.0),
                [dy0],
                t_end,
                &base(m),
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
                &base(m),
                None,
            )
            .unwrap();
            let l = (y0 / level).ln();
            let g = grad(out.t);
            assert!((out.t.re - l / k).abs() < 1e-10);
            assert!((g[0] - 1.0 / (k * y0)).abs() < 1e-8 / (k * y0), "{m:?} {g}");
            assert!((g[1] + l / (k * k)).abs() < 1e-8 * l / (k * k), "{m:?} {g}");
            let gy = grad(out.y[0]);
            assert!(gy.amax() < 1e-8, "{m:?} {gy}");
        }
    }

    #[test]
    fn oscillator_event_state_sensitivities() {
        // Seeds: x0 (0) and v0 (1). At the root of x: dt*/dx0 = 0, dt*/dv0 = 1/x0;
        // v* = −x0 sin t* + v0 cos t*: dv*/dx0 = −1, dv*/dv0 = 0; x* ≡ 0.
        let x0 = DualSVec64::<2>::from_re(1.0).derivative(0);
        let v0 = DualSVec64::<2>::from_re(0.0).derivative(1);
        let grad = |x: DualSVec64<2>| x.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
        for m in METHODS {
            let out = integrate(
                &mut osc(Some(Direction::Falling)),
                DualSVec64::<2>::from(0.0),
                [x0, v0],
                10.0,
                &tight(m),
                None,
            )
            .unwrap();
            let (gt, gx, gv) = (grad(out.t), grad(out.y[0]), grad(out.y[1]));
            assert!(
                (gt[0]).abs() < 1e-9 && (gt[1] - 1.0).abs() < 1e-9,
                "{m:?} {gt}"
            );
            assert!(gx.amax() < 1e-9, "{m:?} {gx}");
            assert!(
                (gv[0] + 1.0).abs() < 1e-9 && gv[1].abs() < 1e-9,
                "{m:?} {gv}"
            );
        }
    }

    #[test]
    fn pendulum_event_sensitivities_agree_between_methods() {
        // Nonlinear, no closed form: seeds θ0 (0), ω0 (1), g/l (2). Event θ = 0 (first zero,
        // a quarter period). Both methods must give the same time, state and derivatives, and
        // the derivatives must match central differences of the real integration.
        type D3 = DualSVec64<3>;
        let grad = |x: D3| x.eps.unwrap_generic(nalgebra::Const::<3>, nalgebra::U1);
        let run = |m: Method| {
            let mut sys = Pendulum {
                g_over_l: D3::from_re(1.3).derivative(2),
                event: true,
            };
            let y0 = [
                D3::from_re(1.2).derivative(0),
                D3::from_re(0.3).derivative(1),
            ];
            integrate(&mut sys, D3::from(0.0), y0, 50.0, &tight(m), None).unwrap()
        };
        let real = |p: [f64; 3]| {
            let mut sys = Pendulum {
                g_over_l: p[2],
                event: true,
            };
            let out = integrate(
                &mut sys,
                0.0,
                [p[0], p[1]],
                50.0,
                &tight(Method::Dop853),
                None,
            )
            .unwrap();
            [out.t, out.y[0], out.y[1]]
        };
        let (a, b) = (run(Method::Dopri5), run(Method::Dop853));
        assert_eq!(
            (a.stop, b.stop),
            (Stop::Event { index: 0 }, Stop::Event { index: 0 })
        );
        let p0 = [1.2, 0.3, 1.3];
        let d = 1e-5;
        for (q, (qa, qb)) in [(a.t, b.t), (a.y[0], b.y[0]), (a.y[1], b.y[1])]
            .into_iter()
            .enumerate()
        {
            assert!((qa.re - qb.re).abs() < 1e-11, "{q}: {} {}", qa.re, qb.re);
            let (ga, gb) = (grad(qa), grad(qb));
            for j in 0..3 {
                let (mut pp, mut pm) = (p0, p0);
                pp[j] += d;
                pm[j] -= d;
                let fd = (real(pp)[q] - real(pm)[q]) / (2.0 * d);
                assert!(
                    (ga[j] - gb[j]).abs() < 1e-9,
                    "q{q} p{j}: {} {}",
                    ga[j],
                    gb[j]
                );
                assert!((gb[j] - fd).abs() < 1e-6, "q{q} p{j}: {} vs fd {fd}", gb[j]);
            }
        }
        // θ* ≡ 0, so its derivatives vanish.
        assert!(grad(b.y[0]).amax() < 1e-10);
    }

    #[test]
    fn start_time_sensitivity() {
        // Autonomous decay started at a dual t0: the event time shifts one-to-one, the event
        // state does not move; at the end time the final time carries t0's dual part.
        let (k, t0) = (0.9, 0.3);
        for m in METHODS {
            let mut sys = Decay {
                k: Dual64::from(k),
                level: Some(0.5),
            };
            let out = integrate(
                &mut sys,
                Dual64::new(t0, 1.0),
                [Dual64::from(1.0)],
                f64::INFINITY,
                &base(m),
                None,
            )
            .unwrap();
            assert!((out.t.eps - 1.0).abs() < 1e-9, "{m:?} {}", out.t.eps);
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
                &base(m),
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
                "{m:?} {}",
                y_fixed[0].eps - k * y
            );
        }
    }

    #[test]
    fn second_order_event_sensitivity_with_hyperdual() {
        // t* = L/k with L = ln(y0/level): d²t*/dk² = 2L/k³.
        let (k, y0, level) = (0.8, 1.0, 0.5);
        for m in METHODS {
            let mut sys = Decay {
                k: HyperDual64::new(k, 1.0, 1.0, 0.0),
                level: Some(level),
            };
            let out = integrate(
                &mut sys,
                HyperDual64::from(0.0),
                [HyperDual64::from(y0)],
                f64::INFINITY,
                &base(m),
                None,
            )
            .unwrap();
            let l = (y0 / level).ln();
            assert!((out.t.eps1 + l / (k * k)).abs() < 1e-8);
            let d2 = 2.0 * l / (k * k * k);
            assert!(
                (out.t.eps1eps2 - d2).abs() < 1e-6 * d2,
                "{m:?} {}",
                out.t.eps1eps2 - d2
            );
            assert!(
                out.y[0].eps1eps2.abs() < 1e-6,
                "{m:?} {}",
                out.y[0].eps1eps2
            );
        }
    }
}
