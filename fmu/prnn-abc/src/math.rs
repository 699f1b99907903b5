//! The elementary functions of the law and the plants, in pure Rust, so that a trajectory does not
//! depend on where it is computed.
//!
//! `f64::sin`, `cos`, `exp` and `ln` call the C library of the platform: glibc on Linux (whose
//! results have changed between its versions), msvcrt on Windows, compiler-rt or nothing at all on
//! a microcontroller. Their last bits differ, and a closed loop carries such a difference on and
//! grows it. These functions come from the `libm` crate, a Rust port of musl's libm, and compute
//! the same bits on every target: they use only IEEE 754 addition, multiplication, division and
//! square root, which are correctly rounded everywhere, and Rust never contracts a multiplication
//! and an addition into a fused multiply-add on its own.
//!
//! The functions are also what lets the crate do without the standard library (`no_std`).
//!
//! Everything that is computed in the controller, the analytic plant and the rapier plant (which
//! also builds rapier with its `enhanced-determinism` feature) goes through here.

/// Sine and cosine of `x` (in rad), each equal to the bit to [`sin`] and [`cos`] of `x`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Sine of `x` (in rad).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` (in rad).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// The exponential `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// The square root of `x`, correctly rounded (IEEE 754), as the hardware instruction gives it;
/// here because `f64::sqrt` needs the standard library.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// The natural logarithm of `x`.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sin_cos` must give what `sin` and `cos` give, since the fused model derivative uses the one
    /// and the separate terms the others, and both must agree to the bit.
    #[test]
    fn sin_cos_equals_sin_and_cos_to_the_bit() {
        let mut x = -40.0_f64;
        while x < 40.0 {
            let (s, c) = sin_cos(x);
            assert_eq!(s.to_bits(), sin(x).to_bits(), "sin at {x:e}");
            assert_eq!(c.to_bits(), cos(x).to_bits(), "cos at {x:e}");
            x += 1.0e-3 * core::f64::consts::E;
        }
    }

    /// The functions agree with the host's to within an ulp or two: they are the same functions,
    /// with their own rounding (a guard against calling the wrong routine, not a test of libm).
    #[test]
    fn the_functions_are_within_two_ulps_of_the_host() {
        fn ulps(a: f64, b: f64) -> u64 {
            (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
        }
        let mut x = -10.0_f64;
        while x < 10.0 {
            assert!(ulps(sin(x), x.sin()) <= 2, "sin at {x:e}");
            assert!(ulps(cos(x), x.cos()) <= 2, "cos at {x:e}");
            assert!(ulps(exp(x), x.exp()) <= 2, "exp at {x:e}");
            if x > 0.0 {
                assert!(ulps(ln(x), x.ln()) <= 2, "ln at {x:e}");
            }
            x += 1.0e-3 * core::f64::consts::PI;
        }
    }
}
