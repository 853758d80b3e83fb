//! The framework equations (Eq. 2.20) as a two-point boundary-value problem (Sec. 2.2.6.2),
//! transcribed by [`stride_solvers::collocation`] and solved by [`stride_solvers::root`].
//!
//! State `y = (X, x, Ẋ, ẋ, t)`: the hip's and swing ankle's horizontal positions \[m\] and
//! velocities \[m/s\], and the time \[s\] (`ṫ = 1`, so the time-dependent ZMP and momentum
//! profiles fit the autonomous right-hand side `ẏ = f(y, p)`). Parameters `p = (a, b, c, d)`
//! of the profiles `X_zmp = a t + b` \[m/s, m\] (Eq. 2.15) and `Ḣ_Gy = c t + d` \[N·m/s, N·m\]
//! (Eq. 2.17). The accelerations solve `M* (Ẍ, ẍ) + C* (Ẋ², ẋ²) + G* = 0`.
//!
//! The eight boundary conditions of Eq. 2.24 and `t(0) = 0` close the system: with `N`
//! Hermite–Simpson intervals there are `5(N+1) + 4` unknowns and `5N + 9` rows, a square
//! sparse system.

use super::boundary::BoundaryConditions;
use super::pendulum::{Gcipm, Paths};
use num_dual::DualSVec64;
use stride_solvers::collocation::{Rhs, Scheme, Transcription};
use stride_solvers::nlp::Nlp;
use stride_solvers::{re, Real};

/// Number of states.
pub const NX: usize = 5;
/// Number of profile parameters `(a, b, c, d)`.
pub const NPAR: usize = 4;
/// Number of boundary rows.
const NBC: usize = 9;

/// The collocated framework BVP.
pub struct FrameworkBvp {
    gcipm: Gcipm,
    paths: Paths,
    /// `(row target)` of the boundary rows, in order: `X, x, Ẋ, ẋ, t` at node 0, then
    /// `X, x, Ẋ, ẋ` at node N.
    targets: [f64; NBC],
    transcription: Transcription,
    period: f64,
}

/// One node of a solution: time and the motion of both coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameworkNode {
    /// `t` \[s\].
    pub t: f64,
    /// `(X, Ẋ, Ẍ)` of the hip \[m, m/s, m/s²\].
    pub hip: [f64; 3],
    /// `(x, ẋ, ẍ)` of the swing ankle.
    pub ankle: [f64; 3],
}

impl FrameworkBvp {
    /// The BVP on `intervals` Hermite–Simpson intervals over `[0, T]`.
    pub fn new(
        gcipm: Gcipm,
        paths: Paths,
        bc: &BoundaryConditions,
        period: f64,
        intervals: usize,
    ) -> Self {
        let nodes = NX * (intervals + 1);
        let transcription = Transcription::new(Scheme::HermiteSimpson, NX, 0, intervals)
            .with_parameters(NPAR, nodes);
        let (s, e) = (&bc.start, &bc.before_impact);
        Self {
            gcipm,
            paths,
            targets: [
                s.position[0],
                s.position[2],
                s.velocity[0],
                s.velocity[2],
                0.0,
                e.position[0],
                e.position[2],
                e.velocity[0],
                e.velocity[2],
            ],
            transcription,
            period,
        }
    }

    /// Number of intervals `N`.
    pub fn intervals(&self) -> usize {
        self.transcription.intervals()
    }

    fn h(&self) -> Vec<f64> {
        vec![self.period / self.intervals() as f64; self.intervals()]
    }

    /// `ẏ = f(y, p)`, `None` where `M*` is singular.
    pub fn rhs<S: Real>(&self, y: &[S; NX], p: &[S; NPAR]) -> Option<[S; NX]> {
        let t = y[4];
        let zmp = p[0] * t + p[1];
        let hdot = p[2] * t + p[3];
        let a = self
            .gcipm
            .accelerations(&self.paths, [y[0], y[1]], [y[2], y[3]], zmp, hdot)?;
        Some([y[2], y[3], a[0], a[1], S::from(1.0)])
    }

