//! Elementary functions of `f64`, in one place so the crate can take them
//! from the platform or from pure Rust.
//!
//! With the `std` feature they are the standard library's (the platform's C
//! library: on Linux glibc's, which a solve spends several times fewer
//! instructions in); without it, on `no_std` targets, the `libm` crate's.
//! Both are accurate to about an ulp; results agree to round-off, not bit
//! for bit.

macro_rules! unary {
    ($(#[$doc:meta] $name:ident: $std:ident, $libm:ident;)*) => {$(
        #[$doc]
        #[inline]
        pub fn $name(x: f64) -> f64 {
            #[cfg(feature = "std")]
            {
                x.$std()
            }
            #[cfg(not(feature = "std"))]
            {
                libm::$libm(x)
            }
        }
    )*};
}

unary! {
    /// Sine (radians).
    sin: sin, sin;
    /// Cosine (radians).
    cos: cos, cos;
    /// Square root (NaN below zero).
    sqrt: sqrt, sqrt;
    /// Arc sine (radians; NaN outside [-1, 1]).
    asin: asin, asin;
    /// Hyperbolic tangent.
    tanh: tanh, tanh;
    /// Natural logarithm (NaN below zero, -inf at zero).
    ln: ln, log;
    /// `exp(x) - 1`, accurate near zero.
    exp_m1: exp_m1, expm1;
    /// Absolute value.
    abs: abs, fabs;
    /// Smallest integer not below `x`.
    ceil: ceil, ceil;
}

/// Sine and cosine of `x` (radians), in that order.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(feature = "std")]
    {
        x.sin_cos()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sincos(x)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn functions_match_libm_to_round_off() {
        let xs = [-3.0, -1.0, -0.3, 0.0, 1e-9, 0.5, 0.99, 2.0, 40.0];
        for x in xs {
            let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(1.0);
            assert!(close(super::sin(x), libm::sin(x)));
            assert!(close(super::cos(x), libm::cos(x)));
            let (s, c) = super::sin_cos(x);
            assert!(close(s, libm::sin(x)) && close(c, libm::cos(x)));
            assert!(close(super::tanh(x), libm::tanh(x)));
            assert!(close(super::exp_m1(x), libm::expm1(x)));
            assert!(close(super::abs(x), libm::fabs(x)));
            assert!(close(super::ceil(x), libm::ceil(x)));
            let y = x.abs();
            assert!(close(super::sqrt(y), libm::sqrt(y)));
            if y > 0.0 {
                assert!(close(super::ln(y), libm::log(y)));
            }
            let s = x / 40.0;
            assert!(close(super::asin(s), libm::asin(s)));
        }
    }
}
