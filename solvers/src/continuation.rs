//! Pseudo-arclength continuation of fixed points `u = f(u, λ)` of a parametrised map, with
//! step control and detection of the codimension-one bifurcations of maps.
//!
//! The branch is the zero set of `G(u, λ) = f(u, λ) − u` in `ℝⁿ⁺¹`. From a point `y₀` with unit
//! tangent `t₀`, the predictor is `y₀ + h t₀`; the corrector is Newton's method on
//! `G(y) = 0`, `t₀·(y − y₀) = h` with Jacobian `[∂f/∂u − I, ∂f/∂λ; t₀ᵀ]`. The new tangent solves
//! `[∂G/∂y; t₀ᵀ] t = (0, 1)` and keeps the orientation of `t₀`. A step whose corrector needs
//! more than `max_corrector` iterations or fails is halved; easy steps grow the step by 1.3 up
//! to `max_step`.
//!
//! Along the branch the multipliers `μ` (eigenvalues of `∂f/∂u`) are watched between
//! consecutive points:
//! * **fold**: the λ-component of the tangent changes sign (the branch turns back) *and* the
//!   located point has a real multiplier at +1 (to [`Settings::fold_multiplier_tolerance`]).
//!   A branch of a piecewise-smooth map can also turn back at a kink, with no multiplier at
//!   +1: that is reported as a [`BifurcationKind::TurningPoint`] of unknown type;
//! * **flip** (period doubling): `det(∂f/∂u + I)` changes sign with no real multiplier near +1
//!   (a real multiplier passes through −1); [`period_two_start`] switches onto the period-two
//!   branch, to be continued as fixed points of `f∘f` ([`Composed`]);
//! * **Neimark–Sacker**: the number of complex multipliers outside the unit circle changes (a
//!   complex pair crosses it).
//!
//! Each event is placed by regula falsi (Illinois) on its test function, on points corrected
//! back onto the branch between the two points that bracket it. If a corrector fails on the
//! way, the event is placed by linear interpolation between the bracketing points instead,
//! and [`Bifurcation::location`] says so ([`Location::Interpolated`]); such a turning point is
//! never called a fold, since its multipliers were not checked on the branch. The map knows nothing of legs: it is a closure returning `f`, `∂f/∂u` and
//! `∂f/∂λ` (e.g. a Poincaré map differentiated by dual numbers).

use crate::error::{positive, SettingsError, POSITIVE};
use crate::newton::floquet_multipliers;
use crate::observe::{Iteration, Observer, Quiet};
use nalgebra::{DMatrix, DVector};
use std::fmt::Display;

/// `f(u, λ)` with its derivatives.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// `f(u, λ)`.
    pub value: DVector<f64>,
    /// `∂f/∂u` (`n × n`).
    pub jac_u: DMatrix<f64>,
    /// `∂f/∂λ` (`n`).
    pub jac_lambda: DVector<f64>,
}

/// A parametrised map; an `Err` rejects the point (the step is then shortened; its text is
/// the reason a branch reports).
pub trait ParametrisedMap {
    /// Why the map cannot be evaluated at a point.
    type Error: Display;
    /// Evaluates the map and its derivatives at `(u, λ)`.
    fn evaluate(&self, u: &DVector<f64>, lambda: f64) -> Result<Evaluation, Self::Error>;
}

impl<E: Display, F: Fn(&DVector<f64>, f64) -> Result<Evaluation, E>> ParametrisedMap for F {
    type Error = E;
    fn evaluate(&self, u: &DVector<f64>, lambda: f64) -> Result<Evaluation, E> {
        self(u, lambda)
    }
}

/// `f∘f`, whose fixed points are the period-two points of `f` (chain rule for the
/// derivatives).
pub struct Composed<'a, M: ParametrisedMap + ?Sized>(pub &'a M);

impl<M: ParametrisedMap + ?Sized> ParametrisedMap for Composed<'_, M> {
    type Error = M::Error;
    fn evaluate(&self, u: &DVector<f64>, lambda: f64) -> Result<Evaluation, M::Error> {
        let first = self.0.evaluate(u, lambda)?;
        let second = self.0.evaluate(&first.value, lambda)?;
        Ok(Evaluation {
            jac_lambda: &second.jac_u * &first.jac_lambda + &second.jac_lambda,
            jac_u: &second.jac_u * &first.jac_u,
            value: second.value,
        })
    }
}

