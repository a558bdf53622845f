//! Eight contacts handled as one: the lanes of the vector pair loop ([`crate::engine::forces`]).
//!
//! [`V8`] is eight f64 in one AVX-512 register and [`M8`] a mask of eight lanes. Every
//! operation is the IEEE operation of the scalar code on each lane — no fused multiply-add, no
//! reassociation, max/min with the x86 semantics the scalar code compiles to — so a computation
//! on lanes gives, lane by lane, the scalar computation's result bit for bit (tested:
//! `lanes::lane_arithmetic_equals_scalar_arithmetic_bit_for_bit`,
//! `determinism::every_encoding_of_the_pair_loop_and_the_kick_gives_bit_identical_results`).
//!
//! # Safety
//! A `V8` exists only where the CPU has AVX-512 (F, DQ): the ways to make one from nothing
//! ([`V8::from_array`], [`V8::from_raw`], [`V8::gather`]) are `unsafe`, and everything else needs a `V8` already
//! (`x.splat(c)`, operations with an f64 operand), so holding one proves the instructions exist.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Eight f64 lanes.
#[derive(Clone, Copy, Debug)]
pub struct V8(__m512d);

/// Eight booleans, bit k for lane k.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct M8(pub u8);

const SIGN: u64 = 1 << 63;

impl V8 {
    /// The lanes of `a`.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and DQ.
    #[inline(always)]
    pub unsafe fn from_array(a: [f64; 8]) -> V8 {
        unsafe { V8(_mm512_loadu_pd(a.as_ptr())) }
    }

    /// Lane k is `*base.add(index[k] * stride)` (f64 units).
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and DQ, and every address must be a readable f64.
    #[inline(always)]
    pub unsafe fn gather(index: __m512i, base: *const f64) -> V8 {
        unsafe { V8(_mm512_i64gather_pd::<8>(index, base as _)) }
    }

    /// The register itself.
    #[inline(always)]
    pub fn raw(self) -> __m512d {
        self.0
    }

    /// A register's lanes.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and DQ.
    #[inline(always)]
    pub unsafe fn from_raw(v: __m512d) -> V8 {
        V8(v)
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 8] {
        let mut a = [0.0; 8];
        // SAFETY: a V8 exists, so the CPU has AVX-512; `a` holds eight f64.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) };
        a
    }

    /// Lanes from an array (`self` only shows that AVX-512 is there).
    #[inline(always)]
    pub fn like(self, a: [f64; 8]) -> V8 {
        // SAFETY: a V8 exists, so the CPU has AVX-512.
        unsafe { V8::from_array(a) }
    }

    /// Every lane `x` (`self` only shows that AVX-512 is there).
    #[inline(always)]
    pub fn splat(self, x: f64) -> V8 {
        // SAFETY: a V8 exists, so the CPU has AVX-512.
        unsafe { V8(_mm512_set1_pd(x)) }
    }

    /// √x per lane (correctly rounded, as `f64::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> V8 {
        // SAFETY: a V8 exists, so the CPU has AVX-512.
        unsafe { V8(_mm512_sqrt_pd(self.0)) }
    }

    /// |x| per lane.
    #[inline(always)]
    pub fn abs(self) -> V8 {
        // SAFETY: as above.
        unsafe { V8(_mm512_abs_pd(self.0)) }
    }

    /// The magnitude of `self` with the sign of `sign`, per lane (`f64::copysign`).
    #[inline(always)]
    pub fn copysign(self, sign: V8) -> V8 {
        // SAFETY: as above.
        unsafe {
            let m = _mm512_set1_epi64(SIGN as i64);
            let a = _mm512_andnot_si512(m, _mm512_castpd_si512(self.0));
            let s = _mm512_and_si512(m, _mm512_castpd_si512(sign.0));
            V8(_mm512_castsi512_pd(_mm512_or_si512(a, s)))
        }
    }

    /// `if a > b { a } else { b }` per lane (x86 max: b when either is NaN or both are zero),
    /// what the scalar code's `fast_max` and `x.max(0.0)` compile to.
    #[inline(always)]
    pub fn max(self, b: V8) -> V8 {
        // SAFETY: as above.
        unsafe { V8(_mm512_max_pd(self.0, b.0)) }
    }

    /// `if a < b { a } else { b }` per lane.
    #[inline(always)]
    pub fn min(self, b: V8) -> V8 {
        // SAFETY: as above.
        unsafe { V8(_mm512_min_pd(self.0, b.0)) }
    }

    /// a < b per lane (false for NaN).
    #[inline(always)]
    pub fn lt(self, b: V8) -> M8 {
        // SAFETY: as above.
        unsafe { M8(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, b.0)) }
    }

    /// a > b per lane (false for NaN).
    #[inline(always)]
    pub fn gt(self, b: V8) -> M8 {
        // SAFETY: as above.
        unsafe { M8(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0)) }
    }

    /// a ≥ b per lane (false for NaN).
    #[inline(always)]
    pub fn ge(self, b: V8) -> M8 {
        // SAFETY: as above.
        unsafe { M8(_mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, b.0)) }
    }

    /// The lanes that are NaN.
    #[inline(always)]
    pub fn is_nan(self) -> M8 {
        // SAFETY: as above.
        unsafe { M8(_mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, self.0)) }
    }
}

impl M8 {
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    pub fn select(self, a: V8, b: V8) -> V8 {
        // SAFETY: a V8 exists, so the CPU has AVX-512.
        unsafe { V8(_mm512_mask_blend_pd(self.0, b.0, a.0)) }
    }
    /// `if m { a } else { b }` per lane, for masks.
    #[inline(always)]
    pub fn select_mask(self, a: M8, b: M8) -> M8 {
        M8((self.0 & a.0) | (!self.0 & b.0))
    }
    /// Both, per lane.
    #[inline(always)]
    pub fn and(self, o: M8) -> M8 {
        M8(self.0 & o.0)
    }
    /// True when some lane is.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0 != 0
    }
    /// Lane k.
    #[inline(always)]
    pub fn get(self, k: usize) -> bool {
        self.0 >> k & 1 != 0
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for V8 {
            type Output = V8;
            #[inline(always)]
            fn $f(self, o: V8) -> V8 {
                // SAFETY: a V8 exists, so the CPU has AVX-512.
                unsafe { V8($intr(self.0, o.0)) }
            }
        }
        impl $tr<f64> for V8 {
            type Output = V8;
            #[inline(always)]
            fn $f(self, o: f64) -> V8 {
                self.$f(self.splat(o))
            }
        }
        impl $tr<V8> for f64 {
            type Output = V8;
            #[inline(always)]
            fn $f(self, o: V8) -> V8 {
                o.splat(self).$f(o)
            }
        }
    };
}
lane_op!(Add, add, _mm512_add_pd);
lane_op!(Sub, sub, _mm512_sub_pd);
lane_op!(Mul, mul, _mm512_mul_pd);
lane_op!(Div, div, _mm512_div_pd);

impl Neg for V8 {
    type Output = V8;
    #[inline(always)]
    fn neg(self) -> V8 {
        // SAFETY: a V8 exists, so the CPU has AVX-512.
        unsafe {
            let m = _mm512_set1_epi64(SIGN as i64);
            V8(_mm512_castsi512_pd(_mm512_xor_si512(
                m,
                _mm512_castpd_si512(self.0),
            )))
        }
    }
}
