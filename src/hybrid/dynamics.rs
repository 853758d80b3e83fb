//! Constrained dynamics of one posture, plastic impacts and the contact-consistency rules,
//! written once for any walker whose feet touch the ground at a heel and a toe point
//! ([`ContactBody`]): the Ch. 3 flat-foot biped and the kneed prototype on flat feet.

use super::contact::{ContactPoint, ContactSet, FootStatus};
use crate::mechanics::{
    constrained::MAX_ROWS, free_dynamics, point_states_into, solve_constrained, ConstraintRows,
    FreeDynamics, PointStates, SolveError,
};
use crate::models::flat_foot::{
    generalized_forces, Actuation, AnkleBranch, Geometry, Leg, FIRST_CONTACT_POINT, NP, NQ,
};
use stride_solvers::{re, Real};

/// Relative tolerance (in units of the walker's weight, N or N·s·(1/s)) below which a normal
/// force or impulse counts as zero in consistency checks.
pub const FORCE_TOL: f64 = 1e-9;

/// A walker with two feet that touch the ground at heel and toe, as the contact-set dynamics
/// see it: its free dynamics, where its contact points are and which joint locks hold.
///
/// The four contact points (heel 1, toe 1, heel 2, toe 2 of the step frame's legs) are
/// consecutive points of the kinematics starting at [`ContactBody::first_contact_point`]; their
/// second coordinate is the height above the ground.
pub trait ContactBody<S: Real, const Q: usize, const P: usize> {
    /// Weight of the walker \[N\], the scale of force and impulse tolerances.
    fn weight(&self) -> f64;
    /// Index of heel 1 among the points.
    fn first_contact_point(&self) -> usize;
    /// Point states (written into `pts`) and free dynamics (mass matrix, bias) at `(q, q̇)`.
    fn free(&self, q: &[S; Q], qdot: &[S; Q], pts: &mut PointStates<S, Q, P>)
        -> FreeDynamics<S, Q>;
    /// Appends the rows of joint locks that hold in the current mode (linear in `q`, so their
    /// right-hand side is 0 for accelerations and impacts alike); none by default.
    fn joint_rows(&self, _rows: &mut ConstraintRows<S, Q>) {}
    /// Solves the constrained system (the Schur-complement form by default).
    fn solve(
        &self,
        mass: &[[S; Q]; Q],
        f: &[S; Q],
        rows: &ConstraintRows<S, Q>,
    ) -> Result<([S; Q], [S; MAX_ROWS]), SolveError> {
        solve_constrained(mass, f, rows)
    }
}

/// Everything the hybrid simulation needs at one state of one posture.
#[derive(Clone, Copy, Debug)]
pub struct Evaluation<S, const Q: usize = NQ, const P: usize = NP> {
    /// Point kinematics (positions, Jacobians, velocities).
    pub points: PointStates<S, Q, P>,
    /// Constrained accelerations `q̈`.
    pub qddot: [S; Q],
    /// Normal ground force \[N\] at each contact point (0 when inactive).
    pub normal: [S; 4],
    /// Tangential ground force \[N\] carried by each foot's x row (indexed by contact point that
    /// carries it; 0 elsewhere).
    pub tangential: [S; 4],
    /// Multipliers of the joint rows in the order [`ContactBody::joint_rows`] appends them
    /// (torques \[N·m\]; 0 beyond the rows in use).
    pub joint: [S; 2],
}

/// Index into the point arrays of the flat-foot biped of a contact point.
pub fn point_index(p: ContactPoint) -> usize {
    FIRST_CONTACT_POINT + p.index()
}

/// Rows of a posture: the independent contact rows, then the joint rows.
struct PostureRows<S, const Q: usize> {
    rows: ConstraintRows<S, Q>,
    normal: [Option<usize>; 4],
    tangent: [Option<usize>; 4],
    first_joint: usize,
}

impl<S: Real, const Q: usize> PostureRows<S, Q> {
    /// A flat foot gives heel x, heel y, toe y (its four point constraints have rank three); a
    /// foot on one point gives that point's x and y.
    fn new<B: ContactBody<S, Q, P>, const P: usize>(
        body: &B,
        pts: &PointStates<S, Q, P>,
        set: ContactSet,
        impact: bool,
    ) -> Self {
        let mut rows = ConstraintRows::empty();
        let mut normal = [None; 4];
        let mut tangent = [None; 4];
        let first = body.first_contact_point();
        for leg in [Leg::One, Leg::Two] {
            let heel = ContactPoint::heel(leg);
            let toe = ContactPoint::toe(leg);
            let tangential_at = match set.foot(leg) {
                FootStatus::Swing => continue,
                FootStatus::Flat | FootStatus::ToeDown => heel,
                FootStatus::HeelOff => toe,
            };
            for (p, axis) in [(tangential_at, 0usize), (heel, 1), (toe, 1)] {
                if !set.contains(p) {
                    continue;
                }
                let k = first + p.index();
                let b = if impact {
                    S::from(0.0)
                } else {
                    -pts.jdot_qdot[k][axis]
                };
                if axis == 0 {
                    tangent[p.index()] = Some(rows.len);
                } else {
                    normal[p.index()] = Some(rows.len);
                }
                rows.push(pts.jac[k][axis], b);
            }
        }
        let first_joint = rows.len;
        body.joint_rows(&mut rows);
        Self {
            rows,
            normal,
            tangent,
            first_joint,
        }
    }

