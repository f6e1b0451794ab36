//! The simulator's Dryden turbulence against MIL-F-8785C (model.md §10):
//! over long seeded runs at constant height and airspeed, the sample
//! standard deviations of `u`, `v`, `w` are within 5 % of the standard's
//! intensities, and their integral time scales within 10 % of the forming
//! filters': `L_u / V` for the first-order `u`, and `L / (2 V)` for the
//! second-order `v` and `w`, whose correlation is `(1 - t V / (2 L))
//! exp(-t V / L)` (its integral is half the first-order one's), at two
//! heights and two levels.
//!
//! The time scale is measured by the variance of block means: for blocks
//! of length `B`, `var(mean) = (2 sigma^2 / B) int_0^B (1 - t / B) rho(t) dt`,
//! so the measured variance over the one the forming filter's `rho`
//! predicts is the measured time scale over the filter's.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rdv_cli::sim::dryden::{scales, Dryden};
use rdv_cli::sim::wind::KNOT;

/// `int_0^B (1 - t/B) rho(t) dt` for `rho` sampled by the trapezoidal rule.
fn block_integral(rho: impl Fn(f64) -> f64, b: f64) -> f64 {
    let n = 200_000;
    let h = b / n as f64;
    (0..=n)
        .map(|i| {
            let t = i as f64 * h;
            let w = if i == 0 || i == n { 0.5 } else { 1.0 };
            w * (1.0 - t / b) * rho(t)
        })
        .sum::<f64>()
        * h
}

/// Sample variance of the means of consecutive blocks of `len` samples.
fn block_mean_variance(x: &[f64], len: usize) -> f64 {
    let means: Vec<f64> = x
        .chunks_exact(len)
        .map(|c| c.iter().sum::<f64>() / len as f64)
        .collect();
    let m = means.iter().sum::<f64>() / means.len() as f64;
    means.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (means.len() - 1) as f64
}

fn check(height: f64, knots: f64, seed: u64) {
    let (dt, airspeed, w20) = (0.02, 15.0, knots * KNOT);
    let sc = scales(height, w20);
    let taus = [sc.l_uv / airspeed, sc.l_uv / airspeed, sc.l_w / airspeed];
    let sigmas = [sc.sigma_uv, sc.sigma_uv, sc.sigma_w];
    // 2000 blocks of 10 of u's (the longest) time constants
    let block = (10.0 * taus[0] / dt).round() as usize;
    let samples = 2000 * block;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draws =
        |rng: &mut ChaCha8Rng| -> [f64; 5] { std::array::from_fn(|_| StandardNormal.sample(rng)) };
    let mut d = Dryden::stationary(&draws(&mut rng), [taus[1], taus[2]]);
    let mut series = [vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]];
    for i in 0..samples {
        let g = d.step(dt, height, airspeed, w20, &draws(&mut rng));
        for (s, v) in series.iter_mut().zip(g) {
            s[i] = v;
        }
    }
    for (axis, ((x, tau), sigma)) in series.iter().zip(taus).zip(sigmas).enumerate() {
        let name = ["u", "v", "w"][axis];
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let sd =
            (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (x.len() - 1) as f64).sqrt();
        assert!(
            (sd / sigma - 1.0).abs() < 0.05,
            "{height} m, {knots} kt, {name}: sd {sd} against {sigma}"
        );
        let (scale, rho): (f64, Box<dyn Fn(f64) -> f64>) = if axis == 0 {
            (tau, Box::new(move |t: f64| (-t / tau).exp()))
        } else {
            (
                0.5 * tau,
                Box::new(move |t: f64| (1.0 - t / (2.0 * tau)) * (-t / tau).exp()),
            )
        };
        let b = block as f64 * dt;
        let predicted = 2.0 * sigma * sigma / b * block_integral(&rho, b);
        let measured_scale = scale * block_mean_variance(x, block) / predicted;
        eprintln!("{height} m, {knots} kt, {name}: sd {sd:.4} against {sigma:.4}, integral time scale {measured_scale:.3} s against {scale:.3} s");
        assert!(
            (measured_scale / scale - 1.0).abs() < 0.1,
            "{height} m, {knots} kt, {name}: integral time scale {measured_scale} s against {scale} s"
        );
    }
}

#[test]
fn light_turbulence_at_50_m() {
    check(50.0, 15.0, 1);
}

#[test]
fn moderate_turbulence_at_50_m() {
    check(50.0, 30.0, 2);
}

#[test]
fn light_turbulence_at_10_m() {
    check(10.0, 15.0, 3);
}

#[test]
fn moderate_turbulence_at_10_m() {
    check(10.0, 30.0, 4);
}
