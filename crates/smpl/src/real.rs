//! The float types the vertex stage runs in: f64 for optimisation, f32 for batched passes.

/// A faer-compatible real scalar convertible from/to f64.
pub trait Real: faer::traits::RealField + Copy + Send + Sync + 'static {
    /// `x` rounded to this type (exact for f64).
    fn from_f64(x: f64) -> Self;
    /// `self` widened to f64 (exact).
    fn to_f64(self) -> f64;
    /// The square root (normalising the blended dual quaternion of DQBS).
    fn sqrt(self) -> Self;
    /// self · a + b, fused (a single instruction where the CPU has FMA).
    fn mul_add(self, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
}
