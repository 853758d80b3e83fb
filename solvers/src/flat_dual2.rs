//! [`FlatDual2`]: a second-order forward-mode dual number with `N` directions, its gradient and
//! its symmetric Hessian stored as plain, always-present arrays.
//!
//! One pass of a scalar function `f: ℝᴺ → ℝ` on `FlatDual2` numbers seeded with
//! [`FlatDual2::variable`] gives `f`, `∇f` and `∇²f`. num-dual's `Dual2SVec64<N>` does the same
//! with `Option`al nalgebra matrices and the full `N × N` Hessian; here the Hessian is the packed
//! upper triangle (`M = N(N+1)/2` entries, row by row: `(0,0), (0,1), …, (0,N−1), (1,1), …`),
//! so every operation is a straight-line loop over half the entries.
//!
//! Conventions, identical to num-dual's second-order duals over `f64`:
//! * `x = re + gᵀε + ½ εᵀH ε`; `grad[i] = ∂x/∂εᵢ`, [`FlatDual2::hessian`]`(i, j) = ∂²x/∂εᵢ∂εⱼ`.
//! * `DualNum::NDERIV = 2`, `Primitive = f64`, `InnerDual = f64`; `DualStruct::re()` is `re`.
//! * `==`, `<`, … compare real parts only (so code takes the same branches as on `f64`).
//! * Elementary functions use the second-order chain rule
//!   `f(x) = f(re) + f'(re)·g + (f'(re)·H + f''(re)·g gᵀ)`; `tan`, `tanh` are quotients,
//!   `atan2(y, x)` is `atan(y/x)` with the real part replaced by `re.atan2(other.re)`.
//! * `%` is `a − trunc(a/b)·b` with `trunc` held constant; `abs`/`signum` follow the sign of
//!   `re`, as for [`crate::FlatDual`].
//!
//! The packed length is a second parameter because stable Rust cannot compute array lengths
//! from generic parameters; `FlatDual2<N, M>` with `M ≠ N(N+1)/2` fails to compile where it is
//! constructed.

use crate::dual_plumbing::write_list;
use num_dual::{DualNum, DualStruct, Mappable};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

/// Second-order dual number with `N` directions: value, gradient and packed symmetric Hessian
/// (`M = N(N+1)/2`). See the [module documentation](self) for the conventions.
#[derive(Clone, Copy, Debug)]
pub struct FlatDual2<const N: usize, const M: usize> {
    /// Real part.
    pub re: f64,
    /// Gradient: `grad[i]` is the first derivative along seed direction `i`.
    pub grad: [f64; N],
    /// Upper triangle of the Hessian, row by row (see [`FlatDual2::hessian`]).
    pub hess: [f64; M],
}

/// Packed index of `(i, j)`, `i ≤ j < n`, in a row-by-row upper triangle.
#[inline(always)]
const fn packed(n: usize, i: usize, j: usize) -> usize {
    i * n - i * (i + 1) / 2 + j
}

impl<const N: usize, const M: usize> FlatDual2<N, M> {
    /// Compile-time check of the packed length.
    const PACKED: () = assert!(M == N * (N + 1) / 2, "FlatDual2<N, M> needs M = N(N+1)/2");

    /// A dual number from its parts (`hess` packed as in the module documentation).
    #[inline]
    pub const fn new(re: f64, grad: [f64; N], hess: [f64; M]) -> Self {
        let () = Self::PACKED;
        Self { re, grad, hess }
    }

    /// A constant: real part `re`, all derivative parts zero.
    #[inline]
    pub const fn constant(re: f64) -> Self {
        Self::new(re, [0.0; N], [0.0; M])
    }

    /// The independent variable number `index`: real part `re`, gradient `e_index`, Hessian 0.
    /// Panics if `index >= N`.
    #[inline]
    pub fn variable(re: f64, index: usize) -> Self {
        let mut grad = [0.0; N];
        grad[index] = 1.0;
        Self::new(re, grad, [0.0; M])
    }

    /// A function that is affine in the seed directions: value `re`, gradient `grad`, Hessian 0.
    #[inline]
    pub const fn affine(re: f64, grad: [f64; N]) -> Self {
        Self::new(re, grad, [0.0; M])
    }

