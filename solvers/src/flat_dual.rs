//! [`FlatDual`]: a first-order forward-mode dual number with `N` directions stored as a plain,
//! always-present `[f64; N]`.
//!
//! `num_dual::DualSVec64<N>` keeps its derivative as `Option<SVector<f64, N>>` so that a constant
//! (`from_re`) costs no derivative storage; every operation then branches on the option and moves
//! the vector around. `FlatDual<N>` trades that for a fixed layout: `re` and `eps` are always
//! there (a constant has `eps = [0.0; N]`), and every operation is a straight-line loop over `N`.
//!
//! Conventions, identical to num-dual's first-order duals over `f64`:
//! * `x = re + Σ eps[i] εᵢ` with `εᵢ εⱼ = 0`; `eps[i]` is the derivative along seed direction `i`.
//! * `DualNum::NDERIV = 1`, `Primitive = f64`, `InnerDual = f64`; `DualStruct::re()` is `re`.
//! * `==`, `<`, … compare real parts only (so code takes the same branches as on `f64`).
//! * Elementary functions use the chain rule `f(x) = f(re) + f'(re)·eps`, with `f'` evaluated by
//!   the same formulas num-dual uses (so results agree with `DualSVec64<N>` to round-off, usually
//!   bit for bit); `tan`, `tanh` are quotients `sin/cos`, `sinh/cosh`; `atan2(y, x)` is
//!   `atan(y/x)` with the real part replaced by `re.atan2(other.re)`.
//! * `%` (which num-dual leaves unimplemented) is `a − trunc(a/b)·b` with `trunc` treated as a
//!   constant, i.e. `∂(a % b) = ∂a − trunc(a/b)·∂b`.
//! * `abs`/`signum` follow the sign of `re` (`signum` is a constant, `abs` of `0` keeps `eps`).
//!
//! It nests inside num-dual types (`Dual<FlatDual<N>>`, `Dual2<FlatDual<N>>`, …) like any other
//! `DualNum<f64>`.

use crate::dual_plumbing::write_list;
use num_dual::{DualNum, DualStruct, Mappable};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

/// First-order dual number `re + Σ eps[i] εᵢ` with a fixed, always-present derivative array.
///
/// See the [module documentation](self) for the conventions.
#[derive(Clone, Copy, Debug)]
pub struct FlatDual<const N: usize> {
    /// Real part.
    pub re: f64,
    /// Derivative part: `eps[i]` is the derivative along seed direction `i`.
    pub eps: [f64; N],
}

impl<const N: usize> FlatDual<N> {
    /// A dual number from its parts.
    #[inline]
    pub const fn new(re: f64, eps: [f64; N]) -> Self {
        Self { re, eps }
    }

    /// A constant: real part `re`, all derivative parts zero.
    #[inline]
    pub const fn constant(re: f64) -> Self {
        Self { re, eps: [0.0; N] }
    }

    /// The independent variable number `index`: real part `re`, derivative the unit vector
    /// `e_index`. Panics if `index >= N`.
    #[inline]
    pub fn variable(re: f64, index: usize) -> Self {
        let mut eps = [0.0; N];
        eps[index] = 1.0;
        Self { re, eps }
    }

    /// `f0 + f1·eps`: the result of a function with value `f0` and derivative `f1` at `re`.
    #[inline(always)]
    fn chain(&self, f0: f64, f1: f64) -> Self {
        Self {
            re: f0,
            eps: self.eps.map(|e| e * f1),
        }
    }

    /// Element-wise `eps` combination `g(self.eps[i], other.eps[i])`.
    #[inline(always)]
    fn zip_eps(&self, other: &Self, g: impl Fn(f64, f64) -> f64) -> [f64; N] {
        std::array::from_fn(|i| g(self.eps[i], other.eps[i]))
    }
}

// ---------------------------------------------------------------------------------------------
// Arithmetic cores (by reference) and arithmetic with f64; the rest is `flat_dual_plumbing!`.

#[inline(always)]
fn add_ref<const N: usize>(a: &FlatDual<N>, b: &FlatDual<N>) -> FlatDual<N> {
    FlatDual::new(a.re + b.re, a.zip_eps(b, |x, y| x + y))
}

#[inline(always)]
fn sub_ref<const N: usize>(a: &FlatDual<N>, b: &FlatDual<N>) -> FlatDual<N> {
    FlatDual::new(a.re - b.re, a.zip_eps(b, |x, y| x - y))
}

