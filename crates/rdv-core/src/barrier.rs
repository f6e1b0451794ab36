//! The relaxed logarithmic barrier of Hauser and Saccon (solver.md §2)
//! and the margin reshaping for strongly non-convex constraints.

use crate::ad::Scalar;

/// `beta_delta(z)` with its first two derivatives: `-ln z` for `z > delta`,
/// and the C^2 quadratic `1/2 (((z - 2 delta)/delta)^2 - 1) - ln delta` below
/// (defined for infeasible points). `delta <= 0` gives the pure log barrier
/// (`+inf` at and below zero).
#[inline]
pub fn relaxed_log(z: f64, delta: f64) -> (f64, f64, f64) {
    let (d1, d2) = relaxed_log_slopes(z, delta);
    let (arg, rest) = relaxed_log_split(z, delta);
    (rest - libm::log(arg), d1, d2)
}

/// The value of [`relaxed_log`] as `rest - ln(arg)`, returned as `(arg,
/// rest)`: a sum over many margins then takes one logarithm (see
/// [`NegLogSum`]); the logarithms were 4 % of a solve's instructions.
#[inline]
pub fn relaxed_log_split(z: f64, delta: f64) -> (f64, f64) {
    if z > delta {
        (z, 0.0)
    } else if delta > 0.0 {
        let r = (z - 2.0 * delta) / delta;
        (delta, 0.5 * (r * r - 1.0))
    } else {
        (1.0, f64::INFINITY)
    }
}

/// A sum of `-ln a_i` over positive `a_i` with one logarithm at the end:
/// the running product is folded into the sum whenever it leaves
/// `[1e-150, 1e150]`, so it never under- or overflows. A NaN argument makes
/// the sum NaN; `+inf` makes it `-inf` (as `-ln` would).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NegLogSum {
    product: f64,
    sum: f64,
}

impl Default for NegLogSum {
    fn default() -> Self {
        Self {
            product: 1.0,
            sum: 0.0,
        }
    }
}

impl NegLogSum {
    /// Adds `-ln(a)`.
    #[inline]
    pub fn add(&mut self, a: f64) {
        self.product *= a;
        if !(1e-150..=1e150).contains(&self.product) {
            self.sum -= libm::log(self.product);
            self.product = 1.0;
        }
    }

    /// The sum so far.
    pub fn value(&self) -> f64 {
        self.sum - libm::log(self.product)
    }
}