/// Settings of [`continue_branch`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// First arclength step.
    pub initial_step: f64,
    /// Smallest step before the continuation stops.
    pub min_step: f64,
    /// Largest step.
    pub max_step: f64,
    /// Maximum number of accepted points after the first.
    pub max_points: usize,
    /// Corrector tolerance: max-norm of `G` and of the Newton update.
    pub tolerance: f64,
    /// Corrector iterations before a step counts as failed.
    pub max_corrector: usize,
    /// Stop when λ leaves `[lambda_min, lambda_max]`.
    pub lambda_min: f64,
    /// See `lambda_min`.
    pub lambda_max: f64,
    /// Stop at the first fold (when only the branch up to its turning point matters).
    pub stop_at_fold: bool,
    /// A turning point is a fold if a real multiplier at the located point is within this
    /// distance of +1.
    pub fold_multiplier_tolerance: f64,
}

impl Default for Settings {
    /// Step 0.01 in `[1e-6, 0.1]`, 200 points, tolerance 1e-10, 8 corrector iterations, λ
    /// unbounded, through folds; a fold needs a real multiplier within 1e-3 of +1.
    fn default() -> Self {
        Self {
            initial_step: 0.01,
            min_step: 1e-6,
            max_step: 0.1,
            max_points: 200,
            tolerance: 1e-10,
            max_corrector: 8,
            lambda_min: f64::NEG_INFINITY,
            lambda_max: f64::INFINITY,
            stop_at_fold: false,
            fold_multiplier_tolerance: 1e-3,
        }
    }
}

impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check(
            "initial_step",
            self.initial_step,
            positive(self.initial_step),
            POSITIVE,
        )?;
        check("min_step", self.min_step, positive(self.min_step), POSITIVE)?;
        let m = self.max_step;
        check(
            "max_step",
            m,
            m >= self.min_step && m.is_finite(),
            "finite and ≥ min_step",
        )?;
        check(
            "tolerance",
            self.tolerance,
            positive(self.tolerance),
            POSITIVE,
        )?;
        let k = self.max_corrector;
        check("max_corrector", k as f64, k > 0, "at least 1")?;
        let l = self.lambda_max;
        check("lambda_max", l, l >= self.lambda_min, "≥ lambda_min")?;
        let f = self.fold_multiplier_tolerance;
        check("fold_multiplier_tolerance", f, positive(f), POSITIVE)
    }
}

/// Why a corrector (a Newton solve back onto the branch) failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CorrectorError {
    /// The map failed (its message).
    #[error("{0}")]
    Map(String),
    /// The bordered Jacobian was singular.
    #[error("singular corrector matrix")]
    Singular,
    /// An update was not finite.
    #[error("the corrector diverged")]
    Diverged,
    /// `max_corrector` iterations did not converge.
    #[error("the corrector did not converge in {0} iterations")]
    NotConverged(usize),
    /// The branch has no tangent at the corrected start point.
    #[error("no tangent at the start")]
    NoTangent,
    /// The singular-value decomposition at a flip point failed.
    #[error("no SVD")]
    NoSvd,
}

/// The map's error as a [`CorrectorError`].
fn map_error(e: impl Display) -> CorrectorError {
    CorrectorError::Map(e.to_string())
}

/// A point on the branch.
#[derive(Clone, Debug)]
pub struct BranchPoint {
    /// `u`.
    pub u: DVector<f64>,
    /// `λ`.
    pub lambda: f64,
    /// Unit tangent `(du, dλ)` in the direction of travel.
    pub tangent: DVector<f64>,
    /// Multipliers `(re, im)` of `∂f/∂u`, by decreasing modulus.
    pub multipliers: Vec<(f64, f64)>,
    /// Arclength from the first point.
    pub arclength: f64,
}

/// Kind of a detected bifurcation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BifurcationKind {
    /// The branch turns back in λ and a real multiplier is at +1 there.
    Fold,
    /// The branch turns back in λ without a real multiplier at +1 at the located point (a
    /// kink of a piecewise-smooth map, or a point that could not be checked): type unknown.
    TurningPoint,
    /// A real multiplier through −1 (period doubling).
    Flip,
    /// A complex pair through the unit circle.
    NeimarkSacker,
}

/// A bifurcation between points `after − 1` and `after` of the branch.
#[derive(Clone, Debug)]
pub struct Bifurcation {
    /// What happens.
    pub kind: BifurcationKind,
    /// Index of the first point past it.
    pub after: usize,
    /// λ of the located point.
    pub lambda: f64,
    /// `u` of the located point.
    pub u: DVector<f64>,
    /// How it was located.
    pub location: Location,
}

/// How a bifurcation point was located.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// By regula falsi on points corrected onto the branch: the test function vanishes there
    /// to the corrector's accuracy.
    Refined,
    /// By linear interpolation of the test function between the bracketing points, because a
    /// corrector failed during refinement: accurate only to the bracket's width.
    Interpolated,
}

impl Location {
    /// `""` for a refined point, otherwise a parenthesised warning for reports.
    pub fn caveat(self) -> &'static str {
        match self {
            Location::Refined => "",
            Location::Interpolated => {
                " (located by linear interpolation: refinement on the branch failed)"
            }
        }
    }
}