    fn gather(&self, lambda: &[S; MAX_ROWS], at: &[Option<usize>; 4]) -> [S; 4] {
        std::array::from_fn(|i| at[i].map_or(S::from(0.0), |r| lambda[r]))
    }

    fn joint(&self, lambda: &[S; MAX_ROWS]) -> [S; 2] {
        std::array::from_fn(|i| {
            let r = self.first_joint + i;
            if r < self.rows.len {
                lambda[r]
            } else {
                S::from(0.0)
            }
        })
    }
}

/// Constrained accelerations, contact forces and joint torques of posture `set` at `(q, q̇)`
/// under the generalized forces `forces`.
pub fn posture_dynamics<S: Real, B: ContactBody<S, Q, P>, const Q: usize, const P: usize>(
    body: &B,
    q: &[S; Q],
    qdot: &[S; Q],
    set: ContactSet,
    forces: &[S; Q],
) -> Result<Evaluation<S, Q, P>, SolveError> {
    let zero = S::from(0.0);
    // Built in place: the point states are the bulk of an evaluation (kilobytes on duals).
    let mut ev = Evaluation {
        points: PointStates::zeros(),
        qddot: [zero; Q],
        normal: [zero; 4],
        tangential: [zero; 4],
        joint: [zero; 2],
    };
    let free = body.free(q, qdot, &mut ev.points);
    let f: [S; Q] = std::array::from_fn(|i| forces[i] - free.bias[i]);
    let r = PostureRows::new(body, &ev.points, set, false);
    let (qddot, lambda) = body.solve(&free.mass, &f, &r.rows)?;
    ev.qddot = qddot;
    ev.normal = r.gather(&lambda, &r.normal);
    ev.tangential = r.gather(&lambda, &r.tangent);
    ev.joint = r.joint(&lambda);
    Ok(ev)
}

/// Outcome of a plastic impact.
#[derive(Clone, Copy, Debug)]
pub struct Impact<S, const Q: usize = NQ> {
    /// Contact set right after the impact.
    pub contacts: ContactSet,
    /// Post-impact velocities `q̇⁺`.
    pub qdot: [S; Q],
    /// Normal impulse [N·s] at each point of the post-impact set.
    pub normal_impulse: [S; 4],
    /// Kinetic energy lost in the impact \[J\] (real part).
    pub energy_loss: f64,
}

/// Why no consistent contact set exists.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ContactError {
    /// A linear solve failed (dependent constraints or a degenerate mass matrix).
    #[error("singular constrained dynamics: {0}")]
    Singular(#[from] SolveError),
    /// No subset of the candidate contacts has compressive forces and separating releases.
    #[error("no consistent contact set among {candidates}: the no-slip contact problem has no solution with compressive forces (a sticking impact would need a pulling impulse)")]
    Inconsistent {
        /// The candidate set that was searched.
        candidates: ContactSet,
    },
}

/// Whether every active normal force (or impulse) is compressive and every released candidate
/// point moves (or accelerates) away from the ground: `normal_rate(k)` is the released point
/// `k`'s normal velocity after an impact, its normal acceleration otherwise.
fn consistent<S: Real>(
    set: ContactSet,
    candidates: ContactSet,
    normal: &[S; 4],
    weight: f64,
    normal_rate: impl Fn(ContactPoint) -> f64,
) -> bool {
    set.points()
        .all(|p| re(normal[p.index()]) >= -FORCE_TOL * weight)
        && candidates
            .points()
            .filter(|&p| !set.contains(p))
            .all(|p| normal_rate(p) >= -1e-9)
}

