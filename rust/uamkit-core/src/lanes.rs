//! SIMD lanes: the number type the plant's arithmetic is generic over.
//!
//! [`Real`] is what the rigid-body derivative and RK4 ([`crate::plant`],
//! [`crate::integrate`]) need from a number: `+ - * /`, negation, `0`, `1`, constants.
//! It is implemented by `f64` (the scalar path) and by [`Lanes<N>`], `N` independent
//! `f64` values operated on element by element. The same generic code instantiated for
//! both makes the same IEEE operations in the same order on every lane (Rust never fuses
//! `a * b + c` unless `mul_add` is written, and `+ - * /` are correctly rounded on every
//! instruction set), so lane `i` of a lane computation equals the scalar computation on
//! the inputs of lane `i` bit for bit. What does not vectorise (transcendentals, the
//! loads, the arm's kinematics, the controllers) stays scalar per lane.
//!
//! The element-wise operations are plain loops over `[f64; N]`: compiled inside a
//! function with `#[target_feature(enable = "avx2")]` (resp. `"avx512f"`) LLVM turns
//! them into 256-bit (512-bit) vector instructions; elsewhere into SSE2 (x86-64) or NEON
//! (aarch64) pairs. [`Width::detect`] picks the widest the CPU runs, at run time, so one
//! binary serves every x86-64 and aarch64 machine (`sim::lanes` dispatches on it).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use nalgebra::Scalar;
use num_traits::{One, Zero};

/// A real number type the plant arithmetic is generic over: `f64` or [`Lanes<N>`].
pub trait Real:
    Scalar
    + Copy
    + Debug
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// The constant `v` in every lane.
    fn splat(v: f64) -> Self;

    /// `self`, but NaN in the lanes where `det` is zero or not finite (a singular
    /// matrix's inverse).
    fn nan_where_singular(self, det: Self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }

    #[inline(always)]
    fn nan_where_singular(self, det: Self) -> Self {
        if det == 0.0 || !det.is_finite() {
            f64::NAN
        } else {
            self
        }
    }
}

/// `N` independent `f64` values, operated on element by element.
#[derive(Clone, Copy, PartialEq, Debug)]
#[repr(transparent)]
pub struct Lanes<const N: usize>(pub [f64; N]);

impl<const N: usize> Lanes<N> {
    /// Lane `i`'s value of `f(i)` for every lane.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }

    /// The value of lane `i`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
}

macro_rules! binary {
    ($tr:ident, $f:ident, $atr:ident, $af:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, rhs: Self) -> Self {
                let mut out = self.0;
                for i in 0..N {
                    out[i] = self.0[i] $op rhs.0[i];
                }
                Lanes(out)
            }
        }
        impl<const N: usize> $atr for Lanes<N> {
            #[inline(always)]
            fn $af(&mut self, rhs: Self) {
                *self = *self $op rhs;
            }
        }
    };
}

binary!(Add, add, AddAssign, add_assign, +);
binary!(Sub, sub, SubAssign, sub_assign, -);
binary!(Mul, mul, MulAssign, mul_assign, *);
binary!(Div, div, DivAssign, div_assign, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|v| -v))
    }
}

impl<const N: usize> Zero for Lanes<N> {
    #[inline(always)]
    fn zero() -> Self {
        Lanes([0.0; N])
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl<const N: usize> One for Lanes<N> {
    #[inline(always)]
    fn one() -> Self {
        Lanes([1.0; N])
    }
}

impl<const N: usize> Real for Lanes<N> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; N])
    }

    #[inline(always)]
    fn nan_where_singular(self, det: Self) -> Self {
        nan_where_singular_lanes::<N, Self>(self, det)
    }
}

/// A lane vector: `N` `f64` lanes with [`Real`]'s element-wise arithmetic, to and from
/// an array (lane `i` is element `i`). [`Lanes<N>`] is the portable one; on x86-64
/// `x86::F64x2` / `F64x4` / `F64x8` hold the lanes in one SSE2 / AVX / AVX-512 register
/// value, which LLVM keeps in registers (an array of `f64` it splits into scalars and
/// shuffles back together).
pub trait LaneVec<const N: usize>: Real {
    /// The lanes `a`.
    fn from_array(a: [f64; N]) -> Self;
    /// The lanes as an array.
    fn to_array(self) -> [f64; N];
}

