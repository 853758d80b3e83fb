//! The trait plumbing shared by the flat dual numbers ([`crate::FlatDual`],
//! [`crate::FlatDual2`]): operator forwarding, num-traits and num-dual marker traits, and the
//! `DualNum` methods that do not depend on the derivative layout (`@constructors`,
//! `@elementary_by_composition`, expanded inside each type's `impl DualNum`).
//!
//! Every item here is determined by a type's real part `re`, its constructor `constant(re)`,
//! its by-reference arithmetic cores (`add_ref`, `sub_ref`, `mul_ref`, `div_ref`, `rem_ref`,
//! in scope where the macro is invoked), its `Neg` and its `MulAssign<f64>`/`DivAssign<f64>`
//! implementations (`+=`, `-=` and `%=` with an `f64` touch only `re` and are here). The
//! conventions are num-dual's: comparisons and `is_zero` look at real parts only, `abs` and
//! `signum` follow the sign of `re`, parsing and conversions give constants.

/// Writes `v` as `a, b, …` (the derivative parts in the flat duals' `Display`).
pub(crate) fn write_list(f: &mut std::fmt::Formatter, v: &[f64]) -> std::fmt::Result {
    for (i, e) in v.iter().enumerate() {
        if i > 0 {
            write!(f, ", ")?;
        }
        write!(f, "{e}")?;
    }
    Ok(())
}