/// Distance from +1 of the real multiplier nearest to it (`∞` if none is real).
fn real_multiplier_distance_from_one(multipliers: &[(f64, f64)]) -> f64 {
    multipliers
        .iter()
        .filter(|(_, im)| im.abs() < 1e-9)
        .map(|(re, _)| (re - 1.0).abs())
        .fold(f64::INFINITY, f64::min)
}

/// Why the continuation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// `max_points` reached.
    MaxPoints,
    /// λ left its range.
    LambdaRange,
    /// The first turning point (a fold or not) was passed and [`Settings::stop_at_fold`] is
    /// set.
    Fold,
    /// The step fell below `min_step` (last failure's message).
    StepTooSmall(String),
    /// The first point is not on a branch (the corrector failed there).
    Start(String),
}

status_vocabulary!(
    Status,
    Status::MaxPoints | Status::LambdaRange | Status::Fold
);

/// A continued branch.
#[derive(Clone, Debug)]
pub struct Branch {
    /// Accepted points in order.
    pub points: Vec<BranchPoint>,
    /// Bifurcations detected, in order.
    pub bifurcations: Vec<Bifurcation>,
    /// Why it ended ([`Status::is_converged`]: as the settings asked, not for a failure).
    pub status: Status,
    /// Predictor–corrector steps tried (accepted or rejected) after the first point.
    pub iterations: usize,
}

/// `[∂f/∂u − I, ∂f/∂λ]` of an evaluation (`n × (n+1)`).
fn residual_jacobian(e: &Evaluation) -> DMatrix<f64> {
    let n = e.value.len();
    let mut j = DMatrix::zeros(n, n + 1);
    j.view_mut((0, 0), (n, n))
        .copy_from(&(&e.jac_u - DMatrix::identity(n, n)));
    j.set_column(n, &e.jac_lambda);
    j
}

/// The unit tangent of the branch at `e` with the orientation of `along`.
fn tangent(e: &Evaluation, along: &DVector<f64>) -> Option<DVector<f64>> {
    let n = e.value.len();
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n + 1))
        .copy_from(&residual_jacobian(e));
    a.set_row(n, &along.transpose());
    let mut rhs = DVector::zeros(n + 1);
    rhs[n] = 1.0;
    let t = a.lu().solve(&rhs)?;
    let t = t.normalize();
    Some(if t.dot(along) < 0.0 { -t } else { t })
}

/// Newton's method on `G(y) = 0`, `direction·(y − anchor) = offset` from `guess`.
fn correct<M: ParametrisedMap + ?Sized>(
    map: &M,
    guess: DVector<f64>,
    anchor: &DVector<f64>,
    direction: &DVector<f64>,
    offset: f64,
    settings: &Settings,
) -> Result<(DVector<f64>, Evaluation, usize), CorrectorError> {
    let n = guess.len() - 1;
    let mut y = guess;
    for iteration in 1..=settings.max_corrector {
        let u = y.rows(0, n).into_owned();
        let e = map.evaluate(&u, y[n]).map_err(map_error)?;
        let mut r = DVector::zeros(n + 1);
        r.rows_mut(0, n).copy_from(&(&e.value - &u));
        r[n] = direction.dot(&(&y - anchor)) - offset;
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n + 1))
            .copy_from(&residual_jacobian(&e));
        a.set_row(n, &direction.transpose());
        let step = a.lu().solve(&(-&r)).ok_or(CorrectorError::Singular)?;
        y += &step;
        if !y.iter().all(|v| v.is_finite()) {
            return Err(CorrectorError::Diverged);
        }
        if step.amax() <= settings.tolerance && r.amax() <= settings.tolerance.sqrt() {
            let u = y.rows(0, n).into_owned();
            let e = map.evaluate(&u, y[n]).map_err(map_error)?;
            if (&e.value - &u).amax() <= settings.tolerance.max(1e-12) * 10.0 {
                return Ok((y, e, iteration));
            }
        }
    }
    Err(CorrectorError::NotConverged(settings.max_corrector))
}

/// The test function of `kind` at a corrected point.
fn test_value(e: &Evaluation, t: &DVector<f64>, kind: BifurcationKind) -> f64 {
    let n = e.value.len();
    match kind {
        BifurcationKind::Fold | BifurcationKind::TurningPoint => t[n],
        BifurcationKind::Flip => (&e.jac_u + DMatrix::identity(n, n)).determinant(),
        BifurcationKind::NeimarkSacker => {
            floquet_multipliers(&e.jac_u)
                .iter()
                .filter(|(_, im)| im.abs() > 1e-9)
                .map(|(re, im)| re.hypot(*im))
                .fold(0.0, f64::max)
                - 1.0
        }
    }
}

