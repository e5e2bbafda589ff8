//! Derivative rules shared by [`crate::Jet`] and [`crate::DynJet`].
//!
//! Both types expose `chain1` (apply a unary function given f(v) and f'(v)) and
//! `chain2` (combine two operands given the partials), and the macro below derives
//! the operators and every [`crate::Scalar`] function from those two primitives, so
//! each rule is written exactly once.

/// Implements operators (with `Self` and `f64` on either side) and [`crate::Scalar`]
/// for a dual-number type with `constant`, `val`, `chain1` and `chain2` methods.
macro_rules! impl_dual {
    ([$($gen:tt)*] $ty:ty) => {
        impl<$($gen)*> ::std::ops::Add for $ty {
            type Output = Self;
            fn add(self, o: Self) -> Self { let v = self.val() + o.val(); self.chain2(o, v, 1.0, 1.0) }
        }
        impl<$($gen)*> ::std::ops::Sub for $ty {
            type Output = Self;
            fn sub(self, o: Self) -> Self { let v = self.val() - o.val(); self.chain2(o, v, 1.0, -1.0) }
        }
        impl<$($gen)*> ::std::ops::Mul for $ty {
            type Output = Self;
            fn mul(self, o: Self) -> Self {
                let (a, b) = (self.val(), o.val());
                self.chain2(o, a * b, b, a)
            }
        }
        impl<$($gen)*> ::std::ops::Div for $ty {
            type Output = Self;
            fn div(self, o: Self) -> Self {
                let (a, b) = (self.val(), o.val());
                let q = a / b;
                self.chain2(o, q, 1.0 / b, -q / b)
            }
        }
        impl<$($gen)*> ::std::ops::Neg for $ty {
            type Output = Self;
            fn neg(self) -> Self { let v = -self.val(); self.chain1(v, -1.0) }
        }
        impl<$($gen)*> ::std::ops::Add<f64> for $ty {
            type Output = Self;
            fn add(self, c: f64) -> Self { let v = self.val() + c; self.chain1(v, 1.0) }
        }
        impl<$($gen)*> ::std::ops::Sub<f64> for $ty {
            type Output = Self;
            fn sub(self, c: f64) -> Self { let v = self.val() - c; self.chain1(v, 1.0) }
        }
        impl<$($gen)*> ::std::ops::Mul<f64> for $ty {
            type Output = Self;
            fn mul(self, c: f64) -> Self { let v = self.val() * c; self.chain1(v, c) }
        }
        impl<$($gen)*> ::std::ops::Div<f64> for $ty {
            type Output = Self;
            fn div(self, c: f64) -> Self { let v = self.val() / c; self.chain1(v, 1.0 / c) }
        }
        impl<$($gen)*> ::std::ops::Add<$ty> for f64 {
            type Output = $ty;
            fn add(self, j: $ty) -> $ty { j + self }
        }
        impl<$($gen)*> ::std::ops::Sub<$ty> for f64 {
            type Output = $ty;
            fn sub(self, j: $ty) -> $ty { let v = self - j.val(); j.chain1(v, -1.0) }
        }
        impl<$($gen)*> ::std::ops::Mul<$ty> for f64 {
            type Output = $ty;
            fn mul(self, j: $ty) -> $ty { j * self }
        }
        impl<$($gen)*> ::std::ops::Div<$ty> for f64 {
            type Output = $ty;
            fn div(self, j: $ty) -> $ty {
                let b = j.val();
                let q = self / b;
                j.chain1(q, -q / b)
            }
        }
        impl<$($gen)*> ::std::ops::AddAssign for $ty {
            fn add_assign(&mut self, o: Self) { *self = *self + o; }
        }
        impl<$($gen)*> ::std::ops::SubAssign for $ty {
            fn sub_assign(&mut self, o: Self) { *self = *self - o; }
        }
        impl<$($gen)*> ::std::ops::MulAssign for $ty {
            fn mul_assign(&mut self, o: Self) { *self = *self * o; }
        }
        impl<$($gen)*> ::std::ops::DivAssign for $ty {
            fn div_assign(&mut self, o: Self) { *self = *self / o; }
        }
        impl<$($gen)*> PartialEq for $ty {
            fn eq(&self, o: &Self) -> bool { self.val() == o.val() }
        }
        impl<$($gen)*> PartialOrd for $ty {
            fn partial_cmp(&self, o: &Self) -> Option<::std::cmp::Ordering> {
                self.val().partial_cmp(&o.val())
            }
        }
        impl<$($gen)*> $crate::Scalar for $ty {
            fn from_f64(v: f64) -> Self { Self::constant(v) }
            fn value(&self) -> f64 { self.val() }
            fn sin(self) -> Self { let v = self.val(); self.chain1(v.sin(), v.cos()) }
            fn cos(self) -> Self { let v = self.val(); self.chain1(v.cos(), -v.sin()) }
            fn tan(self) -> Self { let t = self.val().tan(); self.chain1(t, 1.0 + t * t) }
            fn asin(self) -> Self {
                let v = self.val();
                self.chain1(v.asin(), 1.0 / (1.0 - v * v).sqrt())
            }
            fn acos(self) -> Self {
                let v = self.val();
                self.chain1(v.acos(), -1.0 / (1.0 - v * v).sqrt())
            }
            fn atan(self) -> Self { let v = self.val(); self.chain1(v.atan(), 1.0 / (1.0 + v * v)) }
            fn atan2(self, x: Self) -> Self {
                let (yv, xv) = (self.val(), x.val());
                let r2 = xv * xv + yv * yv;
                self.chain2(x, yv.atan2(xv), xv / r2, -yv / r2)
            }
            fn exp(self) -> Self { let e = self.val().exp(); self.chain1(e, e) }
            fn ln(self) -> Self { let v = self.val(); self.chain1(v.ln(), 1.0 / v) }
            fn sqrt(self) -> Self { let s = self.val().sqrt(); self.chain1(s, 0.5 / s) }
            fn powi(self, n: i32) -> Self {
                let v = self.val();
                if n == 0 { return self.chain1(1.0, 0.0); }
                self.chain1(v.powi(n), n as f64 * v.powi(n - 1))
            }
            fn powf(self, p: f64) -> Self {
                let v = self.val();
                if p == 0.0 { return self.chain1(1.0, 0.0); }
                self.chain1(v.powf(p), p * v.powf(p - 1.0))
            }
            fn pow(self, p: Self) -> Self {
                let (a, b) = (self.val(), p.val());
                let f = a.powf(b);
                let db = if f == 0.0 { 0.0 } else { f * a.ln() };
                let da = if b == 0.0 { 0.0 } else { b * a.powf(b - 1.0) };
                self.chain2(p, f, da, db)
            }
            fn abs(self) -> Self {
                let v = self.val();
                let s = if v > 0.0 { 1.0 } else if v < 0.0 { -1.0 } else { 0.0 };
                self.chain1(v.abs(), s)
            }
            fn tanh(self) -> Self { let t = self.val().tanh(); self.chain1(t, 1.0 - t * t) }
        }
    };
}

pub(crate) use impl_dual;
