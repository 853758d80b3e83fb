//! Newton iteration for fixed points `u = f(u)` of maps (e.g. Poincaré return maps), and the
//! Floquet multipliers (eigenvalues of the map's Jacobian) that decide their stability.
//!
//! Everything is in plain `f64`; the map supplies its own Jacobian (typically computed with
//! dual numbers through [`crate::ode::integrate`]). Norms are max-norms in the units of `u`.

use crate::error::{positive, SettingsError, POSITIVE};
use crate::observe::{Iteration as Observed, Observer, Quiet};
use nalgebra::{DMatrix, DVector, Schur};

/// Settings of [`solve_fixed_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Convergence threshold on the max-norm of the applied update Δu (units of u). Default 1e-10.
    pub step_tol: f64,
    /// Maximum number of Newton updates. Default 30.
    pub max_iterations: usize,
    /// Maximum number of step halvings per update when `f` fails at the trial point or the
    /// residual grows by more than 2× (and above 1e-6). Default 8.
    pub max_halvings: usize,
    /// Quasi-Newton updates: while each update shrinks the residual at least this much (ratio
    /// of successive residual norms), the next iterate evaluates only the map and the last
    /// Jacobian is corrected by Broyden's rank-one update; a fresh Jacobian is asked for when
    /// convergence slows or a trial fails. `0.0` evaluates the Jacobian at every iterate (pure
    /// Newton). The Jacobian returned with a converged point is always evaluated there.
    /// Default 0.3.
    pub chord_contraction: f64,
    /// The reduced tolerance of [`Status::Acceptable`]: an iteration that reaches
    /// `max_iterations` with `‖f(u) − u‖∞` below this (units of u) ends acceptable, for maps
    /// whose noise keeps the update from falling below `step_tol` although the residual is
    /// small. Default 0 (off: the iteration limit is always [`Status::MaxIterations`]).
    pub acceptable_residual: f64,
}

impl Default for Settings {
    /// step_tol 1e-10, 30 iterations, 8 halvings, chord contraction 0.3, no acceptable level.
    fn default() -> Self {
        Self {
            step_tol: 1e-10,
            max_iterations: 30,
            max_halvings: 8,
            chord_contraction: 0.3,
            acceptable_residual: 0.0,
        }
    }
}

impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        SettingsError::check("step_tol", self.step_tol, positive(self.step_tol), POSITIVE)?;
        let c = self.chord_contraction;
        SettingsError::check("chord_contraction", c, (0.0..1.0).contains(&c), "in [0, 1)")?;
        let a = self.acceptable_residual;
        SettingsError::check(
            "acceptable_residual",
            a,
            (0.0..f64::INFINITY).contains(&a),
            "non-negative and finite",
        )
    }
}

/// Termination status of [`solve_fixed_point`].
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// The last applied update was a full (undamped) Newton step with max-norm below `step_tol`.
    Converged,
    /// `max_iterations` updates did not converge, but the residual `‖f(u) − u‖∞` at the last
    /// iterate is below [`Settings::acceptable_residual`] (the reduced tolerance).
    Acceptable,
    /// `max_iterations` updates did not converge.
    MaxIterations,
    /// `I − H` was singular, or the Newton step was not finite.
    SingularJacobian,
    /// `f` failed (or returned non-finite values or wrong dimensions) at the initial point, or at
    /// every trial point of the last line search; carries the last error message.
    ModelFailure(String),
    /// The residual kept growing after all step halvings.
    LineSearchFailed,
}

status_vocabulary!(Status, Status::Converged | Status::Acceptable);

