//! The Gravity-Compensated Inverted Pendulum Model (GCIPM, Fig. 2.3) and the framework
//! equations (Eq. 2.20) derived from it.
//!
//! Three point masses: `M` at the hip `G_1 = (X, Z_hip(X))`, `m` at the swing ankle
//! `G_2 = (x, z_ankle(x))` and `m` at the stance ankle `G_3 = 0` (the origin). The hip and
//! ankle heights follow their [paths](super::paths), so the model has two coordinates, `X` and
//! `x`. The two framework residuals, in the sign convention of Appendix B, are
//!
//! * postural balance (Eq. 2.16): the moment about the ZMP `(X_zmp, 0)` of the inertial forces
//!   equals that of gravity,
//!   `r_1 = Σ_i m_i [(x_i − X_zmp)(z̈_i + g) − z_i ẍ_i]`, zero on a balanced motion;
//! * centroidal angular momentum (Eq. 2.18): `r_2 = Σ_i m_i [(z_i − Z_G) ẍ_i − (x_i − X_G) z̈_i]
//!   − Ḣ_Gy` about the GCIPM's centre of mass `G`, with moments about +y
//!   (`(r × F)_y = r_z F_x − r_x F_z`, the five-link model's convention).
//!
//! Both are affine in the accelerations `(Ẍ, ẍ)` and quadratic in the velocities, so
//! `r = M* (Ẍ, ẍ) + C* (Ẋ², ẋ²) + G*` (Eq. 2.20). [`FrameworkMatrices::at`] obtains `M*`,
//! `C*` and `G*` by automatic differentiation of the residuals (whose point-mass
//! accelerations are themselves second-order dual numbers of the paths); Appendix B's
//! printed entries are test oracles (four of them are misprinted, see the tests).

use super::paths::{AnklePath, HipPath};
use crate::mechanics::Square;
use crate::models::five_link::FiveLink;
use num_dual::{Dual, Dual2};
use stride_solvers::Real;

/// The GCIPM's masses and gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gcipm {
    /// `M`, the trunk and hip mass at the hip \[kg\] (the five-link torso `m_3`).
    pub hip_mass: f64,
    /// `m` of the swing leg at its ankle \[kg\] (`m_4 + m_5`).
    pub swing_leg_mass: f64,
    /// `m` of the stance leg at the stance ankle \[kg\] (`m_1 + m_2`).
    pub stance_leg_mass: f64,
    /// `g` \[m/s²\].
    pub gravity: f64,
}

/// The two paths the GCIPM's masses move on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paths {
    /// `Z_hip(X)`.
    pub hip: HipPath,
    /// `z_ankle(x)`.
    pub ankle: AnklePath,
}

/// Position, velocity and acceleration of one coordinate.
pub type Jet<S> = [S; 3];

/// `M*`, `C*` and `G*` of Eq. 2.20 at one state: `r = M* a + C* v² + G*` with
/// `a = (Ẍ, ẍ)` and `v² = (Ẋ², ẋ²)`; row 1 is the balance residual, row 2 the momentum one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameworkMatrices<S> {
    /// `M*` \[kg·m\].
    pub m: [[S; 2]; 2],
    /// `C*` \[kg\].
    pub c: [[S; 2]; 2],
    /// `G*` \[N·m\].
    pub g: [S; 2],
}

impl Gcipm {
    /// The GCIPM of a five-link biped: the torso's mass at the hip, each leg's mass at its
    /// ankle (Fig. 2.3: "`M` is the mass of the trunk and the hip, `m` the mass of each leg").
    pub fn of(model: &FiveLink) -> Self {
        let m = &model.mass;
        Self {
            hip_mass: m[2],
            swing_leg_mass: m[3] + m[4],
            stance_leg_mass: m[0] + m[1],
            gravity: model.gravity,
        }
    }

    /// Masses of `G_1` (hip), `G_2` (swing ankle), `G_3` (stance ankle) \[kg\].
    fn masses(&self) -> [f64; 3] {
        [self.hip_mass, self.swing_leg_mass, self.stance_leg_mass]
    }