/// Product rule `(a b)' = a' b + b' a`.
#[inline(always)]
fn mul_ref<const N: usize>(a: &FlatDual<N>, b: &FlatDual<N>) -> FlatDual<N> {
    let (ar, br) = (a.re, b.re);
    FlatDual::new(ar * br, a.zip_eps(b, |x, y| x * br + y * ar))
}

/// Quotient rule `(a / b)' = (a' b − b' a) / b²`, evaluated as `(a' b − b' a)·inv·inv`.
#[inline(always)]
fn div_ref<const N: usize>(a: &FlatDual<N>, b: &FlatDual<N>) -> FlatDual<N> {
    let inv = b.re.recip();
    let (ar, br) = (a.re, b.re);
    FlatDual::new(ar * inv, a.zip_eps(b, |x, y| (x * br - y * ar) * inv * inv))
}

/// `a % b = a − trunc(a/b)·b`, `trunc` held constant.
#[inline(always)]
fn rem_ref<const N: usize>(a: &FlatDual<N>, b: &FlatDual<N>) -> FlatDual<N> {
    let q = (a.re / b.re).trunc();
    FlatDual::new(a.re % b.re, a.zip_eps(b, |x, y| x - q * y))
}

// `x * c`, `x / c` scale `eps` (division divides each part, as num-dual does, rather than
// multiplying by 1/c); `x + c`, `x - c`, `x % c` leave it alone (`flat_dual_plumbing!`).

impl<const N: usize> MulAssign<f64> for FlatDual<N> {
    #[inline]
    fn mul_assign(&mut self, c: f64) {
        self.re *= c;
        for e in &mut self.eps {
            *e *= c;
        }
    }
}

impl<const N: usize> DivAssign<f64> for FlatDual<N> {
    #[inline]
    fn div_assign(&mut self, c: f64) {
        self.re /= c;
        for e in &mut self.eps {
            *e /= c;
        }
    }
}

impl<const N: usize> Neg for FlatDual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.re, self.eps.map(|e| -e))
    }
}

/// `re + [eps₀, …]ε`, like num-dual's vector duals.
impl<const N: usize> fmt::Display for FlatDual<N> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{} + [", self.re)?;
        write_list(f, &self.eps)?;
        write!(f, "]ε")
    }
}

flat_dual_plumbing!([const N: usize], FlatDual<N>);

// ---------------------------------------------------------------------------------------------
// Elementary functions.

/// `fn name(&self) -> Self { let x = self.re; chain(f0, f1) }` for each `name => |x| (f0, f1)`.
macro_rules! chain_fns {
    ($($name:ident => |$x:ident| $body:block)*) => {
        $(
            #[inline]
            fn $name(&self) -> Self {
                let $x = self.re;
                let (f0, f1): (f64, f64) = $body;
                self.chain(f0, f1)
            }
        )*
    };
}

impl<const N: usize> DualNum for FlatDual<N> {
    type Primitive = f64;
    const NDERIV: usize = 1;
    type InnerDual = f64;

    flat_dual_plumbing!(@constructors);

    flat_dual_plumbing!(@powers |d: &Self, x: f64, p3: f64, n: f64| {
        d.chain(p3 * x * x * x, p3 * x * x * n)
    });

    chain_fns! {
        recip => |x| { let r = x.recip(); (r, -r * r) }
        sqrt => |x| { let s = x.sqrt(); (s, s * x.recip() * 0.5) }
        cbrt => |x| { let c = x.cbrt(); (c, c * x.recip() * (1.0 / 3.0)) }
        exp => |x| { let e = x.exp(); (e, e) }
        exp2 => |x| { let e = x.exp2(); (e, e * std::f64::consts::LN_2) }
        exp_m1 => |x| { (x.exp_m1(), x.exp()) }
        ln => |x| { (x.ln(), x.recip()) }
        log2 => |x| { (x.log2(), x.recip() / std::f64::consts::LN_2) }
        log10 => |x| { (x.log10(), x.recip() / std::f64::consts::LN_10) }
        ln_1p => |x| { (x.ln_1p(), (x + 1.0).recip()) }
        sin => |x| { x.sin_cos() }
        cos => |x| { let (s, c) = x.sin_cos(); (c, -s) }
        asin => |x| { (x.asin(), (1.0 - x * x).recip().sqrt()) }
        acos => |x| { (x.acos(), -(1.0 - x * x).recip().sqrt()) }
        atan => |x| { (x.atan(), (1.0 + x * x).recip()) }
        sinh => |x| { (x.sinh(), x.cosh()) }
        cosh => |x| { (x.cosh(), x.sinh()) }
        asinh => |x| { (x.asinh(), (1.0 + x * x).recip().sqrt()) }
        acosh => |x| { (x.acosh(), (x * x - 1.0).recip().sqrt()) }
        atanh => |x| { (x.atanh(), (1.0 - x * x).recip()) }
    }