/// Why the map's value could not be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MapError {
    /// The map itself failed (its message).
    #[error("{0}")]
    Model(String),
    /// A Jacobian was asked for and none came.
    #[error("map returned no Jacobian when one was requested")]
    NoJacobian,
    /// Value or Jacobian of the wrong size.
    #[error("map returned value of length {value} and Jacobian {rows}x{cols} for input of length {input}")]
    Dimensions {
        /// Length of `f(u)`.
        value: usize,
        /// Rows of `H`.
        rows: usize,
        /// Columns of `H`.
        cols: usize,
        /// Length of `u`.
        input: usize,
    },
    /// `f(u)` has a non-finite entry.
    #[error("map returned a non-finite value")]
    NonFinite,
}

/// Record of one applied Newton update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Max-norm of `f(u) − u` at the iterate *before* this update.
    pub residual_norm: f64,
    /// Max-norm of the applied (damped) update.
    pub step_norm: f64,
    /// Damping factor applied to the full Newton step (1, 1/2, 1/4, …).
    pub damping: f64,
}

/// Result of [`solve_fixed_point`].
#[derive(Debug, Clone)]
pub struct FixedPoint {
    /// Why the iteration stopped.
    pub status: Status,
    /// Returned iterate: the converged point, or the last good iterate on failure.
    pub u: DVector<f64>,
    /// Max-norm of `f(u) − u` at the returned `u` (`INFINITY` if `f` never succeeded).
    pub residual: f64,
    /// Number of applied updates (`history.len()`).
    pub iterations: usize,
    /// One entry per applied update.
    pub history: Vec<Iteration>,
    /// `H = ∂f/∂u` at the returned `u` (`None` if `f` never succeeded).
    pub jacobian: Option<DMatrix<f64>>,
}

