//! Dryden turbulence, MIL-F-8785C low altitude (model.md §10): forming
//! filters on white noise, discretised exactly at the simulation step.
//!
//! Scales and intensities at height `h` (feet, clipped to 10..1000):
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`, `sigma_w = 0.1
//! W20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`. With
//! `tau = L / V` (`V` the airspeed), the longitudinal component is a
//! first-order process (`H_u ~ 1 / (1 + tau s)`) and the lateral and
//! vertical ones second-order (`H ~ (1 + sqrt(3) tau s) / (1 + tau s)^2`).
//! Each filter here has unit stationary variance and its output is scaled
//! by the current `sigma`, so a change of height changes the intensity at
//! once and the time scale through the filter.

/// Feet in a metre's unit.
const FOOT: f64 = 0.3048;

/// The turbulence's scales \[m\] and intensities \[m/s\] at a height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// `L_u = L_v` \[m\].
    pub l_uv: f64,
    /// `L_w` \[m\].
    pub l_w: f64,
    /// `sigma_u = sigma_v` \[m/s\].
    pub sigma_uv: f64,
    /// `sigma_w` \[m/s\].
    pub sigma_w: f64,
}

/// MIL-F-8785C's low-altitude scales and intensities at height `height`
/// \[m\] above the ground for the wind speed at 20 ft `w20` \[m/s\].
pub fn scales(height: f64, w20: f64) -> Scales {
    let h = (height / FOOT).clamp(10.0, 1000.0);
    let d = 0.177 + 0.000823 * h;
    let sigma_w = 0.1 * w20;
    Scales {
        l_uv: h / libm::pow(d, 1.2) * FOOT,
        l_w: h * FOOT,
        sigma_uv: sigma_w / libm::pow(d, 0.4),
        sigma_w,
    }
}

/// `int_0^h s^n e^{-c s} ds` for `n` = 0, 1, 2, by its series where `c h`
/// is small (the closed form cancels there) and in closed form elsewhere.
fn moments(c: f64, h: f64) -> [f64; 3] {
    let x = c * h;
    if x < 0.5 {
        let mut out = [0.0; 3];
        for (n, o) in out.iter_mut().enumerate() {
            // sum_k (-x)^k / (k! (n + k + 1)) h^(n+1)
            let (mut term, mut sum) = (1.0, 0.0);
            for k in 0..30 {
                sum += term / (n + k + 1) as f64;
                term *= -x / (k + 1) as f64;
            }
            *o = sum * libm::pow(h, (n + 1) as f64);
        }
        out
    } else {
        let e = libm::exp(-x);
        [
            (1.0 - e) / c,
            (1.0 - e * (1.0 + x)) / (c * c),
            (2.0 - e * (2.0 + 2.0 * x + x * x)) / (c * c * c),
        ]
    }
}

/// The exact one-step map of a filter with time constant `tau` \[s\] over a
/// step `dt` \[s\]: the state transition and the Cholesky factor of the
/// step's noise covariance (unit stationary output variance).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Step2 {
    phi: [[f64; 2]; 2],
    chol: [[f64; 2]; 2],
    /// Output `y = c0 x1 + c1 x2`.
    c: [f64; 2],
}

/// The second-order filter `(1 + sqrt(3) tau s) / (1 + tau s)^2` as
/// `x1' = x2, x2' = -p^2 x1 - 2 p x2 + w`, `y = (x1 + sqrt(3) tau x2) /
/// tau^2`, `p = 1 / tau`: its stationary output variance is `q / tau` for
/// white noise of intensity `q`, so `q = tau` gives unit variance.
fn step2(tau: f64, dt: f64) -> Step2 {
    let p = 1.0 / tau;
    let e = libm::exp(-p * dt);
    let phi = [
        [e * (1.0 + p * dt), e * dt],
        [-e * p * p * dt, e * (1.0 - p * dt)],
    ];
    let q = tau;
    let [i0, i1, i2] = moments(2.0 * p, dt);
    let q11 = q * i2;
    let q12 = q * (i1 - p * i2);
    let q22 = q * (i0 - 2.0 * p * i1 + p * p * i2);
    let l11 = libm::sqrt(q11.max(0.0));
    let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
    let l22 = libm::sqrt((q22 - l21 * l21).max(0.0));
    Step2 {
        phi,
        chol: [[l11, 0.0], [l21, l22]],
        c: [1.0 / (tau * tau), libm::sqrt(3.0) / tau],
    }
}

/// The three filters' states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dryden {
    u: f64,
    v: [f64; 2],
    w: [f64; 2],
}

/// One step's unit normal draws: one for `u`, two each for `v` and `w`.
pub type Draws = [f64; 5];

/// The turbulence velocity \[m/s\] along, across and down.
pub type Gust3 = [f64; 3];