    #[inline]
    fn log(&self, base: f64) -> Self {
        let x = self.re;
        self.chain(x.log(base), x.recip() / base.ln())
    }

    #[inline]
    fn sin_cos(&self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }

    flat_dual_plumbing!(@elementary_by_composition);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual_plumbing::cases;
    use nalgebra::{Const, U1};
    use num_dual::{Dual, Dual2, DualSVec64};

    type F3 = FlatDual<3>;
    type V3 = DualSVec64<3>;

    /// The same number as a `FlatDual<3>` and a `DualSVec64<3>`, with a full derivative vector.
    fn pair(re: f64, eps: [f64; 3]) -> (F3, V3) {
        let v = V3::new(re, num_dual::Derivative::some(nalgebra::SVector::from(eps)));
        (F3::new(re, eps), v)
    }

    fn close(a: f64, b: f64, what: &str) {
        let tol = 1e-14 * a.abs().max(b.abs()).max(1e-300);
        assert!(
            (a - b).abs() <= tol || (a.is_nan() && b.is_nan()),
            "{what}: {a:e} vs {b:e}"
        );
    }

    fn same(f: F3, v: V3, what: &str) {
        close(f.re, v.re, &format!("{what} re"));
        let d = v.eps.unwrap_generic(Const::<3>, U1);
        for i in 0..3 {
            close(f.eps[i], d[i], &format!("{what} eps[{i}]"));
        }
    }

    const EPS: [f64; 3] = [1.0, -0.37, 2.5];

    #[test]
    fn unary_functions_match_dual_svec() {
        let cbrt = cases::GENERAL;
        let both = cases::unary::<F3>(cbrt)
            .into_iter()
            .zip(cases::unary::<V3>(cbrt));
        for ((name, f, points), (_, v, _)) in both {
            for &p in points {
                let (a, b) = pair(p, EPS);
                same(f(a), v(b), &format!("{name}({p})"));
            }
        }
    }

    #[test]
    fn derivatives_are_the_analytic_ones() {
        // Independent of num-dual: a few derivatives written out by hand.
        let x = 0.7;
        let d = F3::variable(x, 1);
        assert_eq!(d.eps, [0.0, 1.0, 0.0]);
        close(d.sin().eps[1], x.cos(), "sin'");
        close(d.sqrt().eps[1], 0.5 / x.sqrt(), "sqrt'");
        close(d.atan().eps[1], 1.0 / (1.0 + x * x), "atan'");
        close(d.powf(2.5).eps[1], 2.5 * x.powf(1.5), "powf'");
        close(d.tanh().eps[1], 1.0 - x.tanh().powi(2), "tanh'");
        close(d.powi(-2).eps[1], -2.0 / (x * x * x), "powi'");
        assert_eq!(d.sin().eps[0], 0.0);
        assert_eq!(d.sin().eps[2], 0.0);
    }

    #[test]
    fn binary_operations_match_dual_svec() {
        let points = [(-1.3, 0.4), (0.2, 2.7), (3.1, -0.8), (0.9, 0.9)];
        let eps_b = [-0.6, 1.9, 0.05];
        for (p, q) in points {
            let (a, va) = pair(p, EPS);
            let (b, vb) = pair(q, eps_b);
            for ((name, f), (_, v)) in cases::binary(a, b).into_iter().zip(cases::binary(va, vb)) {
                same(f, v, name);
            }
        }
    }

    #[test]
    fn remainder_differentiates_as_a_minus_trunc_times_b() {
        let a = FlatDual::<2>::new(7.3, [1.0, 0.0]);
        let b = FlatDual::<2>::new(2.0, [0.0, 1.0]);
        let r = a % b;
        close(r.re, 7.3 % 2.0, "rem re");
        assert_eq!(r.eps, [1.0, -3.0]);
        assert_eq!((a % 2.0).eps, [1.0, 0.0]);
    }

