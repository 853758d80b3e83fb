//! Butcher tableaux of explicit embedded Runge–Kutta pairs with continuous extension, in the one
//! form that the driver in [`crate::ode`] reads: [`Tableau`].
//!
//! Stage indices are 0-based: index `i` is stage `i + 1` of the papers. The `K` stages of a
//! tableau are laid out as
//! * `0 .. fsal`: the stages of the step; stage 0 is `f(t, y)`, the previous step's last stage;
//! * `fsal`: the derivative `f(t + h, y1)` at the new state `y1 = y + h·Σ_j b_j k_j`, whose `a`
//!   row therefore holds the weights `b` and whose node is 1 (first same as last: it is the
//!   next step's stage 0);
//! * `fsal + 1 .. K`: extra stages of the continuous extension, evaluated only for steps whose
//!   dense output is used.
//!
//! Coefficients are stored sparsely, without their structural zeros: a [`Row`] lists the nonzero
//! `(j, a_ij)` in ascending `j`, which is also the order in which the driver sums them.

/// Nonzero coefficients `(j, w_j)` of one weighted sum over stages, ascending in the stage index
/// `j` (the summation order); empty only for stage 0's row of [`Tableau::a`].
pub(crate) type Row = &'static [(usize, f64)];

/// How the local error of a step is estimated from its stages.
///
/// The norms are Hairer's: with `sc_i = atol + rtol·max(|y_i|, |y1_i|)` on real parts and `N`
/// state components.
pub(crate) enum ErrorEstimate {
    /// One embedded solution (`dopri5`): `e_i = h·Σ_j e_j k_j[i]` with the weights `e = b − b̂`,
    /// and `err = sqrt(Σ_i (e_i/sc_i)² / N)`.
    Single(Row),
    /// The 5th- and 3rd-order estimates of `dop853.f` combined: `e5_i = Σ_j er_j k_j[i]`
    /// (`er = b − b̂₅`), `e3_i = Σ_j b_j k_j[i] − Σ_j bhh_j k_j[i]` (the second sum subtracted
    /// term by term, `bhh` = 3rd-order weights), and with `E5 = Σ_i (e5_i/sc_i)²`,
    /// `E3 = Σ_i (e3_i/sc_i)²`: `err = h·E5 / sqrt(N·(E5 + 0.01·E3))` (denominator 1 if it is 0).
    Combined {
        /// Weights `er` of the 5th-order estimate.
        er: Row,
        /// 3rd-order embedded weights `bhh`.
        bhh: Row,
    },
}

impl ErrorEstimate {
    /// Whether the estimate reads stage `j` (then that stage is needed before the error test).
    pub(crate) fn uses(&self, j: usize) -> bool {
        let used = |row: Row| row.iter().any(|&(i, _)| i == j);
        match self {
            Self::Single(e) => used(e),
            Self::Combined { er, bhh } => used(er) || used(bhh),
        }
    }
}

/// An explicit embedded Runge–Kutta pair with FSAL and continuous extension, `K` stages in all
/// (layout in the [module docs](self)).
pub(crate) struct Tableau<const K: usize> {
    /// Nodes `c_i`: stage `i` is evaluated at `t + c_i·h` (`c_0 = 0`, `c_fsal = 1`).
    pub(crate) c: [f64; K],
    /// Strictly lower-triangular coupling `a_ij` of stage `i` to the stages `j < i`, one sparse
    /// row a stage (row 0 is empty); row `fsal` holds the weights `b` of the propagated solution.
    pub(crate) a: [Row; K],
    /// Index of the FSAL stage, equal to the number of stages of the step before it.
    pub(crate) fsal: usize,
    /// Local error estimate.
    pub(crate) error: ErrorEstimate,
    /// Rows `d_r` of the continuous extension beyond its first four coefficients: coefficient
    /// `4 + r` of the interpolant is `h·Σ_j d_rj k_j` (see [`crate::ode::Segment`]).
    pub(crate) dense: &'static [Row],
    /// Exponent of the error norm in the step-size factor, `1/(q + 1)` for an error estimate of
    /// order `q`.
    pub(crate) expo: f64,
    /// Lower bound of the step-size factor after an accepted step (dimensionless).
    pub(crate) fac_min: f64,
    /// Upper bound of the step-size factor after an accepted step (dimensionless).
    pub(crate) fac_max: f64,
    /// Exponent of Hairer's initial-step heuristic, `1/p` for a method of order `p`.
    pub(crate) hinit_expo: f64,
}

impl<const K: usize> Tableau<K> {
    /// The weights `b` of the propagated solution (the FSAL stage's `a` row).
    pub(crate) fn b(&self) -> Row {
        self.a[self.fsal]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Σ_j w_j c_j^(k−1)` over a row.
    fn moment<const K: usize>(t: &Tableau<K>, row: Row, k: i32) -> f64 {
        row.iter().map(|&(j, w)| w * t.c[j].powi(k - 1)).sum()
    }

    /// Structure and order conditions shared by both pairs: explicit sparse rows, row sums equal
    /// to the nodes, quadrature conditions of `b` to order `p`, of the embedded solution to order
    /// `q` (error weights vanish on them), and room in a `Segment` for the dense output.
    fn check<const K: usize>(t: &Tableau<K>, p: i32, q: i32) {
        assert!(t.a[0].is_empty() && t.c[0] == 0.0 && t.c[t.fsal] == 1.0);
        assert!(4 + t.dense.len() <= crate::ode::MAX_COEF);
        for (i, row) in t.a.iter().enumerate().skip(1) {
            assert!(!row.is_empty(), "row {i} empty");
            assert!(row.windows(2).all(|w| w[0].0 < w[1].0), "row {i} unsorted");
            assert!(row.iter().all(|&(j, a)| j < i && a != 0.0), "row {i}");
            let sum: f64 = row.iter().map(|&(_, a)| a).sum();
            assert!((sum - t.c[i]).abs() < 1e-14, "row {i}: {sum} vs {}", t.c[i]);
        }
        for k in 1..=p {
            let m = moment(t, t.b(), k);
            assert!((m - 1.0 / f64::from(k)).abs() < 1e-14, "order {k}: {m}");
        }
        let zero_to_q = |row: Row| {
            for k in 1..=q {
                let m = moment(t, row, k);
                assert!(m.abs() < 1e-14, "error weights, order {k}: {m}");
            }
        };
        match t.error {
            ErrorEstimate::Single(e) => zero_to_q(e),
            ErrorEstimate::Combined { er, bhh } => {
                zero_to_q(er);
                // The 3rd-order weights satisfy the quadrature conditions to order 3, and the
                // 5th-order embedded solution b − er not to order 6.
                for k in 1..=3 {
                    let m = moment(t, bhh, k);
                    assert!((m - 1.0 / f64::from(k)).abs() < 1e-15, "bhh order {k}: {m}");
                }
                assert!(moment(t, er, 6).abs() > 1e-6);
            }
        }
        for row in t.dense {
            assert!(row.iter().all(|&(j, _)| j < K) && row.windows(2).all(|w| w[0].0 < w[1].0));
        }
    }

    #[test]
    fn dopri5_tableau_is_consistent() {
        let t = &crate::dopri5::TABLEAU;
        check(t, 5, 4);
        assert!(t.error.uses(t.fsal));
    }

    #[test]
    fn dop853_tableau_is_consistent() {
        let t = &crate::dop853::TABLEAU;
        check(t, 8, 5);
        assert!(!t.error.uses(t.fsal));
    }
}