    /// `∂²x/∂εᵢ∂εⱼ` (either order).
    #[inline]
    pub fn hessian(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.hess[packed(N, a, b)]
    }

    /// `f0 + f1·g + (f1·H + f2·g gᵀ)`: the result of a function with value `f0`, first
    /// derivative `f1` and second derivative `f2` at `re`.
    #[inline(always)]
    fn chain(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let g = &self.grad;
        let mut hess = [0.0; M];
        let mut k = 0;
        for i in 0..N {
            let gi = f2 * g[i];
            for gj in &g[i..] {
                hess[k] = f1 * self.hess[k] + gi * gj;
                k += 1;
            }
        }
        Self::new(f0, g.map(|e| e * f1), hess)
    }
}

// ---------------------------------------------------------------------------------------------
// Arithmetic cores (by reference) and arithmetic with f64; the rest is `flat_dual_plumbing!`.

#[inline(always)]
fn add_ref<const N: usize, const M: usize>(
    a: &FlatDual2<N, M>,
    b: &FlatDual2<N, M>,
) -> FlatDual2<N, M> {
    FlatDual2::new(
        a.re + b.re,
        std::array::from_fn(|i| a.grad[i] + b.grad[i]),
        std::array::from_fn(|k| a.hess[k] + b.hess[k]),
    )
}

#[inline(always)]
fn sub_ref<const N: usize, const M: usize>(
    a: &FlatDual2<N, M>,
    b: &FlatDual2<N, M>,
) -> FlatDual2<N, M> {
    FlatDual2::new(
        a.re - b.re,
        std::array::from_fn(|i| a.grad[i] - b.grad[i]),
        std::array::from_fn(|k| a.hess[k] - b.hess[k]),
    )
}

/// Product rule to second order: `(ab)'' = a''b + ab'' + a'b'ᵀ + b'a'ᵀ`.
#[inline(always)]
fn mul_ref<const N: usize, const M: usize>(
    a: &FlatDual2<N, M>,
    b: &FlatDual2<N, M>,
) -> FlatDual2<N, M> {
    let (ar, br) = (a.re, b.re);
    let (ag, bg) = (&a.grad, &b.grad);
    let mut hess = [0.0; M];
    let mut k = 0;
    for i in 0..N {
        let (agi, bgi) = (ag[i], bg[i]);
        for j in i..N {
            hess[k] = ar * b.hess[k] + br * a.hess[k] + agi * bg[j] + bgi * ag[j];
            k += 1;
        }
    }
    FlatDual2::new(
        ar * br,
        std::array::from_fn(|i| ag[i] * br + bg[i] * ar),
        hess,
    )
}

/// `a / b = a · (1/b)`.
#[inline(always)]
fn div_ref<const N: usize, const M: usize>(
    a: &FlatDual2<N, M>,
    b: &FlatDual2<N, M>,
) -> FlatDual2<N, M> {
    mul_ref(a, &DualNum::recip(b))
}

/// `a % b = a − trunc(a/b)·b`, `trunc` held constant.
#[inline(always)]
fn rem_ref<const N: usize, const M: usize>(
    a: &FlatDual2<N, M>,
    b: &FlatDual2<N, M>,
) -> FlatDual2<N, M> {
    let q = (a.re / b.re).trunc();
    let mut out = sub_ref(a, &(*b * q));
    out.re = a.re % b.re;
    out
}

// `x * c`, `x / c` scale the derivatives (division divides each part, as num-dual does);
// `x + c`, `x - c`, `x % c` leave them alone (`flat_dual_plumbing!`).

impl<const N: usize, const M: usize> MulAssign<f64> for FlatDual2<N, M> {
    #[inline]
    fn mul_assign(&mut self, c: f64) {
        self.re *= c;
        for e in self.grad.iter_mut().chain(&mut self.hess) {
            *e *= c;
        }
    }
}

impl<const N: usize, const M: usize> DivAssign<f64> for FlatDual2<N, M> {
    #[inline]
    fn div_assign(&mut self, c: f64) {
        self.re /= c;
        for e in self.grad.iter_mut().chain(&mut self.hess) {
            *e /= c;
        }
    }
}

impl<const N: usize, const M: usize> Neg for FlatDual2<N, M> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.re, self.grad.map(|e| -e), self.hess.map(|e| -e))
    }
}

