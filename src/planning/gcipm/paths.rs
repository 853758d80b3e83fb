//! The hip and swing-ankle paths of the framework (Secs. 2.2.2–2.2.3): the hip height as a
//! cubic in the hip's horizontal position (Eq. 2.11), the swing-ankle height as a quartic in
//! the ankle's horizontal position (Eq. 2.13).
//!
//! The coefficients are derived here from the conditions the thesis states, not transcribed
//! from Eqs. 2.12 and 2.14 (which are test oracles; Eq. 2.14's `D'` is misprinted):
//! * hip, on `X ∈ [−S_L/2, S_L/2]`: `Z(∓S_L/2) = Z_hip*` and slopes `Z'(∓S_L/2) = Ż/Ẋ` at
//!   `t = 0` and `t = T⁻`, so the hip's velocity points along its path at both ends;
//! * swing ankle, on `x ∈ [−S_L, S_L]`: `z(∓S_L) = 0`, `z(0) = H_m` (the clearance at the
//!   middle of the step, Sec. 2.2.3) and slopes `ż/ẋ` at both ends.
//!
//! Units: metres; slopes are dimensionless.

use stride_solvers::Real;

/// A polynomial `Σ_k c_k s^k` in a horizontal position `s` \[m\], giving a height \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path<const K: usize> {
    /// Coefficients `c_0 … c_{K−1}` (ascending powers).
    pub coefficients: [f64; K],
}

/// The hip path `Z_hip = A X³ + B X² + C X + D` (Eq. 2.11).
pub type HipPath = Path<4>;
/// The swing-ankle path `z = A' x⁴ + B' x³ + C' x² + D' x + E'` (Eq. 2.13).
pub type AnklePath = Path<5>;

impl<const K: usize> Path<K> {
    /// Height at `s`, generic over the scalar (so a second-order dual number carrying
    /// `(s, ṡ, s̈)` returns `(z, ż, z̈)`).
    pub fn height<S: Real>(&self, s: S) -> S {
        self.coefficients
            .iter()
            .rev()
            .fold(S::from(0.0), |acc, &c| acc * s + c)
    }

    /// Slope `dz/ds` at `s`.
    pub fn slope(&self, s: f64) -> f64 {
        (1..K)
            .rev()
            .fold(0.0, |acc, k| acc * s + self.coefficients[k] * k as f64)
    }

    /// The polynomial through the value conditions `(s, z)` and slope conditions `(s, z')`
    /// (together `K` of them); `None` if they do not determine it.
    fn through(values: &[(f64, f64)], slopes: &[(f64, f64)]) -> Option<Self> {
        let mut a = nalgebra::DMatrix::<f64>::zeros(K, K);
        let mut b = nalgebra::DVector::<f64>::zeros(K);
        for (r, &(s, z)) in values.iter().enumerate() {
            for k in 0..K {
                a[(r, k)] = s.powi(k as i32);
            }
            b[r] = z;
        }
        for (i, &(s, dz)) in slopes.iter().enumerate() {
            let r = values.len() + i;
            for k in 1..K {
                a[(r, k)] = k as f64 * s.powi(k as i32 - 1);
            }
            b[r] = dz;
        }
        let c = a.lu().solve(&b)?;
        Some(Self {
            coefficients: std::array::from_fn(|k| c[k]),
        })
    }
}

impl HipPath {
    /// The cubic with `Z(∓S_L/2) = Z_hip*` and slopes `slope_start`, `slope_end` there.
    pub fn new(
        step_length: f64,
        hip_height: f64,
        slope_start: f64,
        slope_end: f64,
    ) -> Option<Self> {
        let w = step_length / 2.0;
        Self::through(
            &[(-w, hip_height), (w, hip_height)],
            &[(-w, slope_start), (w, slope_end)],
        )
    }
}