    /// The collocation callback: `f` and, when asked, `[∂f/∂y ∂f/∂p]` by forward-mode AD.
    fn callback(&self, x: &[f64], _u: &[f64], p: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        const N: usize = NX + NPAR;
        let Some(jac) = jac else {
            let y: [f64; NX] = std::array::from_fn(|i| x[i]);
            let q: [f64; NPAR] = std::array::from_fn(|i| p[i]);
            match self.rhs(&y, &q) {
                Some(v) => f.copy_from_slice(&v),
                None => f.fill(f64::NAN),
            }
            return;
        };
        let seed = |v: f64, i: usize| DualSVec64::<N>::from_re(v).derivative(i);
        let y: [DualSVec64<N>; NX] = std::array::from_fn(|i| seed(x[i], i));
        let q: [DualSVec64<N>; NPAR] = std::array::from_fn(|i| seed(p[i], NX + i));
        let Some(v) = self.rhs(&y, &q) else {
            f.fill(f64::NAN);
            jac.fill(f64::NAN);
            return;
        };
        for (r, vr) in v.iter().enumerate() {
            f[r] = re(*vr);
            let d = vr.eps.0.as_ref();
            for c in 0..N {
                jac[r * N + c] = d.map_or(0.0, |d| d[c]);
            }
        }
    }

    /// [`Self::callback`] as the collocation's right-hand side.
    fn rhs_callback(&self) -> Box<Rhs<'_>> {
        Box::new(|x, u, p, f, j| self.callback(x, u, p, f, j))
    }

    /// Column of the boundary row `i`.
    fn boundary_column(&self, i: usize) -> usize {
        let n = self.intervals();
        let (node, state) = if i < NX { (0, i) } else { (n, i - NX) };
        self.transcription.state(node).start + state
    }

    /// A readable name of row `i` (`"defect of ẋ in interval 17"`, `"boundary Ẋ(T⁻)"`).
    pub fn row_name(&self, i: usize) -> String {
        const STATES: [&str; NX] = ["X", "x", "Ẋ", "ẋ", "t"];
        const BOUNDARY: [&str; NBC] = [
            "X(0)",
            "x(0)",
            "Ẋ(0)",
            "ẋ(0)",
            "t(0)",
            "X(T⁻)",
            "x(T⁻)",
            "Ẋ(T⁻)",
            "ẋ(T⁻)",
        ];
        let nd = self.transcription.num_defects();
        if i < nd {
            format!("defect of {} in interval {}", STATES[i % NX], i / NX)
        } else {
            format!("boundary {}", BOUNDARY.get(i - nd).unwrap_or(&"?"))
        }
    }

    /// Index of parameter `i` in the unknowns.
    pub fn parameter(&self, i: usize) -> usize {
        self.transcription.parameters().start + i
    }

    /// The starting point: both coordinates on cubic Hermite curves through their boundary
    /// positions and velocities, and the profile parameters fitted to those curves by linear
    /// least squares (both residuals are affine in the ZMP and in `Ḣ`).
    pub fn initial_guess(&self) -> Vec<f64> {
        let n = self.intervals();
        let period = self.period;
        let tg = &self.targets;
        let hermite = |p0: f64, v0: f64, p1: f64, v1: f64, t: f64| -> [f64; 3] {
            let s = t / period;
            let (h00, h10, h01, h11) = (
                2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                s.powi(3) - 2.0 * s * s + s,
                -2.0 * s.powi(3) + 3.0 * s * s,
                s.powi(3) - s * s,
            );
            let d = (
                (6.0 * s * s - 6.0 * s) / period,
                (3.0 * s * s - 4.0 * s + 1.0) / period,
                (-6.0 * s * s + 6.0 * s) / period,
                (3.0 * s * s - 2.0 * s) / period,
            );
            let dd = (
                (12.0 * s - 6.0) / (period * period),
                (6.0 * s - 4.0) / (period * period),
                (-12.0 * s + 6.0) / (period * period),
                (6.0 * s - 2.0) / (period * period),
            );
            [
                h00 * p0 + h10 * period * v0 + h01 * p1 + h11 * period * v1,
                d.0 * p0 + d.1 * period * v0 + d.2 * p1 + d.3 * period * v1,
                dd.0 * p0 + dd.1 * period * v0 + dd.2 * p1 + dd.3 * period * v1,
            ]
        };
        let mut w = vec![0.0; self.n()];
        // Normal equations of the two straight-line fits.
        let mut zmp_fit = LineFit::default();
        let mut hdot_fit = LineFit::default();
        for k in 0..=n {
            let t = period * k as f64 / n as f64;
            let hip = hermite(tg[0], tg[2], tg[5], tg[7], t);
            let ankle = hermite(tg[1], tg[3], tg[6], tg[8], t);
            let [zmp, hdot] = self.gcipm.zmp_and_momentum_rate(&self.paths, &hip, &ankle);
            zmp_fit.add(t, zmp);
            hdot_fit.add(t, hdot);
            let s = self.transcription.state(k).start;
            w[s..s + NX].copy_from_slice(&[hip[0], ankle[0], hip[1], ankle[1], t]);
        }
        let [a, b] = zmp_fit.solve();
        let [c, d] = hdot_fit.solve();
        for (i, v) in [a, b, c, d].into_iter().enumerate() {
            w[self.parameter(i)] = v;
        }
        w
    }

    /// The nodes of a solution vector `w`, with the accelerations of the right-hand side.
    pub fn nodes(&self, w: &[f64]) -> Option<Vec<FrameworkNode>> {
        let p: [f64; NPAR] = std::array::from_fn(|i| w[self.parameter(i)]);
        (0..=self.intervals())
            .map(|k| {
                let s = self.transcription.state(k).start;
                let y: [f64; NX] = std::array::from_fn(|i| w[s + i]);
                let f = self.rhs(&y, &p)?;
                Some(FrameworkNode {
                    t: y[4],
                    hip: [y[0], y[2], f[2]],
                    ankle: [y[1], y[3], f[3]],
                })
            })
            .collect()
    }
}