impl<const N: usize> LaneVec<N> for Lanes<N> {
    #[inline(always)]
    fn from_array(a: [f64; N]) -> Self {
        Lanes(a)
    }

    #[inline(always)]
    fn to_array(self) -> [f64; N] {
        self.0
    }
}

/// `self`, but NaN in the lanes where `det` is zero or not finite, lane by lane as
/// [`Real::nan_where_singular`] of `f64`.
#[inline(always)]
fn nan_where_singular_lanes<const N: usize, V: LaneVec<N>>(v: V, det: V) -> V {
    let (v, det) = (v.to_array(), det.to_array());
    V::from_array(std::array::from_fn(|i| v[i].nan_where_singular(det[i])))
}

/// Lane vectors in x86-64 registers.
///
/// Safety invariant: the arithmetic of [`F64x4`] needs AVX and that of [`F64x8`]
/// AVX-512F; they are only used inside `#[target_feature]` functions entered after
/// [`Width::detect`] found the feature (`sim::step_lanes`). [`F64x2`] needs SSE2, which
/// every x86-64 CPU has. Building and reading the values (arrays) needs nothing.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::{nan_where_singular_lanes, LaneVec, Real};
    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

    /// `$tr` (and `$atr`) of the register lane type `$name` by the intrinsic `$f`.
    macro_rules! simd_binary {
        ($name:ident, $tr:ident, $m:ident, $atr:ident, $am:ident, $f:ident) => {
            impl $tr for $name {
                type Output = Self;
                #[inline(always)]
                fn $m(self, rhs: Self) -> Self {
                    // SAFETY: the module's invariant (the CPU has the feature).
                    $name(unsafe { $f(self.0, rhs.0) })
                }
            }

            impl $atr for $name {
                #[inline(always)]
                fn $am(&mut self, rhs: Self) {
                    *self = $tr::$m(*self, rhs);
                }
            }
        };
    }

    macro_rules! simd_lanes {
        ($(#[$m:meta])* $name:ident, $n:literal, $v:ty,
         $add:ident, $sub:ident, $mul:ident, $div:ident, |$x:ident| $neg:expr) => {
            $(#[$m])*
            #[derive(Clone, Copy, Debug)]
            #[repr(transparent)]
            pub(crate) struct $name($v);

            impl PartialEq for $name {
                fn eq(&self, other: &Self) -> bool {
                    self.to_array() == other.to_array()
                }
            }

            impl LaneVec<$n> for $name {
                #[inline(always)]
                fn from_array(a: [f64; $n]) -> Self {
                    // SAFETY: the same size, and every bit pattern is valid for both.
                    $name(unsafe { std::mem::transmute::<[f64; $n], $v>(a) })
                }

                #[inline(always)]
                fn to_array(self) -> [f64; $n] {
                    // SAFETY: as in `from_array`.
                    unsafe { std::mem::transmute::<$v, [f64; $n]>(self.0) }
                }
            }

            simd_binary!($name, Add, add, AddAssign, add_assign, $add);
            simd_binary!($name, Sub, sub, SubAssign, sub_assign, $sub);
            simd_binary!($name, Mul, mul, MulAssign, mul_assign, $mul);
            simd_binary!($name, Div, div, DivAssign, div_assign, $div);

            impl Neg for $name {
                type Output = Self;
                /// The sign bit flipped, as `-x` of `f64` (not `0 - x`).
                #[inline(always)]
                fn neg(self) -> Self {
                    let $x = self.0;
                    // SAFETY: the module's invariant.
                    $name(unsafe { $neg })
                }
            }

            impl num_traits::Zero for $name {
                #[inline(always)]
                fn zero() -> Self {
                    Self::from_array([0.0; $n])
                }
                fn is_zero(&self) -> bool {
                    self.to_array().iter().all(|v| *v == 0.0)
                }
            }

            impl num_traits::One for $name {
                #[inline(always)]
                fn one() -> Self {
                    Self::from_array([1.0; $n])
                }
            }

            impl Real for $name {
                #[inline(always)]
                fn splat(v: f64) -> Self {
                    Self::from_array([v; $n])
                }

                #[inline(always)]
                fn nan_where_singular(self, det: Self) -> Self {
                    nan_where_singular_lanes::<$n, Self>(self, det)
                }
            }
        };
    }

    simd_lanes!(
        /// 2 lanes in an SSE2 register.
        F64x2, 2, __m128d, _mm_add_pd, _mm_sub_pd, _mm_mul_pd, _mm_div_pd,
        |x| _mm_xor_pd(x, _mm_set1_pd(-0.0))
    );

    simd_lanes!(
        /// 4 lanes in an AVX register (arithmetic needs AVX).
        F64x4, 4, __m256d, _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd,
        |x| _mm256_xor_pd(x, _mm256_set1_pd(-0.0))
    );

    /// AVX-512 (compilers from 1.89, `cfg(uamkit_avx512)` from `build.rs`; the MSRV
    /// compiler builds without it).
    #[cfg(uamkit_avx512)]
    #[allow(clippy::incompatible_msrv)]
    mod avx512 {
        use super::*;

        simd_lanes!(
            /// 8 lanes in an AVX-512 register (arithmetic needs AVX-512F).
            F64x8, 8, __m512d, _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd,
            |x| _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(x),
                _mm512_set1_epi64(i64::MIN)
            ))
        );
    }

    #[cfg(uamkit_avx512)]
    pub(crate) use avx512::F64x8;
}