    /// Positions of the three masses for coordinates `X` and `x` \[m\].
    pub fn points<S: Real>(&self, paths: &Paths, hip_x: S, ankle_x: S) -> [[S; 2]; 3] {
        let zero = S::from(0.0);
        [
            [hip_x, paths.hip.height(hip_x)],
            [ankle_x, paths.ankle.height(ankle_x)],
            [zero, zero],
        ]
    }

    /// Positions and accelerations of the three masses: the paths are evaluated on
    /// second-order dual numbers `(s, ṡ, s̈)`, whose second part is the time acceleration.
    fn point_jets<S: Real>(
        &self,
        paths: &Paths,
        hip: &Jet<S>,
        ankle: &Jet<S>,
    ) -> ([[S; 2]; 3], [[S; 2]; 3]) {
        let jet = |j: &Jet<S>| Dual2::<S>::new(j[0], j[1], j[2]);
        let p = self.points(paths, jet(hip), jet(ankle));
        (
            std::array::from_fn(|i| [p[i][0].re, p[i][1].re]),
            std::array::from_fn(|i| [p[i][0].v2, p[i][1].v2]),
        )
    }

    /// Centre of mass `G = (X_G, Z_G)` of the three masses \[m\].
    pub fn centre_of_mass<S: Real>(&self, positions: &[[S; 2]; 3]) -> [S; 2] {
        let total: f64 = self.masses().iter().sum();
        let mut g = [S::from(0.0); 2];
        for (p, m) in positions.iter().zip(self.masses()) {
            for c in 0..2 {
                g[c] += p[c] * (m / total);
            }
        }
        g
    }

    /// The framework residuals `(r_1, r_2)` (module documentation) of the motion `hip`,
    /// `ankle` (jets of `X` and `x`) for ZMP `zmp` \[m\] and momentum rate `hdot` \[N·m\].
    pub fn residuals<S: Real>(
        &self,
        paths: &Paths,
        hip: &Jet<S>,
        ankle: &Jet<S>,
        zmp: S,
        hdot: S,
    ) -> [S; 2] {
        let (pos, acc) = self.point_jets(paths, hip, ankle);
        let com = self.centre_of_mass(&pos);
        let zero = S::from(0.0);
        let (mut balance, mut momentum) = (zero, zero);
        for ((p, a), m) in pos.iter().zip(&acc).zip(self.masses()) {
            balance += ((p[0] - zmp) * (a[1] + self.gravity) - p[1] * a[0]) * m;
            momentum += ((p[1] - com[1]) * a[0] - (p[0] - com[0]) * a[1]) * m;
        }
        [balance, momentum - hdot]
    }

    /// The accelerations `(Ẍ, ẍ)` at positions `(X, x)` and velocities `(Ẋ, ẋ)` that make both
    /// residuals vanish, `None` where `M*` is singular. The residuals are affine in the
    /// accelerations, so `M*`'s columns are exact differences of residuals at unit
    /// accelerations (three residual evaluations, the cheap path of the BVP's right-hand side;
    /// [`FrameworkMatrices`] gives the same by AD).
    pub fn accelerations<S: Real>(
        &self,
        paths: &Paths,
        positions: [S; 2],
        velocities: [S; 2],
        zmp: S,
        hdot: S,
    ) -> Option<[S; 2]> {
        let (zero, one) = (S::from(0.0), S::from(1.0));
        let r = |a: [S; 2]| {
            self.residuals(
                paths,
                &[positions[0], velocities[0], a[0]],
                &[positions[1], velocities[1], a[1]],
                zmp,
                hdot,
            )
        };
        let r0 = r([zero, zero]);
        let (c0, c1) = (r([one, zero]), r([zero, one]));
        let m = [
            [c0[0] - r0[0], c1[0] - r0[0]],
            [c0[1] - r0[1], c1[1] - r0[1]],
        ];
        solve_2x2(&m, [-r0[0], -r0[1]])
    }