/// `re + [g₀, …]ε + [h₀₀, h₀₁, …]ε²` (the packed Hessian).
impl<const N: usize, const M: usize> fmt::Display for FlatDual2<N, M> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{} + [", self.re)?;
        write_list(f, &self.grad)?;
        write!(f, "]ε + [")?;
        write_list(f, &self.hess)?;
        write!(f, "]ε²")
    }
}

flat_dual_plumbing!([const N: usize, const M: usize], FlatDual2<N, M>);

// ---------------------------------------------------------------------------------------------
// Elementary functions.

/// `fn name(&self) -> Self { let x = self.re; chain(f0, f1, f2) }` for each
/// `name => |x| (f0, f1, f2)`.
macro_rules! chain2_fns {
    ($($name:ident => |$x:ident| $body:block)*) => {
        $(
            #[inline]
            fn $name(&self) -> Self {
                let $x = self.re;
                let (f0, f1, f2): (f64, f64, f64) = $body;
                self.chain(f0, f1, f2)
            }
        )*
    };
}

impl<const N: usize, const M: usize> DualNum for FlatDual2<N, M> {
    type Primitive = f64;
    const NDERIV: usize = 2;
    type InnerDual = f64;

    flat_dual_plumbing!(@constructors);

    flat_dual_plumbing!(@powers |d: &Self, x: f64, p3: f64, n: f64| {
        d.chain(p3 * x * x * x, n * p3 * x * x, n * (n - 1.0) * p3 * x)
    });

    chain2_fns! {
        recip => |x| { let r = x.recip(); (r, -r * r, 2.0 * r * r * r) }
        sqrt => |x| { let s = x.sqrt(); let d = 0.5 * s / x; (s, d, -0.5 * d / x) }
        cbrt => |x| { let c = x.cbrt(); let d = c / (3.0 * x); (c, d, -2.0 / 3.0 * d / x) }
        exp => |x| { let e = x.exp(); (e, e, e) }
        exp2 => |x| {
            let (e, l) = (x.exp2(), std::f64::consts::LN_2);
            (e, e * l, e * l * l)
        }
        exp_m1 => |x| { let e = x.exp(); (x.exp_m1(), e, e) }
        ln => |x| { let r = x.recip(); (x.ln(), r, -r * r) }
        log2 => |x| {
            let (r, l) = (x.recip(), std::f64::consts::LN_2);
            (x.log2(), r / l, -r * r / l)
        }
        log10 => |x| {
            let (r, l) = (x.recip(), std::f64::consts::LN_10);
            (x.log10(), r / l, -r * r / l)
        }
        ln_1p => |x| { let r = (x + 1.0).recip(); (x.ln_1p(), r, -r * r) }
        sin => |x| { let (s, c) = x.sin_cos(); (s, c, -s) }
        cos => |x| { let (s, c) = x.sin_cos(); (c, -s, -c) }
        asin => |x| { let d = (1.0 - x * x).recip().sqrt(); (x.asin(), d, x * d * d * d) }
        acos => |x| { let d = (1.0 - x * x).recip().sqrt(); (x.acos(), -d, -x * d * d * d) }
        atan => |x| { let d = (1.0 + x * x).recip(); (x.atan(), d, -2.0 * x * d * d) }
        sinh => |x| { (x.sinh(), x.cosh(), x.sinh()) }
        cosh => |x| { (x.cosh(), x.sinh(), x.cosh()) }
        asinh => |x| { let d = (1.0 + x * x).recip().sqrt(); (x.asinh(), d, -x * d * d * d) }
        acosh => |x| { let d = (x * x - 1.0).recip().sqrt(); (x.acosh(), d, -x * d * d * d) }
        atanh => |x| { let d = (1.0 - x * x).recip(); (x.atanh(), d, 2.0 * x * d * d) }
    }

    #[inline]
    fn log(&self, base: f64) -> Self {
        let (x, l) = (self.re, base.ln());
        let r = x.recip();
        self.chain(x.log(base), r / l, -r * r / l)
    }

    #[inline]
    fn sin_cos(&self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }

    flat_dual_plumbing!(@elementary_by_composition);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual_plumbing::cases;
    use nalgebra::{Const, SMatrix, U1};
    use num_dual::{Derivative, Dual2SVec64, Dual64};