/// A located point `(u, λ)` with the multipliers `(re, im)` of `∂f/∂u` there.
type LocatedPoint = (DVector<f64>, f64, Vec<(f64, f64)>);

/// Places the zero of `kind`'s test function between arclength 0 and `h` from `y0` (tangent
/// `t0`, values `g0`, `g1` at the ends) by the Illinois variant of regula falsi on corrected
/// points: `(u, λ, ∂f/∂u multipliers)` there; `None` if a corrector fails on the way.
#[allow(clippy::too_many_arguments)]
fn refine<M: ParametrisedMap + ?Sized>(
    map: &M,
    y0: &DVector<f64>,
    t0: &DVector<f64>,
    h: f64,
    kind: BifurcationKind,
    g0: f64,
    g1: f64,
    settings: &Settings,
) -> Option<LocatedPoint> {
    let n = y0.len() - 1;
    let (mut a, mut b, mut ga, mut gb) = (0.0, h, g0, g1);
    let mut best = None;
    let mut side = 0;
    for _ in 0..60 {
        let s = if ga != gb {
            (a * gb - b * ga) / (gb - ga)
        } else {
            0.5 * (a + b)
        };
        let (y, e, _) = correct(map, y0 + t0 * s, y0, t0, s, settings).ok()?;
        let t = tangent(&e, t0)?;
        let g = test_value(&e, &t, kind);
        best = Some((y.rows(0, n).into_owned(), y[n], e));
        if g == 0.0 || (b - a).abs() < 1e-12 * h.max(1.0) {
            break;
        }
        if g * ga < 0.0 {
            (b, gb) = (s, g);
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            (a, ga) = (s, g);
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
        if g.abs() < 1e-13 {
            break;
        }
    }
    best.map(|(u, lambda, e)| (u, lambda, floquet_multipliers(&e.jac_u)))
}

/// Test functions of a point: the fold and flip test values and the number of complex
/// multipliers outside the unit circle.
fn tests(e: &Evaluation, t: &DVector<f64>, multipliers: &[(f64, f64)]) -> (f64, f64, usize) {
    let outside = multipliers
        .iter()
        .filter(|(re, im)| im.abs() > 1e-9 && re.hypot(*im) > 1.0)
        .count();
    (
        test_value(e, t, BifurcationKind::Fold),
        test_value(e, t, BifurcationKind::Flip),
        outside,
    )
}

/// A step of a branch between two accepted points, on which the test functions change sign
/// where a bifurcation lies.
struct Segment<'a> {
    /// The earlier point `(u, λ)`, its evaluation and tangent, and its branch point.
    y: &'a DVector<f64>,
    e: &'a Evaluation,
    t: &'a DVector<f64>,
    prev: &'a BranchPoint,
    /// The later point's evaluation and tangent, and its branch point.
    e1: &'a Evaluation,
    t1: &'a DVector<f64>,
    next: &'a BranchPoint,
    /// Arclength from the earlier point to the later.
    h: f64,
}

impl Segment<'_> {
    /// The bifurcations on the segment (fold, flip, Neimark–Sacker, in that order), each
    /// placed after the first `after` points of the branch; and whether a fold is among them.
    fn bifurcations<M: ParametrisedMap + ?Sized>(
        &self,
        map: &M,
        settings: &Settings,
        after: usize,
    ) -> (Vec<Bifurcation>, bool) {
        let (prev, p) = (self.prev, self.next);
        let (a0, f0, c0) = tests(self.e, self.t, &prev.multipliers);
        let (a1, f1, c1) = tests(self.e1, self.t1, &p.multipliers);
        let near_plus_one = |m: &[(f64, f64)]| {
            m.iter()
                .any(|(re, im)| im.abs() < 1e-9 && (re - 1.0).abs() < 0.5)
        };
        let place = |kind, g0, g1| self.place(map, settings, after, kind, (g0, g1));
        let mut found = Vec::new();
        let fold = a0 * a1 < 0.0;
        if fold {
            found.push(place(BifurcationKind::Fold, a0, a1));
        }
        if f0 * f1 < 0.0 && !(near_plus_one(&prev.multipliers) && near_plus_one(&p.multipliers)) {
            found.push(place(BifurcationKind::Flip, f0, f1));
        }
        if c0 != c1 {
            let g = |m: &[(f64, f64)]| {
                m.iter()
                    .filter(|(_, im)| im.abs() > 1e-9)
                    .map(|(re, im)| re.hypot(*im))
                    .fold(0.0, f64::max)
                    - 1.0
            };
            found.push(place(
                BifurcationKind::NeimarkSacker,
                g(&prev.multipliers),
                g(&p.multipliers),
            ));
        }
        (found, fold)
    }

    /// The bifurcation of `kind` whose test function goes from `g0` to `g1` on the segment:
    /// refined by the secant method on the corrector, else interpolated.
    fn place<M: ParametrisedMap + ?Sized>(
        &self,
        map: &M,
        settings: &Settings,
        after: usize,
        kind: BifurcationKind,
        (g0, g1): (f64, f64),
    ) -> Bifurcation {
        let (prev, p) = (self.prev, self.next);
        let refined = refine(map, self.y, self.t, self.h, kind, g0, g1, settings);
        let location = if refined.is_some() {
            Location::Refined
        } else {
            Location::Interpolated
        };
        let (u, lambda, multipliers) = refined.unwrap_or_else(|| {
            let s = if g0 != g1 { g0 / (g0 - g1) } else { 0.5 };
            (
                &prev.u + (&p.u - &prev.u) * s,
                prev.lambda + s * (p.lambda - prev.lambda),
                Vec::new(),
            )
        });
        // A turning point is a fold only where a multiplier is checked at +1.
        let kind = match kind {
            BifurcationKind::Fold
                if real_multiplier_distance_from_one(&multipliers)
                    > settings.fold_multiplier_tolerance =>
            {
                BifurcationKind::TurningPoint
            }
            other => other,
        };
        Bifurcation {
            kind,
            after,
            lambda,
            u,
            location,
        }
    }
}