    /// The ZMP `X_zmp` \[m\] and momentum rate `Ḣ_Gy` \[N·m\] of the GCIPM in the motion
    /// `hip`, `ankle`: the values that make both residuals vanish (both are affine in them).
    pub fn zmp_and_momentum_rate(
        &self,
        paths: &Paths,
        hip: &Jet<f64>,
        ankle: &Jet<f64>,
    ) -> [f64; 2] {
        let at_zero = self.residuals(paths, hip, ankle, 0.0, 0.0);
        let seeded = self.residuals(
            paths,
            &hip.map(Dual::from_re),
            &ankle.map(Dual::from_re),
            Dual::from_re(0.0).derivative(),
            Dual::from_re(0.0),
        );
        [-at_zero[0] / seeded[0].eps, at_zero[1]]
    }
}

impl<S: Real> FrameworkMatrices<S> {
    /// `M*`, `C*`, `G*` at positions `X`, `x` for ZMP `zmp` and momentum rate `hdot`, by
    /// forward-mode AD of [`Gcipm::residuals`]: `M*` columns are first derivatives in the
    /// accelerations, `C*` entries half the second derivatives in the velocities (the
    /// residuals have no velocity cross terms: each mass moves with one coordinate), and `G*`
    /// is the residual at rest.
    pub fn at(gcipm: &Gcipm, paths: &Paths, hip_x: S, ankle_x: S, zmp: S, hdot: S) -> Self {
        let zero = S::from(0.0);
        let g = gcipm.residuals(
            paths,
            &[hip_x, zero, zero],
            &[ankle_x, zero, zero],
            zmp,
            hdot,
        );
        // Each coordinate's acceleration seeded in a first-order dual number, its velocity in a
        // second-order one; everything else constant.
        let d = |which: usize| {
            seeded(
                gcipm,
                paths,
                [hip_x, ankle_x],
                [zmp, hdot],
                Dual::<S>::from_re,
                which,
                2,
            )
            .map(|r| r.eps)
        };
        let dd = |which: usize| {
            seeded(
                gcipm,
                paths,
                [hip_x, ankle_x],
                [zmp, hdot],
                Dual2::<S>::from_re,
                which,
                1,
            )
            .map(|r| r.v2 * 0.5)
        };
        let (m0, m1) = (d(0), d(1));
        let (c0, c1) = (dd(0), dd(1));
        Self {
            m: [[m0[0], m1[0]], [m0[1], m1[1]]],
            c: [[c0[0], c1[0]], [c0[1], c1[1]]],
            g,
        }
    }

    /// The accelerations `(Ẍ, ẍ) = −M*⁻¹ (C* v² + G*)` at velocities `(Ẋ, ẋ)` that make both
    /// residuals vanish; `None` where `M*` is singular.
    pub fn accelerations(&self, velocities: [S; 2]) -> Option<[S; 2]> {
        let rhs: [S; 2] = std::array::from_fn(|i| {
            -(self.c[i][0] * velocities[0] * velocities[0]
                + self.c[i][1] * velocities[1] * velocities[1]
                + self.g[i])
        });
        solve_2x2(&self.m, rhs)
    }
}

/// The residuals at positions `inputs`, zero velocities and accelerations, lifted into the
/// dual type `D` with a unit seed on slot `slot` (1 velocity, 2 acceleration) of coordinate
/// `which` (0 hip, 1 swing ankle).
fn seeded<S: Real, D: Real + Seed>(
    gcipm: &Gcipm,
    paths: &Paths,
    inputs: [S; 2],
    profiles: [S; 2],
    lift: impl Fn(S) -> D,
    which: usize,
    slot: usize,
) -> [D; 2] {
    let zero = S::from(0.0);
    let jet = |k: usize| {
        let mut j = [lift(inputs[k]), lift(zero), lift(zero)];
        if k == which {
            j[slot] = D::unit(lift(zero));
        }
        j
    };
    gcipm.residuals(
        paths,
        &jet(0),
        &jet(1),
        lift(profiles[0]),
        lift(profiles[1]),
    )
}

/// A dual number type whose first derivative part can be seeded with 1.
trait Seed {
    /// `x` with its first derivative part set to 1.
    fn unit(x: Self) -> Self;
}