/// One candidate post-impact contact set of a plastic impact, solved as if it were the answer.
#[derive(Clone, Copy, Debug)]
pub struct ImpactCandidate<S, const Q: usize = NQ> {
    /// The post-impact contact set tried.
    pub contacts: ContactSet,
    /// Post-impact velocities `q̇⁺` with `contacts` held.
    pub qdot: [S; Q],
    /// Normal impulse \[N·s\] at each point of `contacts` (0 elsewhere).
    pub normal_impulse: [S; 4],
    /// Tangential impulse \[N·s\] of each foot's x row, at the point that carries it.
    pub tangential_impulse: [S; 4],
    /// Post-impact normal velocity \[m/s\] of every contact point (zero to rounding on the held
    /// ones).
    pub normal_velocity: [f64; 4],
    /// Kinetic energy lost \[J\] (real part).
    pub energy_loss: f64,
    /// Whether every impulse is compressive and every released candidate separates.
    pub consistent: bool,
}

/// Every subset of `before ∪ {striker}` that contains the striker, largest first, each solved
/// as the post-impact contact set (Eqs. 3.16–3.17): the linear complementarity problem of the
/// plastic impact enumerated. A solution has compressive normal impulses on its points and
/// non-negative normal velocity at the released candidates ([`ImpactCandidate::consistent`]).
/// Without a striker (a joint lock engaging) the subsets of `before`.
pub fn impact_candidates<S: Real, B: ContactBody<S, Q, P>, const Q: usize, const P: usize>(
    body: &B,
    q: &[S; Q],
    qdot_minus: &[S; Q],
    before: ContactSet,
    striker: Option<ContactPoint>,
) -> Result<Vec<ImpactCandidate<S, Q>>, ContactError> {
    let mut out = Vec::new();
    for_each_impact_candidate(body, q, qdot_minus, before, striker, |c| {
        out.push(c);
        false
    })?;
    Ok(out)
}

/// Solves the candidates of [`impact_candidates`] in order until `stop` returns true; whether
/// it did.
fn for_each_impact_candidate<S: Real, B: ContactBody<S, Q, P>, const Q: usize, const P: usize>(
    body: &B,
    q: &[S; Q],
    qdot_minus: &[S; Q],
    before: ContactSet,
    striker: Option<ContactPoint>,
    mut stop: impl FnMut(ImpactCandidate<S, Q>) -> bool,
) -> Result<bool, ContactError> {
    let mut pts = PointStates::zeros();
    let free = body.free(q, &[S::from(0.0); Q], &mut pts);
    let m = &free.mass;
    let f: [S; Q] =
        std::array::from_fn(|i| (0..Q).fold(S::from(0.0), |acc, j| acc + m[i][j] * qdot_minus[j]));
    let (candidates, must) = match striker {
        Some(p) => (before.with(p), ContactSet::default().with(p)),
        None => (before, ContactSet::default()),
    };
    let ke = |v: &[S; Q]| -> f64 {
        (0..Q)
            .map(|i| {
                (0..Q)
                    .map(|j| 0.5 * re(m[i][j]) * re(v[i]) * re(v[j]))
                    .sum::<f64>()
            })
            .sum()
    };
    let first = body.first_contact_point();
    for set in candidates.subsets_containing(must) {
        let r = PostureRows::new(body, &pts, set, true);
        let (qdot, lambda) = body.solve(m, &f, &r.rows)?;
        let impulse = r.gather(&lambda, &r.normal);
        let normal_velocity: [f64; 4] = std::array::from_fn(|k| {
            let jac = &pts.jac[first + k][1];
            (0..Q).map(|i| re(jac[i]) * re(qdot[i])).sum()
        });
        let consistent = consistent(set, candidates, &impulse, body.weight(), |p| {
            normal_velocity[p.index()]
        });
        let candidate = ImpactCandidate {
            contacts: set,
            qdot,
            normal_impulse: impulse,
            tangential_impulse: r.gather(&lambda, &r.tangent),
            normal_velocity,
            energy_loss: ke(qdot_minus) - ke(&qdot),
            consistent,
        };
        if stop(candidate) {
            return Ok(true);
        }
    }
    Ok(false)
}

/// Plastic impact (Eqs. 3.16–3.17) when `striker` lands while `before` is active, or, without
/// a striker, when a joint lock engages (a knee strike: the body's joint rows then hold it).
///
/// The post-impact set is the largest subset of `before ∪ {striker}` containing the striker in
/// which every normal impulse is compressive and every released point separates (normal
/// velocity ≥ 0): the consistency check of the hybrid model ([`impact_candidates`] lists them
/// all). With no-slip contacts such a subset need not exist (a released point's tangential row
/// goes with it); that is an error.
pub fn plastic_impact<S: Real, B: ContactBody<S, Q, P>, const Q: usize, const P: usize>(
    body: &B,
    q: &[S; Q],
    qdot_minus: &[S; Q],
    before: ContactSet,
    striker: Option<ContactPoint>,
) -> Result<Impact<S, Q>, ContactError> {
    let mut found = None;
    for_each_impact_candidate(body, q, qdot_minus, before, striker, |c| {
        if c.consistent {
            found = Some(Impact {
                contacts: c.contacts,
                qdot: c.qdot,
                normal_impulse: c.normal_impulse,
                energy_loss: c.energy_loss,
            });
        }
        c.consistent
    })?;
    found.ok_or(ContactError::Inconsistent {
        candidates: striker.map_or(before, |p| before.with(p)),
    })
}