/// The first two derivatives of [`relaxed_log`] alone (no logarithm: the
/// search direction needs only these).
#[inline]
pub fn relaxed_log_slopes(z: f64, delta: f64) -> (f64, f64) {
    if z > delta {
        (-1.0 / z, 1.0 / (z * z))
    } else if delta > 0.0 {
        ((z - 2.0 * delta) / (delta * delta), 1.0 / (delta * delta))
    } else {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
}

/// Reshapes a margin `z = -c`: `tanh(kappa z) / kappa` for `z > 0` and `z`
/// itself otherwise (solver.md §2). The division by `kappa` keeps the slope 1
/// at the bound, so near the bound the barrier is unchanged while deep inside
/// the feasible set its pull is bounded. Continuous to second order at 0
/// (`tanh''(0) = 0`).
pub fn reshape<S: Scalar>(margin: S, kappa: f64) -> S {
    let z = margin.re();
    if z > 0.0 && kappa > 0.0 {
        let t = libm::tanh(kappa * z);
        let d = 1.0 - t * t;
        margin.chain(t / kappa, d, -2.0 * kappa * t * d)
    } else {
        margin
    }
}

/// The elastic barrier for a constraint the initial state forces into
/// violation: `phi(z) = min_s [rho s - eps ln(s + z) - eps ln s]` over a slack
/// `s >= max(0, -z)`, with its first two derivatives in `z`.
///
/// In closed form (with `c = -z`, `a = eps / rho`):
/// `s = (c + 2a + sqrt(c^2 + 4a^2)) / 2`. It is smooth and convex, a log
/// barrier of weight `eps` deep inside the feasible set, and an exact L1
/// penalty `rho max(0, -z)` outside: its pull is bounded by `rho` however far
/// the constraint is violated, unlike the relaxed barrier's quadratic branch
/// (weight `eps / delta^2`), which stiffens without bound as `delta` shrinks
/// and then pushes every other constraint into violation.
pub fn elastic(z: f64, eps: f64, rho: f64) -> (f64, f64, f64) {
    let c = -z;
    let a = eps / rho;
    let r = libm::sqrt(c * c + 4.0 * a * a);
    // s and s - c without cancellation
    let (s, s_minus_c, one_minus_c_over_r) = if c >= 0.0 {
        let rc = 4.0 * a * a / (r + c); // r - c
        (0.5 * (c + 2.0 * a + r), a + 0.5 * rc, rc / r)
    } else {
        let rc = 4.0 * a * a / (r - c); // r + c
        (a + 0.5 * rc, 0.5 * (2.0 * a - c + r), (r - c) / r)
    };
    let value = rho * s - eps * libm::log(s_minus_c) - eps * libm::log(s);
    let d1 = -eps / s_minus_c;
    let d2 = eps * one_minus_c_over_r / (2.0 * s_minus_c * s_minus_c);
    (value, d1, d2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relaxed_log_is_c2_at_delta() {
        let d = 0.3;
        let (a, b) = (
            relaxed_log(d * (1.0 - 1e-12), d),
            relaxed_log(d * (1.0 + 1e-12), d),
        );
        assert!((a.0 - b.0).abs() < 1e-10 && (a.1 - b.1).abs() < 1e-9 && (a.2 - b.2).abs() < 1e-8);
        // defined and convex for infeasible points
        let (v, g, h) = relaxed_log(-2.0, d);
        assert!(v.is_finite() && g < 0.0 && h > 0.0);
    }

    #[test]
    fn neg_log_sum_matches_the_sum_of_logarithms() {
        // wide ranges, so the product is folded many times
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            let mut acc = NegLogSum::default();
            let mut direct = 0.0;
            for _ in 0..40 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let e = (rng % 600) as f64 - 300.0;
                let a = 1.7f64.powf(e * 0.5) * (1.0 + (rng >> 40) as f64 / 1e7);
                acc.add(a);
                direct -= libm::log(a);
            }
            assert!(
                (acc.value() - direct).abs() <= 1e-12 * direct.abs().max(1.0),
                "{} against {direct}",
                acc.value()
            );
        }
        let mut acc = NegLogSum::default();
        acc.add(f64::NAN);
        acc.add(2.0);
        assert!(acc.value().is_nan());
        let mut acc = NegLogSum::default();
        acc.add(f64::INFINITY);
        assert_eq!(acc.value(), f64::NEG_INFINITY);
        assert_eq!(NegLogSum::default().value(), 0.0);
    }

    #[test]
    fn elastic_is_the_minimum_over_the_slack() {
        let (eps, rho) = (1e-3, 2.0);
        for z in [-3.0, -0.5, -1e-3, 0.0, 1e-4, 0.2, 5.0] {
            let (v, d1, d2) = elastic(z, eps, rho);
            // brute-force minimum over s on a fine log grid
            let lo = if -z > 0.0 { -z } else { 0.0 };
            let mut best = f64::INFINITY;
            for i in 1..200_000 {
                let s = lo + 1e-9 * 1.0001f64.powi(i);
                let f = rho * s - eps * libm::log(s + z) - eps * libm::log(s);
                best = best.min(f);
            }
            assert!((v - best).abs() < 1e-7, "z {z}: {v} vs {best}");
            let h = 1e-6;
            let fd1 = (elastic(z + h, eps, rho).0 - elastic(z - h, eps, rho).0) / (2.0 * h);
            let fd2 = (elastic(z + h, eps, rho).1 - elastic(z - h, eps, rho).1) / (2.0 * h);
            assert!(
                (fd1 - d1).abs() < 1e-6 * (1.0 + d1.abs()),
                "z {z}: {fd1} vs {d1}"
            );
            assert!(
                (fd2 - d2).abs() < 1e-4 * (1.0 + d2.abs()),
                "z {z}: {fd2} vs {d2}"
            );
            // the pull is bounded by rho
            assert!(d1 < 0.0 && -d1 < rho && d2 > 0.0);
        }
    }
}