/// Continues the branch through `(u0, λ0)` (corrected first) starting in the direction of
/// increasing λ if `forward`, else decreasing. The settings are not checked here: see
/// [`Settings::validate`].
pub fn continue_branch<M: ParametrisedMap + ?Sized>(
    map: &M,
    u0: &DVector<f64>,
    lambda0: f64,
    forward: bool,
    settings: &Settings,
) -> Branch {
    continue_branch_observed(map, u0, lambda0, forward, settings, &mut Quiet)
}

/// The start `(u0, λ0)` corrected at fixed `λ`, its evaluation and the unit tangent oriented
/// towards increasing `λ` if `forward`, else decreasing.
fn corrected_start<M: ParametrisedMap + ?Sized>(
    map: &M,
    u0: &DVector<f64>,
    lambda0: f64,
    forward: bool,
    settings: &Settings,
) -> Result<(DVector<f64>, Evaluation, DVector<f64>), CorrectorError> {
    let n = u0.len();
    let mut y0 = DVector::zeros(n + 1);
    y0.rows_mut(0, n).copy_from(u0);
    y0[n] = lambda0;
    let mut lam_dir = DVector::zeros(n + 1);
    lam_dir[n] = if forward { 1.0 } else { -1.0 };
    correct(map, y0.clone(), &y0, &lam_dir, 0.0, settings).and_then(|(y, e, _)| {
        tangent(&e, &lam_dir)
            .map(|t| (y, e, t))
            .ok_or(CorrectorError::NoTangent)
    })
}

/// [`continue_branch`], telling `observer` of every accepted point (iteration 0 the corrected
/// start; `x` is `(u, λ)`, `residual` the corrected `‖f(u, λ) − u‖∞`).
pub fn continue_branch_observed<M: ParametrisedMap + ?Sized>(
    map: &M,
    u0: &DVector<f64>,
    lambda0: f64,
    forward: bool,
    settings: &Settings,
    observer: &mut dyn Observer,
) -> Branch {
    let n = u0.len();
    let (mut y, mut e, mut t) = match corrected_start(map, u0, lambda0, forward, settings) {
        Ok(s) => s,
        Err(m) => {
            return Branch {
                points: Vec::new(),
                bifurcations: Vec::new(),
                status: Status::Start(m.to_string()),
                iterations: 0,
            }
        }
    };
    let mut observe = |y: &DVector<f64>, e: &Evaluation, iteration: usize| {
        observer.observe(&Iteration {
            iteration,
            x: y.as_slice(),
            objective: f64::NAN,
            residual: (&e.value - y.rows(0, n)).amax(),
        })
    };
    observe(&y, &e, 0);
    let point = |y: &DVector<f64>, e: &Evaluation, t: &DVector<f64>, s: f64| BranchPoint {
        u: y.rows(0, n).into_owned(),
        lambda: y[n],
        tangent: t.clone(),
        multipliers: floquet_multipliers(&e.jac_u),
        arclength: s,
    };
    let mut points = vec![point(&y, &e, &t, 0.0)];
    let mut bifurcations = Vec::new();
    let mut h = settings.initial_step;
    let mut arclength = 0.0;
    let mut iterations = 0;
    let status = loop {
        if points.len() > settings.max_points {
            break Status::MaxPoints;
        }
        iterations += 1;
        let predicted = &y + &t * h;
        match correct(map, predicted, &y, &t, h, settings) {
            Ok((y1, e1, iterations)) => {
                let Some(t1) = tangent(&e1, &t) else {
                    h *= 0.5;
                    if h < settings.min_step {
                        break Status::StepTooSmall("no tangent".into());
                    }
                    continue;
                };
                arclength += h;
                let p = point(&y1, &e1, &t1, arclength);
                let segment = Segment {
                    y: &y,
                    e: &e,
                    t: &t,
                    prev: points.last().expect("a point"),
                    e1: &e1,
                    t1: &t1,
                    next: &p,
                    h,
                };
                let (found, fold) = segment.bifurcations(map, settings, points.len());
                bifurcations.extend(found);
                let out = !(settings.lambda_min..=settings.lambda_max).contains(&p.lambda);
                points.push(p);
                (y, e, t) = (y1, e1, t1);
                observe(&y, &e, points.len() - 1);
                if out {
                    break Status::LambdaRange;
                }
                if fold && settings.stop_at_fold {
                    break Status::Fold;
                }
                if iterations <= 3 {
                    h = (h * 1.3).min(settings.max_step);
                }
            }
            Err(message) => {
                h *= 0.5;
                if h < settings.min_step {
                    break Status::StepTooSmall(message.to_string());
                }
            }
        }
    };
    Branch {
        points,
        bifurcations,
        status,
        iterations,
    }
}

