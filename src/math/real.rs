//! The scalar type the CPU stepper is generic over.
//!
//! The stepper uses only the operations of [`Real`], so the same code runs in `f32` (to match the WGSL
//! kernels), in `f64` (the reference), and in [`FlopCounter`], an `f64` that counts every floating-point
//! operation it performs (the benchmark reports counted flops per step, not estimates).

use std::cell::Cell;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number, or a SIMD register of `LANES` of them that the stepper treats as that many independent
/// occupants: `f32`, `f64` and the counting [`FlopCounter`] have one lane; `wide::f32x8` and
/// `wide::f64x4` have 8 and 4. Every operation is lane-wise, and the stepper has no data-dependent
/// branch (comparisons go through [`Real::select_gt`]), so lanes never interact and a variant's result
/// does not depend on which lane, or which batch, it ran in.
pub trait Real:
    Copy
    + Debug
    + Default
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
    /// Number of independent values in one `Self`.
    const LANES: usize;
    /// The same value in every lane.
    fn from_f64(value: f64) -> Self;
    /// One value per lane (`values.len() == LANES`).
    fn from_lanes(values: &[f64]) -> Self;
    /// The value of lane `i`.
    fn lane(self, i: usize) -> f64;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// `(sin, cos)` together (one polynomial evaluation for the SIMD types).
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    fn atan2(self, other: Self) -> Self;
    fn asin(self) -> Self;
    fn abs(self) -> Self;
    fn max(self, other: Self) -> Self;
    fn min(self, other: Self) -> Self;
    /// Lane-wise `if self > other { then } else { otherwise }`.
    fn select_gt(self, other: Self, then: Self, otherwise: Self) -> Self;
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    #[inline]
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    /// The value of a one-lane `Self` (lane 0).
    #[inline]
    fn to_f64(self) -> f64 {
        self.lane(0)
    }
}

/// Scalars evaluate `sin`, `cos`, `atan2` and `asin` with the same polynomials as the SIMD types
/// (`wide`, after Agner Fog's vector class library), so that a variant gives bit-identical results
/// whether it runs alone or in any lane of a batch; the other operations are IEEE in both.
macro_rules! impl_real_for_float {
    ($t:ty, $simd:ty) => {
        impl Real for $t {
            const LANES: usize = 1;
            #[inline]
            fn from_f64(value: f64) -> Self {
                value as $t
            }
            #[inline]
            fn from_lanes(values: &[f64]) -> Self {
                values[0] as $t
            }
            #[inline]
            fn lane(self, _i: usize) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn sin(self) -> Self {
                self.sin_cos().0
            }
            #[inline]
            fn cos(self) -> Self {
                self.sin_cos().1
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                let (s, c) = <$simd>::splat(self).sin_cos();
                (s.to_array()[0], c.to_array()[0])
            }
            #[inline]
            fn atan2(self, other: Self) -> Self {
                <$simd>::splat(self).atan2(<$simd>::splat(other)).to_array()[0]
            }
            #[inline]
            fn asin(self) -> Self {
                <$simd>::splat(self).asin().to_array()[0]
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                if self > other { self } else { other }
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                if self < other { self } else { other }
            }
            #[inline]
            fn select_gt(self, other: Self, then: Self, otherwise: Self) -> Self {
                if self > other { then } else { otherwise }
            }
        }
    };
}
impl_real_for_float!(f32, wide::f32x8);
impl_real_for_float!(f64, wide::f64x4);

macro_rules! impl_real_for_simd {
    ($t:ty, $e:ty, $n:expr) => {
        impl Real for $t {
            const LANES: usize = $n;
            #[inline]
            fn from_f64(value: f64) -> Self {
                <$t>::splat(value as $e)
            }
            #[inline]
            fn from_lanes(values: &[f64]) -> Self {
                <$t>::new(std::array::from_fn(|i| values[i] as $e))
            }
            #[inline]
            fn lane(self, i: usize) -> f64 {
                self.to_array()[i] as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn sin(self) -> Self {
                <$t>::sin_cos(self).0
            }
            #[inline]
            fn cos(self) -> Self {
                <$t>::sin_cos(self).1
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                <$t>::sin_cos(self)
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
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline]
            fn select_gt(self, other: Self, then: Self, otherwise: Self) -> Self {
                self.simd_gt(other).bitselect(then, otherwise)
            }
        }
    };
}
/// Element `i` of the result holds `rows[l][i]` in lane `l`: `T::LANES` equally long rows of values,
/// one row per lane, as one row of lanes.
pub fn into_lanes<T: Real>(rows: &[&[f64]]) -> Vec<T> {
    debug_assert_eq!(rows.len(), T::LANES, "one row per lane");
    (0..rows[0].len()).map(|i| T::from_lanes(&rows.iter().map(|r| r[i]).collect::<Vec<_>>())).collect()
}

impl_real_for_simd!(wide::f32x8, f32, 8);
impl_real_for_simd!(wide::f64x4, f64, 4);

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
    const LANES: usize = 1;
    fn from_f64(value: f64) -> Self {
        FlopCounter(value)
    }
    fn from_lanes(values: &[f64]) -> Self {
        FlopCounter(values[0])
    }
    fn lane(self, _i: usize) -> f64 {
        self.0
    }
    fn max(self, other: Self) -> Self {
        Self::tick();
        if self > other { self } else { other }
    }
    fn min(self, other: Self) -> Self {
        Self::tick();
        if self < other { self } else { other }
    }
    fn select_gt(self, other: Self, then: Self, otherwise: Self) -> Self {
        Self::tick();
        if self > other { then } else { otherwise }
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_become_lanes() {
        let rows: [&[f64]; 4] = [&[1.0, 2.0], &[3.0, 4.0], &[5.0, 6.0], &[7.0, 8.0]];
        let packed: Vec<wide::f64x4> = into_lanes(&rows);
        assert_eq!(packed.len(), 2);
        for (l, row) in rows.iter().enumerate() {
            assert_eq!([packed[0].lane(l), packed[1].lane(l)], [row[0], row[1]]);
        }
    }

    #[test]
    fn simd_lanes_are_independent_and_select_is_lane_wise() {
        let a = wide::f64x4::from_lanes(&[1.0, -2.0, 3.0, -4.0]);
        let s = a.select_gt(f64x4_zero(), a * wide::f64x4::from_f64(10.0), wide::f64x4::from_f64(0.0));
        assert_eq!([s.lane(0), s.lane(1), s.lane(2), s.lane(3)], [10.0, 0.0, 30.0, 0.0]);
        let x = wide::f32x8::from_lanes(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]);
        for i in 0..8 {
            let v = [0.1f32, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8][i];
            assert!((x.sin().lane(i) - v.sin() as f64).abs() < 1e-6);
            assert!((x.cos().lane(i) - v.cos() as f64).abs() < 1e-6);
        }
    }

    fn f64x4_zero() -> wide::f64x4 {
        wide::f64x4::from_f64(0.0)
    }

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