    type F3 = FlatDual2<3, 6>;
    type V3 = Dual2SVec64<3>;

    const G: [f64; 3] = [1.0, -0.37, 2.5];
    const H: [[f64; 3]; 3] = [[0.3, -1.1, 0.2], [-1.1, 0.8, 0.45], [0.2, 0.45, -0.6]];

    /// The same number as a `FlatDual2<3, 6>` and a `Dual2SVec64<3>`.
    fn pair(re: f64, g: [f64; 3], h: [[f64; 3]; 3]) -> (F3, V3) {
        let mut packed = [0.0; 6];
        let mut k = 0;
        for (i, row) in h.iter().enumerate() {
            for hij in &row[i..] {
                packed[k] = *hij;
                k += 1;
            }
        }
        let v1 = SMatrix::<f64, 1, 3>::from_row_slice(&g);
        let v2 = SMatrix::<f64, 3, 3>::from_fn(|i, j| h[i][j]);
        let v = V3::new(re, Derivative::some(v1), Derivative::some(v2));
        (F3::new(re, g, packed), v)
    }

    /// Equal to round-off: relative `rel`, or 1e-14 absolute for parts that cancel (the
    /// Hessian of `tanh` at 4.2 is −1.5e-3, a difference of O(1) terms).
    fn close_to(a: f64, b: f64, rel: f64, what: &str) {
        let tol = (rel * a.abs().max(b.abs())).max(1e-14);
        assert!(
            (a - b).abs() <= tol || (a.is_nan() && b.is_nan()),
            "{what}: {a:e} vs {b:e}"
        );
    }

    fn close(a: f64, b: f64, what: &str) {
        close_to(a, b, 1e-13, what);
    }

    fn same(f: F3, v: V3, what: &str) {
        same_to(f, v, 1e-13, what);
    }

    fn same_to(f: F3, v: V3, rel: f64, what: &str) {
        let close = |a, b, w: &str| close_to(a, b, rel, w);
        close(f.re, v.re, &format!("{what} re"));
        let g = v.v1.unwrap_generic(U1, Const::<3>);
        let h = v.v2.unwrap_generic(Const::<3>, Const::<3>);
        for i in 0..3 {
            close(f.grad[i], g[i], &format!("{what} grad[{i}]"));
            for j in 0..3 {
                close(f.hessian(i, j), h[(i, j)], &format!("{what} hess[{i},{j}]"));
            }
        }
    }

    #[test]
    fn unary_functions_match_dual2_svec() {
        let cbrt = cases::POSITIVE;
        let both = cases::unary::<F3>(cbrt)
            .into_iter()
            .zip(cases::unary::<V3>(cbrt));
        for ((name, f, points), (_, v, _)) in both {
            for &p in points {
                let (a, b) = pair(p, G, H);
                // sph_j1, sph_j2 cancel (s − x c ~ x³/3) and divide differently from num-dual
                // (a·(1/b) against the quotient rule): agreement to 1e-10 at x = 0.3.
                let rel = if name.starts_with("sph_j") {
                    1e-10
                } else {
                    1e-13
                };
                same_to(f(a), v(b), rel, &format!("{name}({p})"));
            }
        }
    }

    #[test]
    fn binary_operations_match_dual2_svec() {
        let points = [(-1.3, 0.4), (0.2, 2.7), (3.1, -0.8), (0.9, 0.9)];
        let g_b = [-0.6, 1.9, 0.05];
        let h_b = [[-0.2, 0.7, 1.3], [0.7, 0.1, -0.4], [1.3, -0.4, 0.9]];
        for (p, q) in points {
            let (a, va) = pair(p, G, H);
            let (b, vb) = pair(q, g_b, h_b);
            for ((name, f), (_, v)) in cases::binary(a, b).into_iter().zip(cases::binary(va, vb)) {
                same(f, v, name);
            }
        }
    }

    /// f(x, y) = sin(x y) + x² ln y + sqrt(x + y²) and its second derivatives by hand
    /// (independent of num-dual).
    fn f<S: DualNum + Copy>(x: S, y: S) -> S {
        (x * y).sin() + x * x * y.ln() + (x + y * y).sqrt()
    }

