//! The scalar type the CPU stepper is generic over.
//!
//! The stepper uses only the operations of [`Real`], so the same code runs in `f32` (to match the WGSL
//! kernels), in `f64` (the reference), and in [`FlopCounter`], an `f64` that counts every floating-point
//! operation it performs (the benchmark reports counted flops per step, not estimates).

use std::cell::Cell;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f32`, `f64`, or the counting [`FlopCounter`].
pub trait Real:
    Copy
    + Debug
    + Default
    + PartialOrd
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    fn from_f64(value: f64) -> Self;
    fn to_f64(self) -> f64;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn atan2(self, other: Self) -> Self;
    fn asin(self) -> Self;
    fn abs(self) -> Self;
    fn is_finite(self) -> bool;
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    #[inline]
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        if self > other { self } else { other }
    }
    #[inline]
    fn min(self, other: Self) -> Self {
        if self < other { self } else { other }
    }
}

macro_rules! impl_real_for_float {
    ($t:ty) => {
        impl Real for $t {
            #[inline]
            fn from_f64(value: f64) -> Self {
                value as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline]
            fn atan2(self, other: Self) -> Self {
                <$t>::atan2(self, other)
            }
            #[inline]
            fn asin(self) -> Self {
                <$t>::asin(self)
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
        }
    };
}
impl_real_for_float!(f32);
impl_real_for_float!(f64);

thread_local! {
    static FLOPS: Cell<u64> = const { Cell::new(0) };
}

/// An `f64` that adds one to a thread-local counter for every arithmetic operation, square root,
/// trigonometric call and comparison-free `abs` it performs. Used by the flop-count benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
pub struct FlopCounter(pub f64);

impl FlopCounter {
    /// Floating-point operations counted on this thread since the last [`FlopCounter::reset`].
    pub fn count() -> u64 {
        FLOPS.with(|c| c.get())
    }
    pub fn reset() {
        FLOPS.with(|c| c.set(0));
    }
    #[inline]
    fn tick() {
        FLOPS.with(|c| c.set(c.get() + 1));
    }
}

macro_rules! counted_binop {
    ($trait:ident, $method:ident, $op:tt, $assign_trait:ident, $assign_method:ident) => {
        impl $trait for FlopCounter {
            type Output = Self;
            #[inline]
            fn $method(self, rhs: Self) -> Self {
                Self::tick();
                FlopCounter(self.0 $op rhs.0)
            }
        }
        impl $assign_trait for FlopCounter {
            #[inline]
            fn $assign_method(&mut self, rhs: Self) {
                Self::tick();
                self.0 = self.0 $op rhs.0;
            }
        }
    };
}
counted_binop!(Add, add, +, AddAssign, add_assign);
counted_binop!(Sub, sub, -, SubAssign, sub_assign);
counted_binop!(Mul, mul, *, MulAssign, mul_assign);

impl Div for FlopCounter {
    type Output = Self;
    #[inline]
    fn div(self, rhs: Self) -> Self {
        Self::tick();
        FlopCounter(self.0 / rhs.0)
    }
}

impl Neg for FlopCounter {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        FlopCounter(-self.0)
    }
}

impl Real for FlopCounter {
    fn from_f64(value: f64) -> Self {
        FlopCounter(value)
    }
    fn to_f64(self) -> f64 {
        self.0
    }
    fn sqrt(self) -> Self {
        Self::tick();
        FlopCounter(self.0.sqrt())
    }
    fn sin(self) -> Self {
        Self::tick();
        FlopCounter(self.0.sin())
    }
    fn cos(self) -> Self {
        Self::tick();
        FlopCounter(self.0.cos())
    }
    fn atan2(self, other: Self) -> Self {
        Self::tick();
        FlopCounter(self.0.atan2(other.0))
    }
    fn asin(self) -> Self {
        Self::tick();
        FlopCounter(self.0.asin())
    }
    fn abs(self) -> Self {
        FlopCounter(self.0.abs())
    }
    fn is_finite(self) -> bool {
        self.0.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flop_counter_counts_each_arithmetic_operation() {
        FlopCounter::reset();
        let a = FlopCounter(2.0);
        let b = FlopCounter(3.0);
        let c = a * b + a / b - b.sqrt();
        assert_eq!(FlopCounter::count(), 5);
        assert!((c.0 - (6.0 + 2.0 / 3.0 - 3f64.sqrt())).abs() < 1e-15);
    }
}