fn max_norm(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// A successful evaluation of the map: the Jacobian in use, whether it was evaluated at this
/// point, the residual and its norm.
struct Eval {
    h: DMatrix<f64>,
    fresh: bool,
    r: DVector<f64>,
    rn: f64,
}

/// What the map returns: `f(u)` and, when asked for, `H = ∂f/∂u`.
pub type MapValue = (DVector<f64>, Option<DMatrix<f64>>);

fn evaluate<E: std::fmt::Display>(
    f: &mut impl FnMut(&DVector<f64>, bool) -> Result<MapValue, E>,
    u: &DVector<f64>,
    jacobian: Option<&DMatrix<f64>>,
) -> Result<Eval, MapError> {
    let (fu, h) = f(u, jacobian.is_none()).map_err(|e| MapError::Model(e.to_string()))?;
    let n = u.len();
    let fresh = h.is_some();
    let h = match (h, jacobian) {
        (Some(h), _) => h,
        (None, Some(old)) => old.clone(),
        (None, None) => return Err(MapError::NoJacobian),
    };
    if fu.len() != n || h.nrows() != n || h.ncols() != n {
        return Err(MapError::Dimensions {
            value: fu.len(),
            rows: h.nrows(),
            cols: h.ncols(),
            input: n,
        });
    }
    if fu.iter().any(|x| !x.is_finite()) {
        return Err(MapError::NonFinite);
    }
    let r = fu - u;
    let rn = max_norm(&r);
    Ok(Eval { h, fresh, r, rn })
}

/// Solves `u = f(u)` by Newton's method, `Δu = (I − H)⁻¹ (f(u) − u)` with `H = ∂f/∂u`.
///
/// `f(u, with_jacobian)` returns `f(u)` and, when `with_jacobian` is true, `H` (it may return it
/// anyway). With `chord_contraction > 0` the last Jacobian is reused while the residual keeps
/// shrinking by that factor per update (chord steps, which matter when the Jacobian costs
/// several map evaluations); the converged point's Jacobian is always evaluated there. Each
/// update is halved (up to `max_halvings` times) while `f` fails at the trial point or the
/// residual max-norm grows by more than 2× and exceeds 1e-6; halved trials evaluate only the
/// map, and the Jacobian is then evaluated once at the point accepted. Converged when an undamped update
/// has max-norm below `step_tol` (a tiny *damped* step is not taken as convergence); `residual`
/// and `jacobian` are then at the returned point. On any failure the last good iterate is
/// returned. Never panics. The settings are not checked here: see [`Settings::validate`].
pub fn solve_fixed_point<E: std::fmt::Display>(
    f: impl FnMut(&DVector<f64>, bool) -> Result<MapValue, E>,
    u0: DVector<f64>,
    settings: &Settings,
) -> FixedPoint {
    solve_fixed_point_observed(f, u0, settings, &mut Quiet)
}

/// [`solve_fixed_point`], telling `observer` of every applied update (iteration 0 the first;
/// `x` the new iterate, `residual` its `‖f(u) − u‖∞`).
pub fn solve_fixed_point_observed<E: std::fmt::Display>(
    mut f: impl FnMut(&DVector<f64>, bool) -> Result<MapValue, E>,
    u0: DVector<f64>,
    settings: &Settings,
    observer: &mut dyn Observer,
) -> FixedPoint {
    let mut history = Vec::new();
    let mut u = u0;
    let mut cur = match evaluate(&mut f, &u, None) {
        Ok(e) => e,
        Err(e) => {
            return FixedPoint {
                status: Status::ModelFailure(e.to_string()),
                u,
                residual: f64::INFINITY,
                iterations: 0,
                history,
                jacobian: None,
            }
        }
    };
    let n = u.len();
    let finish = |status, u, cur: Eval, history: Vec<Iteration>| FixedPoint {
        status,
        u,
        residual: cur.rn,
        iterations: history.len(),
        history,
        jacobian: Some(cur.h),
    };
    // Reuse the Jacobian at the next trial point?
    let mut reuse = settings.chord_contraction > 0.0;

    for _ in 0..settings.max_iterations {
        let a = DMatrix::<f64>::identity(n, n) - &cur.h;
        let step = match a.lu().solve(&cur.r) {
            Some(s) if s.iter().all(|x| x.is_finite()) => s,
            _ => return finish(Status::SingularJacobian, u, cur, history),
        };
        let full_norm = max_norm(&step);

        let mut damping = 1.0;
        let mut accepted = None;
        let mut last_model_error = None;
        for halving in 0..=settings.max_halvings {
            let trial = &u + &step * damping;
            // The full step asks for a Jacobian unless it is reused; a halved trial only for
            // the map's value (a poor trial's Jacobian would be wasted), the Jacobian then
            // being evaluated once at the accepted point.
            let old = (reuse || halving > 0).then_some(&cur.h);
            match evaluate(&mut f, &trial, old) {
                Ok(e) if !(e.rn > 2.0 * cur.rn && e.rn > 1e-6) => {
                    let e = if halving > 0 && !e.fresh {
                        match evaluate(&mut f, &trial, None) {
                            Ok(fresh) => fresh,
                            Err(e) => {
                                let status = Status::ModelFailure(e.to_string());
                                return finish(status, u, cur, history);
                            }
                        }
                    } else {
                        e
                    };
                    accepted = Some((trial, e));
                    break;
                }
                Ok(_) => last_model_error = None,
                Err(msg) => last_model_error = Some(msg),
            }
            // A failed or poor trial: fresh Jacobians from now on.
            reuse = false;
            damping *= 0.5;
        }
        let Some((trial, next)) = accepted else {
            let status = match last_model_error {
                Some(e) => Status::ModelFailure(e.to_string()),
                None => Status::LineSearchFailed,
            };
            return finish(status, u, cur, history);
        };

        let step_norm = full_norm * damping;
        history.push(Iteration {
            residual_norm: cur.rn,
            step_norm,
            damping,
        });
        let contraction = if cur.rn > 0.0 { next.rn / cur.rn } else { 0.0 };
        reuse = settings.chord_contraction > 0.0 && contraction <= settings.chord_contraction;
        let mut next = next;
        if !next.fresh {
            // Broyden's rank-one update of the reused Jacobian from the secant
            // f(u₊) − f(u) = (r₊ + u₊) − (r + u).
            let du = &trial - &u;
            let df = (&next.r + &trial) - (&cur.r + &u);
            let dd = du.dot(&du);
            if dd > 0.0 {
                let corr = (df - &next.h * &du) / dd;
                next.h += corr * du.transpose();
            }
        }
        u = trial;
        cur = next;
        observer.observe(&Observed {
            iteration: history.len() - 1,
            x: u.as_slice(),
            objective: f64::NAN,
            residual: cur.rn,
        });
        if damping == 1.0 && step_norm < settings.step_tol {
            if !cur.fresh {
                match evaluate(&mut f, &u, None) {
                    Ok(e) => cur = e,
                    Err(e) => return finish(Status::ModelFailure(e.to_string()), u, cur, history),
                }
            }
            return finish(Status::Converged, u, cur, history);
        }
    }
    let status = if cur.rn < settings.acceptable_residual {
        Status::Acceptable
    } else {
        Status::MaxIterations
    };
    finish(status, u, cur, history)
}

/// Eigenvalues `(re, im)` of the (monodromy / Poincaré-map) Jacobian `h`, sorted by decreasing
/// modulus (conjugate pairs with positive imaginary part first).
///
/// Returns an empty vector if `h` is empty, not square, contains non-finite entries, or the
/// Schur iteration does not converge.
pub fn floquet_multipliers(h: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let n = h.nrows();
    if n == 0 || h.ncols() != n || h.iter().any(|x| !x.is_finite()) {
        return Vec::new();
    }
    let Some(schur) = Schur::try_new(h.clone(), f64::EPSILON, 1000 * n) else {
        return Vec::new();
    };
    let mut eig: Vec<(f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    eig.sort_by(|a, b| {
        b.0.hypot(b.1)
            .total_cmp(&a.0.hypot(a.1))
            .then(b.1.total_cmp(&a.1))
    });
    eig
}

/// Largest eigenvalue modulus of `h` (dimensionless; a fixed point of a map is asymptotically
/// stable when this is < 1). `0` for an empty matrix, `NaN` when the eigenvalues cannot be
/// computed (see [`floquet_multipliers`]).
pub fn spectral_radius(h: &DMatrix<f64>) -> f64 {
    if h.nrows() == 0 && h.ncols() == 0 {
        return 0.0;
    }
    floquet_multipliers(h)
        .first()
        .map_or(f64::NAN, |(re, im)| re.hypot(*im))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{dmatrix, dvector};

    /// Adapts a map that always returns its Jacobian.
    fn full<E>(
        mut f: impl FnMut(&DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), E>,
    ) -> impl FnMut(&DVector<f64>, bool) -> Result<MapValue, E> {
        move |u, _| f(u).map(|(v, h)| (v, Some(h)))
    }

    fn pure_newton() -> Settings {
        Settings {
            chord_contraction: 0.0,
            ..Settings::default()
        }
    }

    /// A nonlinear 2-D map with fixed point (1, 2) and its exact Jacobian.
    fn map(u: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        let (a, b) = (u[0] - 1.0, u[1] - 2.0);
        let f = dvector![
            1.0 + 0.5 * a + b * b + 0.3 * a * b,
            2.0 + 0.3 * b - 0.2 * a * a + 0.1 * a * b
        ];
        let h = dmatrix![
            0.5 + 0.3 * b, 2.0 * b + 0.3 * a;
            -0.4 * a + 0.1 * b, 0.3 + 0.1 * a
        ];
        Ok((f, h))
    }

    #[test]
    fn converges_quadratically() {
        let r = solve_fixed_point(full(map), dvector![1.4, 1.7], &pure_newton());
        assert_eq!(r.status, Status::Converged);
        assert!(
            (r.u[0] - 1.0).abs() < 1e-13 && (r.u[1] - 2.0).abs() < 1e-13,
            "{}",
            r.u
        );
        assert!(r.residual < 1e-13);
        assert_eq!(r.iterations, r.history.len());
        assert!(r.iterations >= 3 && r.iterations <= 7, "{:?}", r.history);
        assert!(r.history.iter().all(|it| it.damping == 1.0));
        // Quadratic convergence: s_{k+1} ≤ C s_k² while the steps are above round-off.
        for w in r.history.windows(2) {
            let (s0, s1) = (w[0].step_norm, w[1].step_norm);
            if s0 > 1e-7 {
                assert!(s1 <= 5.0 * s0 * s0, "not quadratic: {s0:e} -> {s1:e}");
            }
        }
        // The Jacobian is reported at the returned point.
        let h = r.jacobian.unwrap();
        assert!((h - dmatrix![0.5, 0.0; 0.0, 0.3]).amax() < 1e-12);
    }

    #[test]
    fn chord_steps_save_jacobians_and_report_the_exact_one() {
        let mut jacobians = 0;
        let f = |u: &DVector<f64>, with_jacobian: bool| -> Result<MapValue, String> {
            let (v, h) = map(u)?;
            if with_jacobian {
                jacobians += 1;
            }
            Ok((v, with_jacobian.then_some(h)))
        };
        let r = solve_fixed_point(f, dvector![1.04, 1.97], &Settings::default());
        assert_eq!(r.status, Status::Converged);
        assert!((r.u[0] - 1.0).abs() < 1e-12 && (r.u[1] - 2.0).abs() < 1e-12);
        assert!(
            jacobians < r.iterations + 1,
            "{jacobians} Jacobians for {} iterations",
            r.iterations
        );
        let h = r.jacobian.unwrap();
        assert!((h - dmatrix![0.5, 0.0; 0.0, 0.3]).amax() < 1e-12);
    }

    #[test]
    fn singular_jacobian_is_reported() {
        // f(u) = u + c has no fixed point; I − H = 0.
        let f = |u: &DVector<f64>| -> Result<_, String> {
            Ok((u + dvector![1.0, -1.0], DMatrix::identity(2, 2)))
        };
        let r = solve_fixed_point(full(f), dvector![0.0, 0.0], &Settings::default());
        assert_eq!(r.status, Status::SingularJacobian);
        assert_eq!(r.u, dvector![0.0, 0.0]);
        assert_eq!(r.residual, 1.0);
        assert_eq!(r.iterations, 0);
        // Non-finite Jacobian.
        let f = |u: &DVector<f64>| -> Result<_, String> { Ok((u * 0.5, dmatrix![f64::NAN])) };
        let r = solve_fixed_point(full(f), dvector![1.0], &Settings::default());
        assert_eq!(r.status, Status::SingularJacobian);
    }

    #[test]
    fn model_failure_is_reported() {
        let f = |_: &DVector<f64>| -> Result<(DVector<f64>, DMatrix<f64>), String> {
            Err("singular mass matrix".to_string())
        };
        let r = solve_fixed_point(full(f), dvector![0.0], &Settings::default());
        assert_eq!(
            r.status,
            Status::ModelFailure("singular mass matrix".into())
        );
        assert!(r.jacobian.is_none());
        assert_eq!(r.residual, f64::INFINITY);

        // Fixed point 0.5, but the map fails beyond 0.3: steps are halved until no halving
        // helps any more; the last good iterate is returned.
        let f = |u: &DVector<f64>| -> Result<_, String> {
            if u[0] > 0.3 {
                Err(format!("no ground contact at {}", u[0]))
            } else {
                Ok((u * 0.5 + dvector![0.25], dmatrix![0.5]))
            }
        };
        let r = solve_fixed_point(full(f), dvector![0.0], &Settings::default());
        assert!(matches!(r.status, Status::ModelFailure(ref m) if m.contains("no ground")));
        assert!(r.u[0] <= 0.3 && r.u[0] > 0.29, "{}", r.u);
        assert!((r.residual - (0.25 - 0.5 * r.u[0])).abs() < 1e-15);
        assert!(r.history.iter().any(|it| it.damping < 1.0));

        // Wrong dimensions are a model failure too.
        let f = |_: &DVector<f64>| -> Result<_, String> { Ok((dvector![1.0], dmatrix![0.0])) };
        let r = solve_fixed_point(full(f), dvector![0.0, 0.0], &Settings::default());
        assert!(matches!(r.status, Status::ModelFailure(_)));
    }

    /// Halved trials ask only for the map's value: a Jacobian is evaluated at the full step
    /// and at the point accepted, never at a rejected halved trial.
    #[test]
    fn halved_trials_evaluate_no_jacobian() {
        // f(u) = u − atan(u): Newton's step from 2 overshoots to −3.53; the map fails below 0.5,
        // so the trials at −3.53 and −0.77 are rejected and 0.62 is accepted.
        let calls = std::cell::RefCell::new(Vec::new());
        let f = |u: &DVector<f64>, with_jacobian: bool| -> Result<MapValue, String> {
            let ok = u[0] >= 0.5 || u[0].abs() < 0.3;
            calls.borrow_mut().push((u[0], with_jacobian, ok));
            if !ok {
                return Err("outside the domain".into());
            }
            let h = 1.0 - 1.0 / (1.0 + u[0] * u[0]);
            Ok((dvector![u[0] - u[0].atan()], Some(dmatrix![h])))
        };
        let r = solve_fixed_point(f, dvector![2.0], &pure_newton());
        assert_eq!(r.status, Status::Converged);
        assert!(r.u[0].abs() < 1e-9);
        let calls = calls.into_inner();
        let rejected_with_jacobian: Vec<f64> =
            calls.iter().filter(|c| c.1 && !c.2).map(|c| c.0).collect();
        assert_eq!(
            rejected_with_jacobian.len(),
            1,
            "only the full step asks for a Jacobian where the map fails: {calls:?}"
        );
        assert!(
            calls.iter().any(|c| !c.1 && !c.2),
            "a halved trial is rejected: {calls:?}"
        );
    }

    #[test]
    fn line_search_failure_and_iteration_limit() {
        // Wrong Jacobian (1.25 instead of 0.5) overshoots; without halvings the residual
        // triples and the step is refused.
        let f = |u: &DVector<f64>| -> Result<_, String> { Ok((u * 0.5, dmatrix![1.25])) };
        let s = Settings {
            max_halvings: 0,
            ..Settings::default()
        };
        let r = solve_fixed_point(full(f), dvector![1.0], &s);
        assert_eq!(r.status, Status::LineSearchFailed);
        assert_eq!(r.u, dvector![1.0]);
        assert_eq!(r.residual, 0.5);
        let s = Settings {
            max_iterations: 1,
            ..Settings::default()
        };
        let r = solve_fixed_point(full(map), dvector![1.4, 1.7], &s);
        assert_eq!(r.status, Status::MaxIterations);
        assert_eq!(r.iterations, 1);
    }

    /// At the iteration limit, a residual below the reduced tolerance is `Acceptable` (and
    /// counts as converged); above it, or with the level off, `MaxIterations`.
    #[test]
    fn iteration_limit_with_a_small_residual_is_acceptable() {
        let limited = |acceptable_residual| Settings {
            max_iterations: 2,
            acceptable_residual,
            ..pure_newton()
        };
        let r = solve_fixed_point(full(map), dvector![1.4, 1.7], &limited(0.0));
        assert_eq!(r.status, Status::MaxIterations);
        assert!(!r.status.is_converged());
        let residual = r.residual;
        assert!(residual > 0.0);
        let r = solve_fixed_point(full(map), dvector![1.4, 1.7], &limited(2.0 * residual));
        assert_eq!(r.status, Status::Acceptable);
        assert!(r.status.is_converged() && Status::Converged.is_converged());
        assert_eq!(r.residual, residual);
        let r = solve_fixed_point(full(map), dvector![1.4, 1.7], &limited(residual));
        assert_eq!(r.status, Status::MaxIterations);
    }

    #[test]
    fn statuses_print_as_their_debug_text() {
        assert_eq!(Status::Converged.to_string(), "Converged");
        assert_eq!(Status::Acceptable.to_string(), "Acceptable");
        assert_eq!(
            Status::ModelFailure("no \"ground\"".into()).to_string(),
            "ModelFailure(\"no \\\"ground\\\"\")"
        );
        assert!(!Status::ModelFailure(String::new()).is_converged());
    }

    #[test]
    fn settings_are_validated_by_field() {
        assert_eq!(Settings::default().validate(), Ok(()));
        let bad = |s: Settings| s.validate().unwrap_err().field;
        let d = Settings::default();
        assert_eq!(bad(Settings { step_tol: 0.0, ..d }), "step_tol");
        assert_eq!(
            bad(Settings {
                step_tol: f64::NAN,
                ..d
            }),
            "step_tol"
        );
        let c = Settings {
            chord_contraction: 1.0,
            ..d
        };
        assert_eq!(bad(c), "chord_contraction");
        let a = Settings {
            acceptable_residual: -1e-8,
            ..d
        };
        assert_eq!(bad(a), "acceptable_residual");
    }

    /// The observer sees every applied update, with the iterate and residual of the history.
    #[test]
    fn observer_sees_every_update() {
        let mut seen = Vec::new();
        let r = solve_fixed_point_observed(
            full(map),
            dvector![1.4, 1.7],
            &pure_newton(),
            &mut |it: &Observed<'_>| seen.push((it.iteration, it.x.to_vec(), it.residual)),
        );
        assert_eq!(seen.len(), r.iterations);
        assert!(seen.iter().enumerate().all(|(k, s)| s.0 == k));
        // The residual before update k + 1 is the one observed after update k.
        for (s, h) in seen.iter().zip(r.history.iter().skip(1)) {
            assert_eq!(s.2, h.residual_norm);
        }
        assert_eq!(seen.last().unwrap().1, r.u.as_slice());
    }

    #[test]
    fn multipliers_sorted_by_modulus() {
        // Block diagonal: 0.9, and a rotation-scaling with eigenvalues 0.5·e^{±i·0.7}.
        let (c, s) = (0.5 * 0.7f64.cos(), 0.5 * 0.7f64.sin());
        let h = dmatrix![
            c, -s, 0.0;
            s, c, 0.0;
            0.0, 0.0, 0.9
        ];
        let m = floquet_multipliers(&h);
        assert_eq!(m.len(), 3);
        assert!((m[0].0 - 0.9).abs() < 1e-14 && m[0].1.abs() < 1e-14);
        assert!(
            (m[1].0 - c).abs() < 1e-14 && (m[1].1 - s).abs() < 1e-14,
            "{m:?}"
        );
        assert!(
            (m[2].0 - c).abs() < 1e-14 && (m[2].1 + s).abs() < 1e-14,
            "{m:?}"
        );
        assert!((spectral_radius(&h) - 0.9).abs() < 1e-14);
        let h = dmatrix![2.0, 1.0; 0.0, -3.0];
        assert_eq!(floquet_multipliers(&h)[0], (-3.0, 0.0));
        assert!((spectral_radius(&h) - 3.0).abs() < 1e-14);
        // Degenerate inputs do not panic.
        assert!(floquet_multipliers(&DMatrix::zeros(2, 3)).is_empty());
        assert!(spectral_radius(&dmatrix![f64::NAN]).is_nan());
        assert_eq!(spectral_radius(&DMatrix::zeros(0, 0)), 0.0);
    }
}