impl AnklePath {
    /// The quartic with `z(∓S_L) = 0`, `z(0) = H_m` and slopes `slope_start`, `slope_end` at
    /// `∓S_L`.
    pub fn new(step_length: f64, clearance: f64, slope_start: f64, slope_end: f64) -> Option<Self> {
        let s = step_length;
        Self::through(
            &[(-s, 0.0), (0.0, clearance), (s, 0.0)],
            &[(-s, slope_start), (s, slope_end)],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S_L: f64 = 0.15;

    #[test]
    fn hip_cubic_meets_its_conditions_and_eq_2_12() {
        let (z, s0, s1) = (0.65, 1.0, 1.5);
        let p = HipPath::new(S_L, z, s0, s1).unwrap();
        let w = S_L / 2.0;
        for (x, want) in [(-w, z), (w, z)] {
            assert!((p.height(x) - want).abs() < 1e-14);
        }
        assert!((p.slope(-w) - s0).abs() < 1e-12 && (p.slope(w) - s1).abs() < 1e-12);
        // Eq. 2.12 as printed (with Z(0) = Z(T⁻) = z), an independent closed form.
        let [d, c, b, a] = p.coefficients;
        let a_thesis =
            2.0 * z / S_L.powi(3) - 2.0 * z / S_L.powi(3) + s1 / S_L.powi(2) + s0 / S_L.powi(2);
        let b_thesis = s1 / (2.0 * S_L) - s0 / (2.0 * S_L);
        let c_thesis = 1.5 * z / S_L - 1.5 * z / S_L - s1 / 4.0 - s0 / 4.0;
        let d_thesis = z / 2.0 + z / 2.0 - S_L * s1 / 8.0 + S_L * s0 / 8.0;
        for (ours, thesis) in [(a, a_thesis), (b, b_thesis), (c, c_thesis), (d, d_thesis)] {
            assert!(
                (ours - thesis).abs() < 1e-9 * thesis.abs().max(1.0),
                "{ours} vs {thesis}"
            );
        }
    }

    #[test]
    fn ankle_quartic_meets_its_conditions_and_eq_2_14_except_the_misprinted_d() {
        let (h, s0, s1) = (0.1, 1.0, -0.4);
        let p = AnklePath::new(S_L, h, s0, s1).unwrap();
        for (x, want) in [(-S_L, 0.0), (0.0, h), (S_L, 0.0)] {
            assert!((p.height(x) - want).abs() < 1e-14);
        }
        assert!((p.slope(-S_L) - s0).abs() < 1e-12 && (p.slope(S_L) - s1).abs() < 1e-12);
        let [e, d, c, b, a] = p.coefficients;
        let s = S_L;
        let a_thesis = h / s.powi(4) + s1 / (4.0 * s.powi(3)) - s0 / (4.0 * s.powi(3));
        let b_thesis = s1 / (4.0 * s * s) + s0 / (4.0 * s * s);
        let c_thesis = s0 / (4.0 * s) - s1 / (4.0 * s) - 2.0 * h / (s * s);
        for (ours, thesis) in [(a, a_thesis), (b, b_thesis), (c, c_thesis), (e, h)] {
            assert!(
                (ours - thesis).abs() < 1e-9 * thesis.abs().max(1.0),
                "{ours} vs {thesis}"
            );
        }
        // Eq. 2.14 prints D' = ż/4ẋ|_{T⁻} − ż/4ẋ|_0; the conditions give −(σ_0 + σ_1)/4.
        assert!((d + (s0 + s1) / 4.0).abs() < 1e-12);
        let d_printed = s1 / 4.0 - s0 / 4.0;
        assert!(
            (d - d_printed).abs() > 0.1,
            "the misprint would be invisible"
        );
    }

    #[test]
    fn dual_heights_carry_path_velocity_and_acceleration() {
        use num_dual::Dual2_64;
        let p = AnklePath::new(S_L, 0.1, 0.8, -0.3).unwrap();
        let (x, xd, xdd) = (0.05, 0.3, -1.2);
        let z = p.height(Dual2_64::new(x, xd, xdd));
        let eps = 1e-5;
        let d1 = (p.height(x + eps) - p.height(x - eps)) / (2.0 * eps);
        let d2 = (p.height(x + eps) - 2.0 * p.height(x) + p.height(x - eps)) / (eps * eps);
        assert!((z.v1 - d1 * xd).abs() < 1e-8);
        assert!((z.v2 - (d2 * xd * xd + d1 * xdd)).abs() < 1e-5);
        assert!((d1 - p.slope(x)).abs() < 1e-8);
    }
}
