//! Tableau of Dormand & Prince's explicit Runge–Kutta pair of order 5(4) with its 4th-order
//! continuous extension, as in Hairer & Wanner's `dopri5.f` (Hairer, Nørsett & Wanner, *Solving
//! Ordinary Differential Equations I*, 2nd ed., §II.5 and §II.6).
//!
//! Stages 1–6 form the step, stage 7 is the derivative at the new state (FSAL, the next step's
//! stage 1, also read by the error estimate); there are no extra dense-output stages. Layout and
//! indexing as in [`crate::tableau`] (0-based: index `i` is stage `i + 1`).
//!
//! Used by [`crate::ode`]; the integrator itself lives there.

use crate::tableau::{ErrorEstimate, Tableau};

/// The DOPRI5 pair: 7 stages, error estimate of order 4, step factor `0.9·err^(−1/5)` in
/// [0.2, 10].
pub(crate) const TABLEAU: Tableau<7> = Tableau {
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: [
        &[],
        &[(0, 1.0 / 5.0)],
        &[(0, 3.0 / 40.0), (1, 9.0 / 40.0)],
        &[(0, 44.0 / 45.0), (1, -56.0 / 15.0), (2, 32.0 / 9.0)],
        &[
            (0, 19372.0 / 6561.0),
            (1, -25360.0 / 2187.0),
            (2, 64448.0 / 6561.0),
            (3, -212.0 / 729.0),
        ],
        &[
            (0, 9017.0 / 3168.0),
            (1, -355.0 / 33.0),
            (2, 46732.0 / 5247.0),
            (3, 49.0 / 176.0),
            (4, -5103.0 / 18656.0),
        ],
        // b: 5th-order weights.
        &[
            (0, 35.0 / 384.0),
            (2, 500.0 / 1113.0),
            (3, 125.0 / 192.0),
            (4, -2187.0 / 6784.0),
            (5, 11.0 / 84.0),
        ],
    ],
    fsal: 6,
    // e = b − b̂ (b̂: 4th-order embedded weights, including the FSAL stage).
    error: ErrorEstimate::Single(&[
        (0, 71.0 / 57600.0),
        (2, -71.0 / 16695.0),
        (3, 71.0 / 1920.0),
        (4, -17253.0 / 339200.0),
        (5, 22.0 / 525.0),
        (6, -1.0 / 40.0),
    ]),
    dense: &[&[
        (0, -12715105075.0 / 11282082432.0),
        (2, 87487479700.0 / 32700410799.0),
        (3, -10690763975.0 / 1880347072.0),
        (4, 701980252875.0 / 199316789632.0),
        (5, -1453857185.0 / 822651844.0),
        (6, 69997945.0 / 29380423.0),
    ]],
    expo: 0.2,
    fac_min: 0.2,
    fac_max: 10.0,
    hinit_expo: 0.2,
};