/// Implements the shared plumbing for `$t` with generic parameters `[$($g)*]`.
macro_rules! flat_dual_plumbing {
    ([$($g:tt)*], $t:ty) => {
        impl<$($g)*> Default for $t {
            #[inline(always)]
            fn default() -> Self {
                Self::constant(0.0)
            }
        }

        flat_dual_plumbing!(@binop [$($g)*], $t, Add, add, add_ref, AddAssign, add_assign);
        flat_dual_plumbing!(@binop [$($g)*], $t, Sub, sub, sub_ref, SubAssign, sub_assign);
        flat_dual_plumbing!(@binop [$($g)*], $t, Mul, mul, mul_ref, MulAssign, mul_assign);
        flat_dual_plumbing!(@binop [$($g)*], $t, Div, div, div_ref, DivAssign, div_assign);
        flat_dual_plumbing!(@binop [$($g)*], $t, Rem, rem, rem_ref, RemAssign, rem_assign);
        flat_dual_plumbing!(@re_only [$($g)*], $t, AddAssign, add_assign, +=);
        flat_dual_plumbing!(@re_only [$($g)*], $t, SubAssign, sub_assign, -=);
        flat_dual_plumbing!(@re_only [$($g)*], $t, RemAssign, rem_assign, %=);
        flat_dual_plumbing!(@scalar [$($g)*], $t, Add, add, add_assign);
        flat_dual_plumbing!(@scalar [$($g)*], $t, Sub, sub, sub_assign);
        flat_dual_plumbing!(@scalar [$($g)*], $t, Mul, mul, mul_assign);
        flat_dual_plumbing!(@scalar [$($g)*], $t, Div, div, div_assign);
        flat_dual_plumbing!(@scalar [$($g)*], $t, Rem, rem, rem_assign);

        impl<$($g)*> Neg for &$t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                -*self
            }
        }

        impl<$($g)*> Zero for $t {
            #[inline(always)]
            fn zero() -> Self {
                Self::constant(0.0)
            }
            /// Real part only, as num-dual.
            #[inline(always)]
            fn is_zero(&self) -> bool {
                self.re == 0.0
            }
        }

        impl<$($g)*> One for $t {
            #[inline(always)]
            fn one() -> Self {
                Self::constant(1.0)
            }
        }

        impl<$($g)*> Num for $t {
            type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
            /// Parses the real part; the result is a constant.
            fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
                <f64 as Num>::from_str_radix(s, radix).map(Self::constant)
            }
        }

        impl<$($g)*> Signed for $t {
            /// `x` if `re` is positive (incl. `+0`), else `−x`.
            #[inline(always)]
            fn abs(&self) -> Self {
                if self.is_positive() {
                    *self
                } else {
                    -*self
                }
            }
            #[inline(always)]
            fn abs_sub(&self, other: &Self) -> Self {
                if self.re > other.re {
                    self - other
                } else {
                    Self::zero()
                }
            }
            /// A constant `1`, `0` or `−1` from the sign of `re`.
            #[inline(always)]
            fn signum(&self) -> Self {
                if self.is_positive() {
                    Self::one()
                } else if self.is_zero() {
                    Self::zero()
                } else {
                    -Self::one()
                }
            }
            #[inline(always)]
            fn is_positive(&self) -> bool {
                Signed::is_positive(&self.re)
            }
            #[inline(always)]
            fn is_negative(&self) -> bool {
                Signed::is_negative(&self.re)
            }
        }

        impl<$($g)*> Inv for $t {
            type Output = Self;
            #[inline(always)]
            fn inv(self) -> Self {
                DualNum::recip(&self)
            }
        }

        impl<$($g)*> Sum for $t {
            #[inline(always)]
            fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::zero(), |acc, x| acc + x)
            }
        }

        impl<'a, $($g)*> Sum<&'a $t> for $t {
            #[inline(always)]
            fn sum<I: Iterator<Item = &'a $t>>(iter: I) -> Self {
                iter.fold(Self::zero(), |acc, x| acc + x)
            }
        }

        impl<$($g)*> Product for $t {
            #[inline(always)]
            fn product<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::one(), |acc, x| acc * x)
            }
        }

        impl<'a, $($g)*> Product<&'a $t> for $t {
            #[inline(always)]
            fn product<I: Iterator<Item = &'a $t>>(iter: I) -> Self {
                iter.fold(Self::one(), |acc, x| acc * x)
            }
        }

        flat_dual_plumbing!(@from_primitive [$($g)*], $t,
            from_isize: isize, from_i8: i8, from_i16: i16, from_i32: i32, from_i64: i64,
            from_i128: i128, from_usize: usize, from_u8: u8, from_u16: u16, from_u32: u32,
            from_u64: u64, from_u128: u128, from_f32: f32, from_f64: f64);

        impl<$($g)*> From<f64> for $t {
            #[inline(always)]
            fn from(re: f64) -> Self {
                Self::constant(re)
            }
        }

        /// Comparisons look at real parts only, as num-dual's.
        impl<$($g)*> PartialEq for $t {
            #[inline(always)]
            fn eq(&self, other: &Self) -> bool {
                self.re == other.re
            }
        }

        impl<$($g)*> PartialEq<f64> for $t {
            #[inline(always)]
            fn eq(&self, other: &f64) -> bool {
                self.re == *other
            }
        }

        impl<$($g)*> PartialOrd for $t {
            #[inline(always)]
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(&other.re)
            }
        }

        impl<$($g)*> PartialOrd<f64> for $t {
            #[inline(always)]
            fn partial_cmp(&self, other: &f64) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(other)
            }
        }

        impl<$($g)*> DualStruct for $t {
            type Real = f64;
            type Inner = f64;
            #[inline(always)]
            fn re(&self) -> f64 {
                self.re
            }
            #[inline(always)]
            fn from_inner(inner: &f64) -> Self {
                Self::constant(*inner)
            }
        }

        impl<$($g)*> Mappable<Self> for $t {
            type Output<O> = O;
            #[inline(always)]
            fn map_dual<G: Fn(Self) -> O, O>(self, g: G) -> O {
                g(self)
            }
        }
    };

    // Arithmetic with Self: the by-reference core `$core` and the owned/mixed forms.
    (@binop [$($g:tt)*], $t:ty, $trt:ident, $mth:ident, $core:ident, $atrt:ident, $amth:ident) => {
        impl<$($g)*> $trt<&$t> for &$t {
            type Output = $t;
            #[inline(always)]
            fn $mth(self, rhs: &$t) -> $t {
                $core(self, rhs)
            }
        }
        impl<$($g)*> $trt<$t> for &$t {
            type Output = $t;
            #[inline(always)]
            fn $mth(self, rhs: $t) -> $t {
                $core(self, &rhs)
            }
        }
        impl<$($g)*> $trt<&$t> for $t {
            type Output = $t;
            #[inline(always)]
            fn $mth(self, rhs: &$t) -> $t {
                $core(&self, rhs)
            }
        }
        impl<$($g)*> $trt<$t> for $t {
            type Output = $t;
            #[inline(always)]
            fn $mth(self, rhs: $t) -> $t {
                $core(&self, &rhs)
            }
        }
        impl<$($g)*> $atrt<$t> for $t {
            #[inline(always)]
            fn $amth(&mut self, rhs: $t) {
                *self = $core(self, &rhs);
            }
        }
        impl<$($g)*> $atrt<&$t> for $t {
            #[inline(always)]
            fn $amth(&mut self, rhs: &$t) {
                *self = $core(self, rhs);
            }
        }
    };

    // `x + c`, `x - c` and `x % c` with a constant `c`: only the real part changes (the
    // derivatives of `x % c` pass through unchanged).
    (@re_only [$($g:tt)*], $t:ty, $atrt:ident, $amth:ident, $op:tt) => {
        impl<$($g)*> $atrt<f64> for $t {
            #[inline]
            fn $amth(&mut self, c: f64) {
                self.re $op c;
            }
        }
    };

    // Arithmetic with f64, forwarded to the type's `*Assign<f64>`.
    (@scalar [$($g:tt)*], $t:ty, $trt:ident, $mth:ident, $amth:ident) => {
        impl<$($g)*> $trt<f64> for $t {
            type Output = $t;
            #[inline(always)]
            fn $mth(mut self, c: f64) -> $t {
                self.$amth(c);
                self
            }
        }
        impl<$($g)*> $trt<f64> for &$t {
            type Output = $t;
            #[inline(always)]
            fn $mth(self, c: f64) -> $t {
                let mut out = *self;
                out.$amth(c);
                out
            }
        }
    };

    // Inside `impl DualNum`: `from_re` and `scale`.
    (@constructors) => {
        #[inline]
        fn from_re(re: f64) -> Self {
            Self::constant(re)
        }

        #[inline]
        fn scale(self, factor: &f64) -> Self {
            self * *factor
        }
    };

    // Inside `impl DualNum`: `powi` and `powf` with num-dual's special cases (`n` = 0, 1, 2:
    // one, the number itself, its square) and otherwise `$power(self, x, x^(n−3), n)`, the
    // type's chain rule for `xⁿ` at `x = re` from `x^(n−3)` (`n` as an `f64`).
    (@powers $power:expr) => {
        #[inline]
        fn powi(&self, n: i32) -> Self {
            match n {
                0 => Self::one(),
                1 => *self,
                2 => self * self,
                _ => {
                    let x = self.re;
                    ($power)(self, x, x.powi(n - 3), f64::from(n))
                }
            }
        }

        #[inline]
        fn powf(&self, n: f64) -> Self {
            if n == 0.0 {
                Self::one()
            } else if n == 1.0 {
                *self
            } else if (n - 2.0).abs() < f64::EPSILON {
                self * self
            } else {
                let x = self.re;
                ($power)(self, x, x.powf(n - 3.0), n)
            }
        }
    };

    // Inside `impl DualNum`: the functions composed from others (`tan = sin/cos`, `tanh`,
    // `atan2` from `atan` with the real part from `f64::atan2`, the spherical Bessel
    // functions with their small-argument series).
    (@elementary_by_composition) => {
        #[inline]
        fn tan(&self) -> Self {
            let (s, c) = self.sin_cos();
            s / c
        }

        #[inline]
        fn tanh(&self) -> Self {
            self.sinh() / self.cosh()
        }

        #[inline]
        fn atan2(&self, other: Self) -> Self {
            let mut out = (self / other).atan();
            out.re = self.re.atan2(other.re);
            out
        }

        #[inline]
        fn sph_j0(&self) -> Self {
            if self.re.abs() < f64::EPSILON {
                Self::one() - self * self / 6.0
            } else {
                self.sin() / self
            }
        }

        #[inline]
        fn sph_j1(&self) -> Self {
            if self.re.abs() < f64::EPSILON {
                *self / 3.0
            } else {
                let (s, c) = self.sin_cos();
                (s - self * c) / (self * self)
            }
        }

        #[inline]
        fn sph_j2(&self) -> Self {
            if self.re.abs() < f64::EPSILON {
                self * self / 15.0
            } else {
                let (s, c) = self.sin_cos();
                let x2 = self * self;
                ((s - self * c) * 3.0 - x2 * s) / (x2 * self)
            }
        }
    };

    (@from_primitive [$($g:tt)*], $t:ty, $($mth:ident: $p:ty),*) => {
        impl<$($g)*> FromPrimitive for $t {
            $(
                #[inline(always)]
                fn $mth(n: $p) -> Option<Self> {
                    f64::$mth(n).map(Self::constant)
                }
            )*
        }
    };
}