    #[test]
    fn conventions() {
        let a = F3::new(1.0, [1.0, 2.0, 3.0]);
        let b = F3::new(1.0, [0.0, 0.0, 0.0]);
        // Real-part comparisons, as num-dual.
        assert!(a == b);
        assert!(a == 1.0);
        assert!(a < 2.0);
        assert!(F3::constant(0.5) < a);
        assert_eq!(<F3 as DualNum>::NDERIV, 1);
        assert_eq!(DualStruct::re(&a), 1.0);
        assert_eq!(F3::from(2.5).eps, [0.0; 3]);
        assert_eq!(F3::from_f64(2.5).expect("finite").re, 2.5);
        assert_eq!(F3::from_i32(-3).expect("int").re, -3.0);
        assert_eq!(F3::from_str_radix("1.5", 10).expect("parse").re, 1.5);
        assert_eq!(format!("{a}"), "1 + [1, 2, 3]ε");
        assert!(F3::zero().is_zero() && F3::one().is_one());
    }

    /// f(x, y) = sin(x y) + x² ln y + sqrt(x + y²) and its second derivatives by hand.
    fn f<S: DualNum + Copy>(x: S, y: S) -> S {
        (x * y).sin() + x * x * y.ln() + (x + y * y).sqrt()
    }

    fn hessian(x: f64, y: f64) -> [[f64; 2]; 2] {
        let (s, c) = (x * y).sin_cos();
        let r = x + y * y;
        let fxx = -y * y * s + 2.0 * y.ln() - 0.25 * r.powf(-1.5);
        let fxy = c - x * y * s + 2.0 * x / y - 0.5 * y * r.powf(-1.5);
        let fyy = -x * x * s - x * x / (y * y) + r.powf(-0.5) - y * y * r.powf(-1.5);
        [[fxx, fxy], [fxy, fyy]]
    }

    #[test]
    fn nested_in_dual_gives_mixed_second_derivatives() {
        for (x0, y0) in [(0.7, 1.3), (-0.4, 2.2), (1.9, 0.6)] {
            let h = hessian(x0, y0);
            for (k, row) in h.iter().enumerate() {
                // Outer direction: along variable k; inner FlatDual<2>: both variables.
                let x = Dual::new(
                    FlatDual::<2>::variable(x0, 0),
                    FlatDual::constant(f64::from(k == 0)),
                );
                let y = Dual::new(
                    FlatDual::<2>::variable(y0, 1),
                    FlatDual::constant(f64::from(k == 1)),
                );
                let out = f(x, y);
                close(out.re.re, f(x0, y0), "value");
                for (j, hkj) in row.iter().enumerate() {
                    let d2 = out.eps.eps[j];
                    assert!(
                        (d2 - hkj).abs() <= 1e-13 * hkj.abs().max(1.0),
                        "∂²f/∂{k}∂{j} at ({x0}, {y0}): {d2} vs {hkj}"
                    );
                }
                // Mixed partials are symmetric: the inner first derivative agrees with the outer.
                close(
                    out.eps.re,
                    out.re.eps[k],
                    "first derivative, inner vs outer",
                );
            }
        }
    }

    #[test]
    fn nested_in_dual2_gives_second_derivative_gradient() {
        // Dual2 along x (as in point_states), FlatDual<2> inside: ∂/∂(x, y) of ∂²f/∂x².
        let (x0, y0) = (0.8, 1.4);
        let x = Dual2::new(
            FlatDual::<2>::variable(x0, 0),
            FlatDual::one(),
            FlatDual::zero(),
        );
        let y = Dual2::from_re(FlatDual::<2>::variable(y0, 1));
        let out = f(x, y);
        // v2 of Dual2 is the second derivative (not halved) in num-dual 0.15.
        close(out.v2.re, hessian(x0, y0)[0][0], "f_xx");
        let h = 1e-5;
        let fxx_y = (hessian(x0, y0 + h)[0][0] - hessian(x0, y0 - h)[0][0]) / (2.0 * h);
        assert!(
            (out.v2.eps[1] - fxx_y).abs() < 1e-8,
            "{} vs {fxx_y}",
            out.v2.eps[1]
        );
    }
}