    #[test]
    fn one_pass_gives_the_analytic_hessian() {
        for (x0, y0) in [(0.7, 1.3), (-0.4, 2.2), (1.9, 0.6)] {
            let out = f(
                FlatDual2::<2, 3>::variable(x0, 0),
                FlatDual2::variable(y0, 1),
            );
            let (s, c) = (x0 * y0).sin_cos();
            let r = x0 + y0 * y0;
            let fx = y0 * c + 2.0 * x0 * y0.ln() + 0.5 / r.sqrt();
            let fy = x0 * c + x0 * x0 / y0 + y0 / r.sqrt();
            let fxx = -y0 * y0 * s + 2.0 * y0.ln() - 0.25 * r.powf(-1.5);
            let fxy = c - x0 * y0 * s + 2.0 * x0 / y0 - 0.5 * y0 * r.powf(-1.5);
            let fyy = -x0 * x0 * s - x0 * x0 / (y0 * y0) + r.powf(-0.5) - y0 * y0 * r.powf(-1.5);
            close(out.re, f(x0, y0), "f");
            close(out.grad[0], fx, "f_x");
            close(out.grad[1], fy, "f_y");
            close(out.hessian(0, 0), fxx, "f_xx");
            close(out.hessian(0, 1), fxy, "f_xy");
            close(out.hessian(1, 0), fxy, "f_yx");
            close(out.hessian(1, 1), fyy, "f_yy");
        }
    }

    #[test]
    fn affine_seeds_give_the_chain_rule_through_a_linear_map() {
        // x = 2u − v, y = u + 3v: ∇²_{(u,v)} f = Aᵀ ∇²_{(x,y)} f A.
        let (u0, v0) = (0.4, 0.5);
        let (x0, y0) = (2.0 * u0 - v0, u0 + 3.0 * v0);
        let a = [[2.0, -1.0], [1.0, 3.0]];
        let out = f(
            FlatDual2::<2, 3>::affine(x0, a[0]),
            FlatDual2::affine(y0, a[1]),
        );
        let inner = f(
            FlatDual2::<2, 3>::variable(x0, 0),
            FlatDual2::variable(y0, 1),
        );
        for i in 0..2 {
            for j in 0..2 {
                let mut want = 0.0;
                for p in 0..2 {
                    for q in 0..2 {
                        want += a[p][i] * inner.hessian(p, q) * a[q][j];
                    }
                }
                close(out.hessian(i, j), want, &format!("H[{i},{j}]"));
            }
        }
    }

    #[test]
    fn nests_inside_num_dual() {
        // Dual64 outside (a directional derivative along x), FlatDual2 inside.
        let (x0, y0) = (0.8, 1.4);
        let x = Dual64::new(0.0, 1.0);
        let out = f(
            num_dual::Dual::new(FlatDual2::<2, 3>::variable(x0, 0), FlatDual2::one()) + x.re,
            num_dual::Dual::from_re(FlatDual2::variable(y0, 1)),
        );
        let inner = f(
            FlatDual2::<2, 3>::variable(x0, 0),
            FlatDual2::variable(y0, 1),
        );
        close(out.re.re, inner.re, "value");
        close(out.eps.re, inner.grad[0], "outer derivative");
        close(out.eps.grad[1], inner.hessian(0, 1), "mixed derivative");
    }

    #[test]
    fn conventions() {
        let a = F3::new(1.0, [1.0, 2.0, 3.0], [0.5; 6]);
        let b = F3::constant(1.0);
        assert!(a == b && a == 1.0 && a < 2.0 && F3::constant(0.5) < a);
        assert_eq!(<F3 as DualNum>::NDERIV, 2);
        assert_eq!(DualStruct::re(&a), 1.0);
        assert_eq!(F3::from(2.5).hess, [0.0; 6]);
        assert_eq!(F3::from_str_radix("1.5", 10).expect("parse").re, 1.5);
        assert_eq!(
            format!("{}", F3::variable(2.0, 1)),
            "2 + [0, 1, 0]ε + [0, 0, 0, 0, 0, 0]ε²"
        );
        assert_eq!(packed(3, 0, 2), 2);
        assert_eq!(packed(3, 1, 1), 3);
        assert_eq!(packed(3, 2, 2), 5);
        assert!(F3::zero().is_zero() && F3::one().is_one());
    }
}