/// A point on the period-two branch born at the flip `flip` of `map`: the fixed point of
/// `f∘f` at distance `offset` from the flip point along the eigenvector of the multiplier −1,
/// found by the corrector on `f∘f` with that eigenvector as the arclength direction. Returns
/// `(u, λ)` for [`continue_branch`] on [`Composed`]`(map)`.
pub fn period_two_start<M: ParametrisedMap + ?Sized>(
    map: &M,
    flip: &Bifurcation,
    offset: f64,
    settings: &Settings,
) -> Result<(DVector<f64>, f64), CorrectorError> {
    let n = flip.u.len();
    let e = map.evaluate(&flip.u, flip.lambda).map_err(map_error)?;
    let a = &e.jac_u + DMatrix::identity(n, n);
    // Null vector of ∂f/∂u + I: the right singular vector of the smallest singular value.
    let svd = a.svd(false, true);
    let v_t = svd.v_t.ok_or(CorrectorError::NoSvd)?;
    let (k, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, &s)| if s < b.1 { (i, s) } else { b },
        );
    let v = v_t.row(k).transpose().normalize();
    let mut anchor = DVector::zeros(n + 1);
    anchor.rows_mut(0, n).copy_from(&flip.u);
    anchor[n] = flip.lambda;
    let mut direction = DVector::zeros(n + 1);
    direction.rows_mut(0, n).copy_from(&v);
    let mut guess = anchor.clone();
    guess.rows_mut(0, n).axpy(offset, &v, 1.0);
    let (y, _, _) = correct(&Composed(map), guess, &anchor, &direction, offset, settings)?;
    Ok((y.rows(0, n).into_owned(), y[n]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(f: f64, fu: f64, fl: f64) -> Result<Evaluation, &'static str> {
        Ok(Evaluation {
            value: DVector::from_element(1, f),
            jac_u: DMatrix::from_element(1, 1, fu),
            jac_lambda: DVector::from_element(1, fl),
        })
    }

    /// Fold normal form `x ↦ x + λ − x²`: fixed points `x = ±√λ` meet at the fold `λ = 0`.
    #[test]
    fn fold_normal_form_turns_back_at_zero() {
        let map = |u: &DVector<f64>, l: f64| scalar(u[0] + l - u[0] * u[0], 1.0 - 2.0 * u[0], 1.0);
        let settings = Settings {
            max_points: 60,
            ..Settings::default()
        };
        let b = continue_branch(&map, &DVector::from_element(1, 0.5), 0.25, false, &settings);
        let folds: Vec<_> = b
            .bifurcations
            .iter()
            .filter(|f| f.kind == BifurcationKind::Fold)
            .collect();
        assert_eq!(folds.len(), 1, "{:?}", b.bifurcations);
        assert_eq!(folds[0].location, Location::Refined);
        assert!(
            folds[0].lambda.abs() < 1e-8,
            "fold at λ = {}",
            folds[0].lambda
        );
        // Past the fold the branch is the other root, x = −√λ.
        let last = b.points.last().unwrap();
        assert!(last.u[0] < 0.0 && (last.u[0] + last.lambda.sqrt()).abs() < 1e-8);
        assert!(b
            .bifurcations
            .iter()
            .all(|f| f.kind == BifurcationKind::Fold));
        // Asked to stop there, the branch ends at the first point past the fold.
        let stopped = Settings {
            stop_at_fold: true,
            ..settings
        };
        let b = continue_branch(&map, &DVector::from_element(1, 0.5), 0.25, false, &stopped);
        assert_eq!(b.status, Status::Fold);
        assert_eq!(b.bifurcations.len(), 1);
        assert_eq!(b.bifurcations[0].after, b.points.len() - 1);
    }

    /// A kinked branch `x ↦ x + 0.2 (λ + 1.35|x| − 1.15x)`: the fixed points
    /// `λ = 1.15x − 1.35|x|` (slope 2.5, then −0.2) turn back at `x = 0`, where the multiplier
    /// jumps from 0.5 to 1.04 and is never +1: a turning point, not a fold.
    #[test]
    fn a_kink_turning_back_is_not_called_a_fold() {
        let map = |u: &DVector<f64>, l: f64| {
            let x = u[0];
            let g = l + 1.35 * x.abs() - 1.15 * x;
            scalar(x + 0.2 * g, 1.0 + 0.2 * (1.35 * x.signum() - 1.15), 0.2)
        };
        let settings = Settings {
            max_points: 60,
            stop_at_fold: true,
            ..Settings::default()
        };
        let b = continue_branch(
            &map,
            &DVector::from_element(1, -0.3),
            -0.75,
            true,
            &settings,
        );
        assert_eq!(b.status, Status::Fold);
        assert_eq!(b.bifurcations.len(), 1, "{:?}", b.bifurcations);
        let tp = &b.bifurcations[0];
        assert_eq!(tp.kind, BifurcationKind::TurningPoint);
        assert!(tp.lambda.abs() < 1e-6, "turning point at λ = {}", tp.lambda);
    }

    /// Logistic map `x ↦ r x (1 − x)`: the fixed point `1 − 1/r` flips at `r = 3`; the
    /// period-two branch starts there and carries `x = ((r+1) ± √((r−3)(r+1)))/(2r)`.
    #[test]
    fn logistic_flip_at_three_and_its_period_two_branch() {
        let map = |u: &DVector<f64>, r: f64| {
            let x = u[0];
            scalar(r * x * (1.0 - x), r * (1.0 - 2.0 * x), x * (1.0 - x))
        };
        let settings = Settings {
            lambda_max: 3.4,
            max_step: 0.05,
            ..Settings::default()
        };
        let b = continue_branch(&map, &DVector::from_element(1, 0.6), 2.5, true, &settings);
        assert_eq!(b.status, Status::LambdaRange);
        let flips: Vec<_> = b
            .bifurcations
            .iter()
            .filter(|f| f.kind == BifurcationKind::Flip)
            .collect();
        assert_eq!(flips.len(), 1, "{:?}", b.bifurcations);
        assert!(
            (flips[0].lambda - 3.0).abs() < 1e-6,
            "flip at r = {}",
            flips[0].lambda
        );
        let (u, r) = period_two_start(&map, flips[0], 0.05, &settings).unwrap();
        let exact = |r: f64| ((r + 1.0) + ((r - 3.0) * (r + 1.0)).sqrt()) / (2.0 * r);
        let lower = |r: f64| ((r + 1.0) - ((r - 3.0) * (r + 1.0)).sqrt()) / (2.0 * r);
        assert!(r > 3.0);
        assert!(
            (u[0] - exact(r)).abs() < 1e-8 || (u[0] - lower(r)).abs() < 1e-8,
            "{u} at {r}"
        );
        let settings = Settings {
            lambda_max: 3.5,
            ..settings
        };
        let two = continue_branch(&Composed(&map), &u, r, true, &settings);
        assert!(two.points.len() > 3);
        for p in &two.points {
            let x = p.u[0];
            assert!((x - exact(p.lambda)).abs() < 1e-7 || (x - lower(p.lambda)).abs() < 1e-7);
        }
        // The period-two orbit is stable until its own flip at r = 1 + √6.
        let next = two
            .bifurcations
            .iter()
            .find(|f| f.kind == BifurcationKind::Flip)
            .expect("the second period doubling");
        assert!(
            (next.lambda - (1.0 + 6f64.sqrt())).abs() < 1e-6,
            "{}",
            next.lambda
        );
    }

    /// Hénon map `(x, y) ↦ (1 − a x² + y, b x)` at b = 0.3: the fixed point flips at
    /// `a = 3(1 − b)²/4`.
    #[test]
    fn henon_flip() {
        let b = 0.3;
        let map = move |u: &DVector<f64>, a: f64| {
            let (x, y) = (u[0], u[1]);
            Ok::<_, &str>(Evaluation {
                value: DVector::from_vec(vec![1.0 - a * x * x + y, b * x]),
                jac_u: DMatrix::from_row_slice(2, 2, &[-2.0 * a * x, 1.0, b, 0.0]),
                jac_lambda: DVector::from_vec(vec![-x * x, 0.0]),
            })
        };
        // Fixed point: a x² + (1 − b) x − 1 = 0.
        let a0 = 0.2;
        let x0 = (-(1.0 - b) + ((1.0 - b) * (1.0 - b) + 4.0 * a0).sqrt()) / (2.0 * a0);
        let settings = Settings {
            lambda_max: 0.5,
            max_step: 0.02,
            ..Settings::default()
        };
        let br = continue_branch(
            &map,
            &DVector::from_vec(vec![x0, b * x0]),
            a0,
            true,
            &settings,
        );
        let flip = br
            .bifurcations
            .iter()
            .find(|f| f.kind == BifurcationKind::Flip)
            .expect("a flip");
        let want = 3.0 * (1.0 - b) * (1.0 - b) / 4.0;
        assert!(
            (flip.lambda - want).abs() < 1e-8,
            "flip at a = {} (want {want})",
            flip.lambda
        );
    }

    /// Delayed logistic map `(x, y) ↦ (r x (1 − y), x)`: the fixed point `(1 − 1/r, 1 − 1/r)`
    /// loses stability to a complex pair through the unit circle at r = 2.
    #[test]
    fn delayed_logistic_neimark_sacker_at_two() {
        let map = |u: &DVector<f64>, r: f64| {
            let (x, y) = (u[0], u[1]);
            Ok::<_, &str>(Evaluation {
                value: DVector::from_vec(vec![r * x * (1.0 - y), x]),
                jac_u: DMatrix::from_row_slice(2, 2, &[r * (1.0 - y), -r * x, 1.0, 0.0]),
                jac_lambda: DVector::from_vec(vec![x * (1.0 - y), 0.0]),
            })
        };
        let settings = Settings {
            lambda_max: 2.3,
            max_step: 0.05,
            ..Settings::default()
        };
        let x0 = 1.0 - 1.0 / 1.5;
        let br = continue_branch(&map, &DVector::from_vec(vec![x0, x0]), 1.5, true, &settings);
        let kinds: Vec<_> = br.bifurcations.iter().map(|f| f.kind).collect();
        assert_eq!(
            kinds,
            vec![BifurcationKind::NeimarkSacker],
            "{:?}",
            br.bifurcations
        );
        assert!(
            (br.bifurcations[0].lambda - 2.0).abs() < 1e-8,
            "{}",
            br.bifurcations[0].lambda
        );
    }

    #[test]
    fn a_start_off_any_branch_is_reported() {
        let map =
            |_: &DVector<f64>, _: f64| -> Result<Evaluation, &'static str> { Err("no map here") };
        let b = continue_branch(
            &map,
            &DVector::from_element(1, 0.0),
            0.0,
            true,
            &Settings::default(),
        );
        assert!(matches!(b.status, Status::Start(ref m) if m.contains("no map here")));
        assert!(b.points.is_empty());
    }

    /// The observer sees every accepted point, on the branch; `iterations` counts the steps.
    #[test]
    fn observer_sees_every_point_and_steps_are_counted() {
        let map = |u: &DVector<f64>, l: f64| scalar(u[0] + l - u[0] * u[0], 1.0 - 2.0 * u[0], 1.0);
        let settings = Settings {
            max_points: 10,
            ..Settings::default()
        };
        let mut seen = Vec::new();
        let b = continue_branch_observed(
            &map,
            &DVector::from_element(1, 0.5),
            0.25,
            false,
            &settings,
            &mut |it: &Iteration<'_>| seen.push((it.iteration, it.x.to_vec(), it.residual)),
        );
        assert_eq!(b.status, Status::MaxPoints);
        assert!(b.status.is_converged());
        assert_eq!(seen.len(), b.points.len());
        for (k, (s, p)) in seen.iter().zip(&b.points).enumerate() {
            assert_eq!(s.0, k);
            assert_eq!(s.1, vec![p.u[0], p.lambda]);
            assert!(s.2 < 1e-9, "{}", s.2);
        }
        assert!(b.iterations >= b.points.len() - 1, "{}", b.iterations);
    }

    #[test]
    fn settings_status_vocabulary() {
        let d = Settings::default();
        assert_eq!(d.validate(), Ok(()));
        let field = |s: Settings| s.validate().unwrap_err().field;
        assert_eq!(field(Settings { min_step: 0.0, ..d }), "min_step");
        assert_eq!(
            field(Settings {
                max_step: 1e-7,
                ..d
            }),
            "max_step"
        );
        assert_eq!(
            field(Settings {
                max_corrector: 0,
                ..d
            }),
            "max_corrector"
        );
        let crossed = Settings {
            lambda_min: 1.0,
            lambda_max: 0.0,
            ..d
        };
        assert_eq!(field(crossed), "lambda_max");
        let message = CorrectorError::NotConverged(8).to_string();
        assert_eq!(message, "the corrector did not converge in 8 iterations");
        assert_eq!(
            Status::StepTooSmall(message).to_string(),
            "StepTooSmall(\"the corrector did not converge in 8 iterations\")"
        );
        assert!(!Status::Start(String::new()).is_converged());
    }
}
