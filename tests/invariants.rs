//! Physics invariants of the flat-foot walker: mass matrix, energy, impacts, constraint drift,
//! AD Jacobians against central differences, and the Appendix C oracle.

use stride::hybrid::contact::{ContactPoint, ContactSet};
use stride::hybrid::dynamics::{evaluate, impact, point_index};
use stride::mechanics::{free_dynamics, gravity_energy, kinetic_energy, point_states, Kinematics};
use stride::models::flat_foot::{
    elastic_energy, Actuation, AnkleBranch, Geometry, Leg, NQ, THETA, THETA_F,
};
use stride_solvers::ode::{self, Direction, OdeSystem};

fn geometry() -> Geometry {
    Geometry::default()
}

fn sample_state() -> ([f64; NQ], [f64; NQ]) {
    (
        [0.1, 1.0, 0.21, -0.18, 0.05, -0.12],
        [0.6, -0.1, -0.7, 1.3, 0.4, -2.0],
    )
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_matches_appendix_c() {
    let g = geometry();
    let (q, qd) = sample_state();
    let pts = point_states(&g, &q, &qd);
    let d = free_dynamics(&g, &pts);
    for i in 0..NQ {
        for j in 0..NQ {
            assert!((d.mass[i][j] - d.mass[j][i]).abs() < 1e-15);
        }
    }
    // Positive definite: Cholesky succeeds with positive pivots.
    let mut m = stride::mechanics::Square::<f64, 6>::zeros(6);
    m.a = d.mass;
    m.cholesky_in_place()
        .expect("mass matrix must be positive definite");
    // Appendix C entries (with its printed typo M11 = 2m_f + m_h + 2m_l·l corrected).
    let (mh, ml, mf, l, lc, ha, cf) = (1.0, 0.3, 0.1, 1.0, 0.4, 0.03, 0.04);
    let (t1, t2, f1, f2) = (q[2], q[3], q[4], q[5]);
    let oracle = [
        (0, 0, 2.0 * mf + mh + 2.0 * ml),
        (0, 1, 0.0),
        (0, 2, t1.cos() * (l * mf + lc * ml)),
        (0, 3, t2.cos() * (l * mf + lc * ml)),
        (0, 4, mf * (ha * f1.cos() - cf * f1.sin())),
        (0, 5, mf * (ha * f2.cos() - cf * f2.sin())),
        (1, 1, 2.0 * mf + mh + 2.0 * ml),
        (1, 2, t1.sin() * (l * mf + lc * ml)),
        (1, 4, mf * (cf * f1.cos() + ha * f1.sin())),
        (2, 2, mf * l * l + ml * lc * lc),
        (2, 3, 0.0),
        (2, 4, l * mf * (ha * (t1 - f1).cos() + cf * (t1 - f1).sin())),
        (3, 5, l * mf * (ha * (t2 - f2).cos() + cf * (t2 - f2).sin())),
        (4, 4, mf * (cf * cf + ha * ha)),
        (4, 5, 0.0),
    ];
    for (i, j, v) in oracle {
        assert!(
            (d.mass[i][j] - v).abs() < 1e-14,
            "M[{i}][{j}] = {} but Appendix C gives {v}",
            d.mass[i][j]
        );
    }
}

#[test]
fn gravity_and_bias_match_appendix_c_at_rest() {
    // At q̇ = 0 the bias is the gravity vector G of Appendix C (springs are separate forces).
    let g = geometry();
    let (q, _) = sample_state();
    let pts = point_states(&g, &q, &[0.0; NQ]);
    let d = free_dynamics(&g, &pts);
    let (mh, ml, mf, l, lc, ha, cf, gr) = (1.0, 0.3, 0.1, 1.0, 0.4, 0.03, 0.04, 9.81);
    let expected = [
        0.0,
        gr * (2.0 * mf + mh + 2.0 * ml),
        gr * (l * mf + lc * ml) * q[2].sin(),
        gr * (l * mf + lc * ml) * q[3].sin(),
        cf * gr * mf * q[4].cos() + gr * ha * mf * q[4].sin(),
        cf * gr * mf * q[5].cos() + gr * ha * mf * q[5].sin(),
    ];
    for i in 0..NQ {
        assert!((d.bias[i] - expected[i]).abs() < 1e-12, "G[{i}]");
    }
}

#[test]
fn point_jacobians_match_central_differences() {
    let g = geometry();
    let (q, qd) = sample_state();
    let pts = point_states(&g, &q, &qd);
    let h = 1e-6;
    for i in 0..NQ {
        let mut qp = q;
        let mut qm = q;
        qp[i] += h;
        qm[i] -= h;
        let (pp, pm) = (g.points(&qp), g.points(&qm));
        for k in 0..pp.len() {
            for c in 0..2 {
                let fd = (pp[k][c] - pm[k][c]) / (2.0 * h);
                assert!((fd - pts.jac[k][c][i]).abs() < 1e-8);
            }
        }
    }
    // J̇ q̇ against the second difference of p along q̇.
    let e = 1e-4;
    let qs = |s: f64| -> [f64; NQ] { std::array::from_fn(|i| q[i] + s * qd[i]) };
    let (pp, p0, pm) = (g.points(&qs(e)), g.points(&qs(0.0)), g.points(&qs(-e)));
    for k in 0..pp.len() {
        for c in 0..2 {
            let fd = (pp[k][c] - 2.0 * p0[k][c] + pm[k][c]) / (e * e);
            assert!((fd - pts.jdot_qdot[k][c]).abs() < 1e-5);
        }
    }
}

/// A fixed contact set integrated without events, for energy and drift checks.
struct Fixed {
    g: Geometry,
    act: Actuation<f64>,
    set: ContactSet,
}

impl Fixed {
    fn branches(q: &[f64]) -> [AnkleBranch; 2] {
        [0, 1].map(|i| AnkleBranch::of(q[THETA + i] - q[THETA_F + i]))
    }
    fn energy(&self, y: &[f64; 12]) -> f64 {
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let pts = point_states(&self.g, &q, &qd);
        kinetic_energy(&self.g, &pts)
            + gravity_energy(&self.g, &pts)
            + elastic_energy(&self.act, &q)
    }
}

impl OdeSystem<f64, 12> for Fixed {
    type Error = String;
    fn rhs(&mut self, _t: f64, y: &[f64; 12]) -> Result<[f64; 12], String> {
        let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let ev = evaluate(&self.g, &self.act, &q, &qd, self.set, Self::branches(y))
            .map_err(|e| e.to_string())?;
        let mut d = [0.0; 12];
        d[..NQ].copy_from_slice(&qd);
        d[NQ..].copy_from_slice(&ev.qddot);
        Ok(d)
    }
    fn event_count(&self) -> usize {
        0
    }
    fn events(&mut self, _t: f64, _y: &[f64; 12], _o: &mut [f64]) -> Result<(), String> {
        Ok(())
    }
    fn direction(&self, _i: usize) -> Direction {
        Direction::Either
    }
}

fn conservative() -> Actuation<f64> {
    Actuation {
        k_ft: 0.2,
        ratio: 1.0,
        k_h: 5.0,
        b_a: 0.0,
        tau_hip: 0.0,
    }
}

#[test]
fn energy_is_conserved_without_damping_and_torque() {
    // Free flight (no contacts) and single support on a flat foot, uniform ankle stiffness so the
    // potential is smooth; 0.5 s each.
    let h1 = ContactPoint::heel(Leg::One);
    let t1 = ContactPoint::toe(Leg::One);
    for set in [
        ContactSet::default(),
        ContactSet::default().with(h1).with(t1),
    ] {
        let g = geometry();
        let mut sys = Fixed {
            g: g.clone(),
            act: conservative(),
            set,
        };
        let q: [f64; NQ] = [0.0, 0.1f64.cos() + 0.03, 0.1, -0.2, 0.0, -0.3];
        let qd = if set.is_empty() {
            [0.2, 0.5, -0.5, 1.0, 0.3, 2.0]
        } else {
            // Consistent with a flat foot 1 at the origin: hip velocity from θ̇1.
            let w1 = -0.5;
            [
                1.0 * q[2].cos() * -w1,
                1.0 * q[2].sin() * -w1,
                w1,
                1.0,
                0.0,
                2.0,
            ]
        };
        let y0: [f64; 12] = std::array::from_fn(|i| if i < 6 { q[i] } else { qd[i - 6] });
        let e0 = sys.energy(&y0);
        let settings = ode::Settings {
            rtol: 1e-12,
            atol: 1e-13,
            ..Default::default()
        };
        let out = ode::integrate(&mut sys, 0.0, y0, 0.5, &settings, None).unwrap();
        let e1 = sys.energy(&out.y);
        assert!(
            ((e1 - e0) / e0).abs() < 1e-9,
            "energy drift {} in {:?}",
            (e1 - e0) / e0,
            set
        );
        if !set.is_empty() {
            // Constraint drift of the flat foot: heel and toe stay on the ground.
            let qe: [f64; NQ] = std::array::from_fn(|i| out.y[i]);
            let p = g.points(&qe);
            for c in [h1, t1] {
                assert!(
                    p[point_index(c)][1].abs() < 1e-9,
                    "drift {}",
                    p[point_index(c)][1]
                );
            }
        }
    }
}

#[test]
fn plastic_impact_stops_the_landing_point_and_impulses_are_compressive() {
    let g = geometry();
    // Foot 1 flat at the origin, heel 2 landing ahead with the walker moving forward.
    let q = {
        let t1: f64 = -0.2;
        let yh = t1.cos() + 0.03;
        let t2: f64 = 0.2;
        // Place foot 2 so that its heel is at the ground: choose θf2 from geometry.
        let mut q = [0.0, yh, t1, t2, 0.0, 0.0];
        let p = g.points(&q);
        let heel2 = p[point_index(ContactPoint::heel(Leg::Two))][1];
        q[1] -= heel2; // lower the hip so heel 2 touches; foot 1 then penetrates slightly
        q
    };
    let qd = [0.5, -0.2, -0.6, 0.3, 0.0, 0.5];
    let before = ContactSet::default();
    let striker = ContactPoint::heel(Leg::Two);
    let imp = impact(&g, &q, &qd, before, striker).unwrap();
    assert!(imp.contacts.contains(striker));
    let pts = point_states(&g, &q, &imp.qdot);
    for p in imp.contacts.points() {
        let k = point_index(p);
        assert!(pts.vel[k][0].abs() < 1e-12 && pts.vel[k][1].abs() < 1e-12);
        assert!(imp.normal_impulse[p.index()] >= 0.0);
    }
    assert!(imp.energy_loss > 0.0);
}