impl<S: Real> Seed for Dual<S> {
    fn unit(x: Self) -> Self {
        x.derivative()
    }
}

impl<S: Real> Seed for Dual2<S> {
    fn unit(x: Self) -> Self {
        x.derivative()
    }
}

/// `m x = rhs` by [`Square::lu_solve`], `None` if `m` is singular.
fn solve_2x2<S: Real>(m: &[[S; 2]; 2], mut rhs: [S; 2]) -> Option<[S; 2]> {
    Square::<S, 2> { n: 2, a: *m }.lu_solve(&mut rhs).ok()?;
    Some(rhs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Gcipm, Paths) {
        let gcipm = Gcipm::of(&FiveLink::default());
        let paths = Paths {
            hip: HipPath::new(0.15, 0.65, 1.0, 1.5).unwrap(),
            ankle: AnklePath::new(0.15, 0.1, 1.0, 0.0).unwrap(),
        };
        (gcipm, paths)
    }

    /// The residuals equal `M* a + C* v² + G*` at an arbitrary state (the decomposition is
    /// exact, so no velocity cross terms were lost).
    #[test]
    fn matrices_reassemble_the_residuals() {
        let (gcipm, paths) = setup();
        let (hip, ankle): ([f64; 3], [f64; 3]) = ([0.02, 0.07, -0.3], [-0.05, 0.21, 0.9]);
        let (zmp, hdot): (f64, f64) = (0.03, -0.02);
        let r = gcipm.residuals(&paths, &hip, &ankle, zmp, hdot);
        let f = FrameworkMatrices::at(&gcipm, &paths, hip[0], ankle[0], zmp, hdot);
        for i in 0..2 {
            let assembled = f.m[i][0] * hip[2]
                + f.m[i][1] * ankle[2]
                + f.c[i][0] * hip[1] * hip[1]
                + f.c[i][1] * ankle[1] * ankle[1]
                + f.g[i];
            assert!(
                (assembled - r[i]).abs() < 1e-13,
                "row {i}: {assembled} vs {}",
                r[i]
            );
        }
        let a = f.accelerations([hip[1], ankle[1]]).unwrap();
        let b = gcipm
            .accelerations(&paths, [hip[0], ankle[0]], [hip[1], ankle[1]], zmp, hdot)
            .unwrap();
        assert!(
            (a[0] - b[0]).abs() < 1e-10 && (a[1] - b[1]).abs() < 1e-10,
            "{a:?} vs {b:?}"
        );
        let r = gcipm.residuals(
            &paths,
            &[hip[0], hip[1], a[0]],
            &[ankle[0], ankle[1], a[1]],
            zmp,
            hdot,
        );
        assert!(r[0].abs() < 1e-12 && r[1].abs() < 1e-12, "{r:?}");
    }

    /// Appendix B's M*, C*, G* with its misprints corrected, as an independent closed form:
    /// * `M*_12` prints the hip's `A` for the ankle's `A'`;
    /// * `M*_21` drops the `+ C` of the hip slope `3AX² + 2BX + C`;
    /// * `C*_21` prints `(X − X_G) M (3AX + 2B + C) Ẋ`; the derivation gives
    ///   `−(X − X_G) M (6AX + 2B)`, the curvature as in `C*_11`;
    /// * `C*_22` lacks the minus sign that `M*_22`'s first term carries.
    ///
    /// Each corrected entry is then checked to differ from the printed one.
    #[test]
    fn matrices_match_appendix_b_corrected() {
        let (gcipm, paths) = setup();
        let (big_m, m, g) = (gcipm.hip_mass, gcipm.swing_leg_mass, gcipm.gravity);
        let [_, c, b, a] = paths.hip.coefficients;
        let [_, d_, c_, b_, a_] = paths.ankle.coefficients;
        let (x_hip, x_ank, zmp, hdot) = (0.031, -0.082, 0.02, 0.05);
        let (z_hip, z_ank) = (paths.hip.height(x_hip), paths.ankle.height(x_ank));
        let pos = gcipm.points(&paths, x_hip, x_ank);
        let [xg, zg] = gcipm.centre_of_mass(&pos);
        let hip_slope = 3.0 * a * x_hip * x_hip + 2.0 * b * x_hip + c;
        let ank_slope = 4.0 * a_ * x_ank.powi(3) + 3.0 * b_ * x_ank * x_ank + 2.0 * c_ * x_ank + d_;
        let hip_curv = 6.0 * a * x_hip + 2.0 * b;
        let ank_curv = 12.0 * a_ * x_ank * x_ank + 6.0 * b_ * x_ank + 2.0 * c_;
        let thesis = FrameworkMatrices {
            m: [
                [
                    (x_hip - zmp) * big_m * hip_slope - big_m * z_hip,
                    (x_ank - zmp) * m * ank_slope - m * z_ank,
                ],
                [
                    -(x_hip - xg) * big_m * hip_slope + (z_hip - zg) * big_m,
                    -(x_ank - xg) * m * ank_slope + (z_ank - zg) * m,
                ],
            ],
            c: [
                [
                    (x_hip - zmp) * big_m * hip_curv,
                    (x_ank - zmp) * m * ank_curv,
                ],
                [
                    -(x_hip - xg) * big_m * hip_curv,
                    -(x_ank - xg) * m * ank_curv,
                ],
            ],
            g: [
                big_m * g * (x_hip - zmp) + m * g * (x_ank - zmp) - m * g * zmp,
                -hdot,
            ],
        };
        let ours = FrameworkMatrices::at(&gcipm, &paths, x_hip, x_ank, zmp, hdot);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12 * b.abs().max(1.0);
        for i in 0..2 {
            for j in 0..2 {
                assert!(close(ours.m[i][j], thesis.m[i][j]), "M*_{}{}", i + 1, j + 1);
                assert!(close(ours.c[i][j], thesis.c[i][j]), "C*_{}{}", i + 1, j + 1);
            }
            assert!(close(ours.g[i], thesis.g[i]), "G*_{}1", i + 1);
        }
        // The printed entries differ from the derivation (so the corrections matter here).
        let printed_m12 = (x_ank - zmp)
            * m
            * (4.0 * a * x_ank.powi(3) + 3.0 * b_ * x_ank * x_ank + 2.0 * c_ * x_ank + d_)
            - m * z_ank;
        let printed_m21 = -(x_hip - xg) * big_m * (3.0 * a * x_hip * x_hip + 2.0 * b * x_hip)
            + (z_hip - zg) * big_m;
        let printed_c22 = (x_ank - xg) * m * ank_curv;
        for (name, printed, derived) in [
            ("M*_12", printed_m12, ours.m[0][1]),
            ("M*_21", printed_m21, ours.m[1][0]),
            ("C*_22", printed_c22, ours.c[1][1]),
        ] {
            assert!(
                (printed - derived).abs() > 1e-4,
                "{name}: the misprint would not show"
            );
        }
    }

    #[test]
    fn zmp_and_momentum_rate_zero_the_residuals() {
        let (gcipm, paths) = setup();
        let (hip, ankle): ([f64; 3], [f64; 3]) = ([0.01, 0.05, 0.4], [0.1, -0.2, -1.1]);
        let [zmp, hdot] = gcipm.zmp_and_momentum_rate(&paths, &hip, &ankle);
        let r = gcipm.residuals(&paths, &hip, &ankle, zmp, hdot);
        assert!(r[0].abs() < 1e-12 && r[1].abs() < 1e-12, "{r:?}");
        // At rest with the hip over the stance ankle the ZMP is the static centre of pressure.
        let rest = gcipm.zmp_and_momentum_rate(&paths, &[0.0, 0.0, 0.0], &[0.1, 0.0, 0.0]);
        let total = gcipm.hip_mass + gcipm.swing_leg_mass + gcipm.stance_leg_mass;
        assert!((rest[0] - 0.1 * gcipm.swing_leg_mass / total).abs() < 1e-12);
    }
}