/// The consistent posture among the subsets of `candidates` at a state where all candidate
/// points are on the ground at rest: every active normal force compressive and every released
/// point accelerating away from the ground. Largest consistent subset first. `forces(set)` are
/// the generalized forces in posture `set`.
pub fn consistent_posture<S: Real, B: ContactBody<S, Q, P>, const Q: usize, const P: usize>(
    body: &B,
    q: &[S; Q],
    qdot: &[S; Q],
    candidates: ContactSet,
    forces: impl Fn(ContactSet) -> [S; Q],
) -> Result<(ContactSet, Evaluation<S, Q, P>), ContactError> {
    let first = body.first_contact_point();
    for set in candidates.subsets_containing(ContactSet::default()) {
        let ev = posture_dynamics(body, q, qdot, set, &forces(set))?;
        let accelerating = |p: ContactPoint| -> f64 {
            let k = first + p.index();
            re(ev.points.jdot_qdot[k][1])
                + (0..Q)
                    .map(|i| re(ev.points.jac[k][1][i]) * re(ev.qddot[i]))
                    .sum::<f64>()
        };
        if consistent(set, candidates, &ev.normal, body.weight(), accelerating) {
            return Ok((set, ev));
        }
    }
    Err(ContactError::Inconsistent { candidates })
}

/// The Ch. 3 flat-foot biped as a [`ContactBody`] (no joint locks).
impl<S: Real> ContactBody<S, NQ, NP> for Geometry {
    fn weight(&self) -> f64 {
        self.total_mass() * self.gravity
    }
    fn first_contact_point(&self) -> usize {
        FIRST_CONTACT_POINT
    }
    fn free(
        &self,
        q: &[S; NQ],
        qdot: &[S; NQ],
        pts: &mut PointStates<S, NQ, NP>,
    ) -> FreeDynamics<S, NQ> {
        point_states_into(self, q, qdot, pts);
        free_dynamics(self, pts)
    }
}

/// Constrained accelerations and contact forces of posture `set` at `(q, q̇)`, with the point
/// kinematics.
pub fn evaluate<S: Real>(
    geo: &Geometry,
    act: &Actuation<S>,
    q: &[S; NQ],
    qdot: &[S; NQ],
    set: ContactSet,
    branches: [AnkleBranch; 2],
) -> Result<Evaluation<S>, SolveError> {
    let forces = generalized_forces(act, q, qdot, branches, set.swing_leg());
    posture_dynamics(geo, q, qdot, set, &forces)
}

/// Constrained accelerations `q̈` and normal forces \[N\] only: the integrator's right-hand side.
pub fn accelerations<S: Real>(
    geo: &Geometry,
    act: &Actuation<S>,
    q: &[S; NQ],
    qdot: &[S; NQ],
    set: ContactSet,
    branches: [AnkleBranch; 2],
) -> Result<([S; NQ], [S; 4]), SolveError> {
    evaluate(geo, act, q, qdot, set, branches).map(|ev| (ev.qddot, ev.normal))
}

/// Plastic impact (Eqs. 3.16–3.17) of the flat-foot biped when `striker` lands while `before`
/// is active (see [`plastic_impact`]).
pub fn impact<S: Real>(
    geo: &Geometry,
    q: &[S; NQ],
    qdot_minus: &[S; NQ],
    before: ContactSet,
    striker: ContactPoint,
) -> Result<Impact<S>, ContactError> {
    plastic_impact(geo, q, qdot_minus, before, Some(striker))
}

/// The consistent posture of the flat-foot biped among the subsets of `candidates` (see
/// [`consistent_posture`]).
pub fn consistent_contacts<S: Real>(
    geo: &Geometry,
    act: &Actuation<S>,
    q: &[S; NQ],
    qdot: &[S; NQ],
    candidates: ContactSet,
    branches: [AnkleBranch; 2],
) -> Result<(ContactSet, Evaluation<S>), ContactError> {
    consistent_posture(geo, q, qdot, candidates, |set| {
        generalized_forces(act, q, qdot, branches, set.swing_leg())
    })
}