/// How many vehicles a lane step advances at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Width {
    /// One at a time: the scalar path.
    Scalar,
    /// 2 lanes (SSE2 on x86-64, NEON on aarch64).
    X2,
    /// 4 lanes (AVX2's 256-bit registers; two 128-bit halves elsewhere).
    X4,
    /// 8 lanes (AVX-512's 512-bit registers).
    X8,
}

impl Width {
    /// Lanes per group.
    pub fn lanes(self) -> usize {
        match self {
            Width::Scalar => 1,
            Width::X2 => 2,
            Width::X4 => 4,
            Width::X8 => 8,
        }
    }

    /// The widest lanes this CPU runs natively: 8 with AVX-512F, 4 with AVX2, else 2
    /// (SSE2 on x86-64, NEON on aarch64; two `f64` per register). Detected once.
    pub fn detect() -> Width {
        static DETECTED: std::sync::OnceLock<Width> = std::sync::OnceLock::new();
        *DETECTED.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    return Width::X8;
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    return Width::X4;
                }
            }
            Width::X2
        })
    }

    /// The width `sim::run_batch` (and so every campaign) steps with unless told
    /// otherwise: the widest this CPU runs ([`Width::detect`]) if that is 4 or 8 lanes,
    /// else scalar steps. A batch's samples of one arm and rates read one shared arm
    /// table, and there 4 and 8 lanes were measured faster than scalar steps, 2 lanes not
    /// (`benchmarks/ANALYSIS.md`, "Lane-parallel stepping"); the results are the same bit
    /// for bit at every width.
    pub fn batch_default() -> Width {
        match Width::detect() {
            Width::X2 | Width::Scalar => Width::Scalar,
            wide => wide,
        }
    }

    /// The width the fleet (`sim::fleet::Fleet`) steps with unless told otherwise:
    /// [`Width::Scalar`]. Its vehicles compute their arm terms each by itself (no shared
    /// table), and there moving the terms into lanes costs about what the lanes save
    /// (0.9–1.0× the scalar physics steps per second, same section); `Fleet::set_width`
    /// opts in.
    pub fn fleet_default() -> Width {
        Width::Scalar
    }

    /// Whether this CPU runs `self` (every width runs everywhere; only the speed
    /// differs — the wider ones are emulated by narrower registers where missing).
    pub fn native(self) -> bool {
        self.lanes() <= Width::detect().lanes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_operations_are_the_scalar_ones_lane_by_lane() {
        let a = Lanes([1.5, -0.0, 3.0e-300, f64::MAX]);
        let b = Lanes([0.1, 0.0, 7.0, 2.0]);
        for i in 0..4 {
            let (x, y) = (a.lane(i), b.lane(i));
            assert_eq!((a + b).lane(i).to_bits(), (x + y).to_bits());
            assert_eq!((a - b).lane(i).to_bits(), (x - y).to_bits());
            assert_eq!((a * b).lane(i).to_bits(), (x * y).to_bits());
            assert_eq!((a / b).lane(i).to_bits(), (x / y).to_bits());
            assert_eq!((-a).lane(i).to_bits(), (-x).to_bits());
        }
        let mut c = a;
        c += b;
        c *= b;
        c -= a;
        c /= b;
        assert_eq!(c.lane(0), ((1.5 + 0.1) * 0.1 - 1.5) / 0.1);
        assert!(!Lanes([0.0, 1.0]).is_zero());
        assert!(Lanes::<3>::zero().is_zero());
        assert_eq!(Lanes::<2>::one(), Lanes::splat(1.0));
    }

    /// Every operation of the lane vector `V` equals the scalar one lane by lane, bit
    /// for bit (signed zeros, NaN, infinities, subnormals), and its array view is exact.
    fn check_lane_vector<const N: usize, V: LaneVec<N>>() {
        let pool = [
            1.5,
            -0.0,
            0.0,
            3.0e-300,
            f64::MAX,
            -7.25,
            f64::NAN,
            f64::INFINITY,
            5e-324,
            0.1,
            -2.0,
            1e300,
        ];
        for shift in 0..pool.len() {
            let a: [f64; N] = std::array::from_fn(|i| pool[(i + shift) % pool.len()]);
            let b: [f64; N] = std::array::from_fn(|i| pool[(3 * i + shift + 1) % pool.len()]);
            let (va, vb) = (V::from_array(a), V::from_array(b));
            assert_eq!(va.to_array().map(f64::to_bits), a.map(f64::to_bits));
            type Op = fn(f64, f64) -> f64;
            let ops: [(&str, V, Op); 5] = [
                ("+", va + vb, |x, y| x + y),
                ("-", va - vb, |x, y| x - y),
                ("*", va * vb, |x, y| x * y),
                ("/", va / vb, |x, y| x / y),
                ("neg", -va, |x, _| -x),
            ];
            for (name, got, f) in ops {
                let got = got.to_array();
                for i in 0..N {
                    assert_eq!(got[i].to_bits(), f(a[i], b[i]).to_bits(), "{name} lane {i}");
                }
            }
            let mut c = va;
            c += vb;
            c *= vb;
            c -= va;
            c /= vb;
            let c = c.to_array();
            for i in 0..N {
                let want = ((a[i] + b[i]) * b[i] - a[i]) / b[i];
                assert_eq!(c[i].to_bits(), want.to_bits(), "assign ops lane {i}");
            }
            let s = va.nan_where_singular(vb).to_array();
            for i in 0..N {
                let want = a[i].nan_where_singular(b[i]);
                assert_eq!(s[i].to_bits(), want.to_bits(), "singular lane {i}");
            }
        }
        assert_eq!(V::splat(2.5).to_array(), [2.5; N]);
        assert_eq!(V::zero().to_array().map(f64::to_bits), [0u64; N]);
        assert_eq!(V::one().to_array(), [1.0; N]);
        assert!(V::zero().is_zero() && !V::one().is_zero());
        let mut one_lane = [0.0; N];
        one_lane[N - 1] = 1.0;
        assert!(!V::from_array(one_lane).is_zero());
        assert!(V::from_array(one_lane) == V::from_array(one_lane));
        assert!(V::from_array(one_lane) != V::zero());
    }

    #[test]
    fn every_lane_vector_is_the_scalar_arithmetic_lane_by_lane() {
        check_lane_vector::<2, Lanes<2>>();
        check_lane_vector::<4, Lanes<4>>();
        check_lane_vector::<8, Lanes<8>>();
        #[cfg(target_arch = "x86_64")]
        {
            check_lane_vector::<2, x86::F64x2>();
            if std::arch::is_x86_feature_detected!("avx") {
                check_lane_vector::<4, x86::F64x4>();
            }
            #[cfg(uamkit_avx512)]
            if std::arch::is_x86_feature_detected!("avx512f") {
                check_lane_vector::<8, x86::F64x8>();
            }
        }
    }

    #[test]
    fn batches_default_to_the_widest_lanes_and_the_fleet_to_scalar_steps() {
        let wide = Width::detect().lanes() >= 4;
        let want = if wide { Width::detect() } else { Width::Scalar };
        assert_eq!(Width::batch_default(), want);
        assert_eq!(Width::fleet_default(), Width::Scalar);
    }

    #[test]
    fn the_detected_width_is_native_and_the_narrower_ones_too() {
        let w = Width::detect();
        assert!(w.native());
        assert!(Width::X2.native() && Width::Scalar.native());
        assert!(w.lanes() >= 2);
    }
}