/// Test cases shared by the flat duals' tests: each case runs on a flat dual and on its
/// num-dual counterpart (`FlatDual<3>` and `DualSVec64<3>`, `FlatDual2<3, 6>` and
/// `Dual2SVec64<3>`), and the tests compare the two results.
#[cfg(test)]
pub(crate) mod cases {
    use num_dual::DualNum;
    use std::iter::Product;
    use std::ops::Mul;

    /// A unary case: its name, the function and the points to evaluate it at.
    pub(crate) type Unary<T> = (&'static str, fn(T) -> T, &'static [f64]);

    /// Points anywhere on the real line.
    pub(crate) const GENERAL: &[f64] = &[-2.3, -0.7, 0.3, 1.1, 4.2];
    /// Points where `sqrt`, `ln`, … are defined.
    pub(crate) const POSITIVE: &[f64] = &[0.05, 0.3, 1.1, 4.2, 17.0];
    /// Points inside `(−1, 1)` (`asin`, `atanh`, `ln_1p`).
    pub(crate) const UNIT: &[f64] = &[-0.9, -0.3, 0.2, 0.75];
    /// Points above 1 (`acosh`).
    pub(crate) const ABOVE_ONE: &[f64] = &[1.05, 2.0, 7.5];

    /// Every elementary function of `DualNum` and the arithmetic with an `f64`, `cbrt` at
    /// `cbrt_points`.
    pub(crate) fn unary<T: DualNum<Primitive = f64, InnerDual = f64> + Copy>(
        cbrt_points: &'static [f64],
    ) -> Vec<Unary<T>> {
        let (general, positive, unit, above_one) = (GENERAL, POSITIVE, UNIT, ABOVE_ONE);
        vec![
            ("recip", |x| x.recip(), general),
            ("inv", |x| x.inv(), general),
            ("sqrt", |x| x.sqrt(), positive),
            ("cbrt", |x| x.cbrt(), cbrt_points),
            ("exp", |x| x.exp(), general),
            ("exp2", |x| x.exp2(), general),
            ("exp_m1", |x| x.exp_m1(), general),
            ("ln", |x| x.ln(), positive),
            ("log2", |x| x.log2(), positive),
            ("log10", |x| x.log10(), positive),
            ("log3.7", |x| x.log(3.7), positive),
            ("ln_1p", |x| x.ln_1p(), unit),
            ("sin", |x| x.sin(), general),
            ("cos", |x| x.cos(), general),
            ("tan", |x| x.tan(), general),
            ("sin_cos.0", |x| x.sin_cos().0, general),
            ("sin_cos.1", |x| x.sin_cos().1, general),
            ("asin", |x| x.asin(), unit),
            ("acos", |x| x.acos(), unit),
            ("atan", |x| x.atan(), general),
            ("sinh", |x| x.sinh(), general),
            ("cosh", |x| x.cosh(), general),
            ("tanh", |x| x.tanh(), general),
            ("asinh", |x| x.asinh(), general),
            ("acosh", |x| x.acosh(), above_one),
            ("atanh", |x| x.atanh(), unit),
            ("sph_j0", |x| x.sph_j0(), general),
            ("sph_j1", |x| x.sph_j1(), general),
            ("sph_j2", |x| x.sph_j2(), general),
            ("powi0", |x| x.powi(0), general),
            ("powi1", |x| x.powi(1), general),
            ("powi2", |x| x.powi(2), general),
            ("powi3", |x| x.powi(3), general),
            ("powi5", |x| x.powi(5), general),
            ("powi-1", |x| x.powi(-1), general),
            ("powi-3", |x| x.powi(-3), general),
            ("powf0", |x| x.powf(0.0), positive),
            ("powf1", |x| x.powf(1.0), positive),
            ("powf2", |x| x.powf(2.0), positive),
            ("powf2.5", |x| x.powf(2.5), positive),
            ("powf-0.3", |x| x.powf(-0.3), positive),
            ("abs", |x| x.abs(), general),
            ("signum", |x| x.signum(), general),
            ("neg", |x| -x, general),
            ("scale", |x| x.scale(&-1.7), general),
            ("x+c", |x| x + 0.4, general),
            ("x-c", |x| x - 0.4, general),
            ("x*c", |x| x * 0.4, general),
            ("x/c", |x| x / 0.4, general),
            ("mul_add", |x| x.mul_add(x, x), general),
        ]
    }

    /// The binary operations on `(a, b)`, named: the operators (by value and by reference),
    /// `atan2`, `powd`, `mul_add`, a chain of every assignment operator, `sum` and `product`.
    #[allow(clippy::op_ref)]
    pub(crate) fn binary<T>(a: T, b: T) -> Vec<(&'static str, T)>
    where
        T: DualNum<Primitive = f64, InnerDual = f64> + Copy + for<'r> Product<&'r T>,
        for<'r> &'r T: Mul<&'r T, Output = T>,
    {
        let mut c = a;
        c += b;
        c *= b;
        c -= a;
        c /= b;
        c += 1.5;
        c *= -2.0;
        c -= 0.25;
        c /= 3.0;
        vec![
            ("add", a + b),
            ("sub", a - b),
            ("mul", a * b),
            ("div", a / b),
            // The by-reference `Mul` impl (num-dual requires it), on purpose.
            ("mul ref", &a * &b),
            ("atan2", a.atan2(b)),
            ("powd", a.powd(b.abs())),
            ("mul_add", a.mul_add(b, a)),
            ("assign ops", c),
            ("sum", [a, b, a].into_iter().sum()),
            ("product", [a, b, a].iter().product()),
        ]
    }
}