impl Dryden {
    /// The filters in their stationary state, drawn from `draws` (unit
    /// normals), for the time constants `tau_u`, `tau_v`, `tau_w` \[s\].
    pub fn stationary(draws: &Draws, [tau_v, tau_w]: [f64; 2]) -> Self {
        // stationary state covariance (unit output variance, q = tau):
        // var(x1) = q / (4 p^3) = tau^4 / 4, var(x2) = q / (4 p) = tau^2 / 4
        let state = |tau: f64, a: f64, b: f64| [0.5 * tau * tau * a, 0.5 * tau * b];
        Self {
            u: draws[0],
            v: state(tau_v, draws[1], draws[2]),
            w: state(tau_w, draws[3], draws[4]),
        }
    }

    /// Advances the filters by `dt` \[s\] at height `height` \[m\] and
    /// airspeed `airspeed` \[m/s\] for `w20` \[m/s\], with the step's unit
    /// normal draws; returns the turbulence (along, across, down) \[m/s\].
    pub fn step(&mut self, dt: f64, height: f64, airspeed: f64, w20: f64, draws: &Draws) -> Gust3 {
        let sc = scales(height, w20);
        let v = airspeed.max(1.0);
        let a = libm::exp(-dt * v / sc.l_uv);
        self.u = a * self.u + libm::sqrt(1.0 - a * a) * draws[0];
        let advance = |x: &mut [f64; 2], tau: f64, n1: f64, n2: f64| {
            let s = step2(tau, dt);
            let (x1, x2) = (x[0], x[1]);
            x[0] = s.phi[0][0] * x1 + s.phi[0][1] * x2 + s.chol[0][0] * n1;
            x[1] = s.phi[1][0] * x1 + s.phi[1][1] * x2 + s.chol[1][0] * n1 + s.chol[1][1] * n2;
            s.c[0] * x[0] + s.c[1] * x[1]
        };
        let yv = advance(&mut self.v, sc.l_uv / v, draws[1], draws[2]);
        let yw = advance(&mut self.w, sc.l_w / v, draws[3], draws[4]);
        [sc.sigma_uv * self.u, sc.sigma_uv * yv, sc.sigma_w * yw]
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// The step's noise covariance is the stationary covariance minus its
    /// image through the transition (`P = Phi P Phi^T + Q` for the
    /// stationary `P`), the identity of an exact discretisation.
    #[test]
    fn second_order_step_keeps_the_stationary_covariance() {
        for (tau, dt) in [(13.4, 0.01), (0.67, 0.01), (3.3, 0.5), (1.0, 2.0)] {
            let s = step2(tau, dt);
            let p = [[tau.powi(4) / 4.0, 0.0], [0.0, tau * tau / 4.0]];
            let l = s.chol;
            let q = [
                [l[0][0] * l[0][0], l[0][0] * l[1][0]],
                [l[0][0] * l[1][0], l[1][0] * l[1][0] + l[1][1] * l[1][1]],
            ];
            for r in 0..2 {
                for c in 0..2 {
                    let mut phpt = 0.0;
                    for i in 0..2 {
                        for j in 0..2 {
                            phpt += s.phi[r][i] * p[i][j] * s.phi[c][j];
                        }
                    }
                    let scale = p[r][r].max(p[c][c]);
                    let err = (phpt + q[r][c] - p[r][c]).abs() / scale;
                    assert!(err < 1e-12, "tau {tau} dt {dt} ({r}, {c}): {err:e}");
                }
            }
            // and the output's variance is 1
            let c = s.c;
            let var = c[0] * c[0] * p[0][0] + c[1] * c[1] * p[1][1];
            assert!((var - 1.0).abs() < 1e-12, "{var}");
        }
    }

    /// The moments' series and closed form meet where they switch.
    #[test]
    fn moments_are_continuous() {
        let (c, h) = (2.0, 0.25);
        let below = moments(c, h * (1.0 - 1e-9));
        let above = moments(c, h * (1.0 + 1e-9));
        for (a, b) in below.iter().zip(above) {
            assert!((a - b).abs() < 1e-8 * b.abs(), "{a} {b}");
        }
    }

    /// MIL-F-8785C's scales at 50 ft and 1000 ft for W20 = 15 kt.
    #[test]
    fn scales_follow_the_standard() {
        let w20 = 15.0 * 0.514444;
        let s = scales(50.0 * FOOT, w20);
        let d: f64 = 0.177 + 0.000823 * 50.0;
        assert!((s.l_w - 50.0 * FOOT).abs() < 1e-12);
        assert!((s.l_uv / FOOT - 50.0 / d.powf(1.2)).abs() < 1e-9);
        assert!((s.sigma_uv - 0.1 * w20 / d.powf(0.4)).abs() < 1e-12);
        // clipped at 10 ft below and 1000 ft above
        assert_eq!(scales(0.0, w20), scales(10.0 * FOOT, w20));
        assert_eq!(scales(1e6, w20), scales(1000.0 * FOOT, w20));
    }
}