/// Least-squares straight line `v ≈ α t + β`.
#[derive(Default)]
struct LineFit {
    n: f64,
    st: f64,
    stt: f64,
    sv: f64,
    stv: f64,
}

impl LineFit {
    fn add(&mut self, t: f64, v: f64) {
        self.n += 1.0;
        self.st += t;
        self.stt += t * t;
        self.sv += v;
        self.stv += t * v;
    }
    fn solve(&self) -> [f64; 2] {
        let det = self.n * self.stt - self.st * self.st;
        [
            (self.n * self.stv - self.st * self.sv) / det,
            (self.stt * self.sv - self.st * self.stv) / det,
        ]
    }
}

impl Nlp for FrameworkBvp {
    fn n(&self) -> usize {
        self.transcription.num_variables() + NPAR
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            vec![f64::NEG_INFINITY; self.n()],
            vec![f64::INFINITY; self.n()],
        )
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let mut b = vec![0.0; self.transcription.num_defects()];
        b.extend_from_slice(&self.targets);
        (b.clone(), b)
    }
    fn objective(&self, _: &[f64]) -> f64 {
        0.0
    }
    fn gradient(&self, _: &[f64], g: &mut [f64]) {
        g.fill(0.0);
    }
    fn constraints(&self, w: &[f64], c: &mut [f64]) {
        let nd = self.transcription.num_defects();
        let mut rhs = self.rhs_callback();
        if self
            .transcription
            .defects(w, &self.h(), rhs.as_mut(), &mut c[..nd])
            .is_err()
        {
            c.fill(f64::NAN);
            return;
        }
        for i in 0..NBC {
            c[nd + i] = w[self.boundary_column(i)];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let nd = self.transcription.num_defects();
        let mut s = self.transcription.jacobian_structure();
        s.extend((0..NBC).map(|i| (nd + i, self.boundary_column(i))));
        s
    }
    fn jacobian_values(&self, w: &[f64], vals: &mut [f64]) {
        let nnz = self.transcription.intervals() * self.transcription.jacobian_nnz_per_interval();
        let mut rhs = self.rhs_callback();
        if self
            .transcription
            .jacobian_values(w, &self.h(), rhs.as_mut(), &mut vals[..nnz])
            .is_err()
        {
            vals.fill(f64::NAN);
            return;
        }
        vals[nnz..].fill(1.0);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn hessian_values(&self, _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
    fn has_exact_hessian(&self) -> bool {
        false
    }
}
