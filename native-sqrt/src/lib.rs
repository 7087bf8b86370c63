//! `sqrt(x)` for `f64`, correctly rounded (IEEE 754), as `libm::sqrt` and `std`'s `f64::sqrt`.
//!
//! Why a crate of one function: `core` has no `f64::sqrt` on stable Rust, and `libm` issues a
//! legacy-SSE `sqrtsd` from inline assembly on x86-64. Inside code built for AVX (a build for
//! `x86-64-v3` or newer, where the compiler keeps the upper halves of the vector registers
//! dirty), that legacy instruction stalls: measured on the bench machines, half of the
//! controller's Cholesky factorisation time and about 8 % of its whole control step. The
//! SSE2 intrinsic used here is encoded by the compiler to match its surroundings (`vsqrtpd`
//! under AVX). The controller keeps `#![forbid(unsafe_code)]`; this crate's single `unsafe`
//! block is the intrinsic call, whose only precondition (SSE2) every x86-64 processor meets,
//! checked at compile time by the `cfg`. Other targets (the bare-metal flight build) use `libm`.
#![no_std]

/// Correctly rounded square root: NaN for negative or NaN input, `-0.0` for `-0.0`.
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        use core::arch::x86_64::{_mm_cvtsd_f64, _mm_set_sd, _mm_sqrt_pd};
        // SAFETY: the intrinsics need SSE2, which the cfg above guarantees at compile time;
        // they touch no memory.
        unsafe { _mm_cvtsd_f64(_mm_sqrt_pd(_mm_set_sd(x))) }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
    {
        libm::sqrt(x)
    }
}

#[cfg(test)]
mod tests {
    use super::sqrt;

    /// Bit for bit the same as libm's correctly rounded square root, on special values, on
    /// subnormals and on a sweep of normal numbers over the whole exponent range.
    #[test]
    fn equals_libm_bit_for_bit() {
        let special = [
            0.0,
            -0.0,
            1.0,
            2.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            5e-324,
            f64::MAX,
            f64::INFINITY,
        ];
        for x in special {
            assert_eq!(sqrt(x).to_bits(), libm::sqrt(x).to_bits(), "x = {x:e}");
        }
        for x in [-1.0, -5e-324, f64::NEG_INFINITY, f64::NAN] {
            assert!(sqrt(x).is_nan(), "x = {x:e}");
        }
        let mut bits = 0x0010_0000_0000_0001u64;
        let mut checked = 0;
        while bits < 0x7ff0_0000_0000_0000 {
            let x = f64::from_bits(bits);
            let r = sqrt(x);
            assert_eq!(r.to_bits(), libm::sqrt(x).to_bits(), "x = {x:e}");
            // Correct rounding: r is the double nearest to sqrt(x) (r^2 brackets x).
            let below = f64::from_bits(r.to_bits() - 1);
            let above = f64::from_bits(r.to_bits() + 1);
            assert!(below * below <= x && x <= above * above, "x = {x:e}");
            bits += 0x0000_1234_5678_9abd;
            checked += 1;
        }
        assert!(checked > 100_000);
    }
}
