//! Derivative tests of the models (issue 2): the wind triangle's identity,
//! and every Jacobian and Hessian the solver uses against finite
//! differences or full second-order duals.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;
use common::{random_point, turn_model, Rng};
use rdv_core::ad::{Dual, Dual2};
use rdv_core::constraints::{scaled, CONSTRAINTS, NC};
use rdv_core::model::{NU, NX, NXU};
use rdv_core::problem::{KnotKind, Problem, Relaxation, StageParams};
use rdv_core::rk4::{step, step_hessian, step_hessian_reference, step_jacobian, Input, State};
use rdv_core::scenario::Scenario;
use rdv_core::wind::{air_data, air_data_trig, ground_velocity, Wind};

fn stack(x: &[f64; NX], u: &[f64; NU]) -> [f64; NXU] {
    core::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] })
}
fn split(y: &[f64; NXU]) -> ([f64; NX], [f64; NU]) {
    (
        core::array::from_fn(|i| y[i]),
        core::array::from_fn(|i| y[NX + i]),
    )
}

/// Central finite-difference Jacobian (fourth-order, five-point stencil) of
/// `g: R^13 -> R^M` at `y`.
fn fd_jacobian<const M: usize>(
    g: impl Fn(&[f64; NXU]) -> [f64; M],
    y: &[f64; NXU],
) -> [[f64; NXU]; M] {
    let mut jac = [[0.0; NXU]; M];
    for j in 0..NXU {
        let h = 1e-4;
        let at = |d: f64| {
            let mut p = *y;
            p[j] += d;
            g(&p)
        };
        let (p2, p1, m1, m2) = (at(2.0 * h), at(h), at(-h), at(-2.0 * h));
        for i in 0..M {
            jac[i][j] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h);
        }
    }
    jac
}

/// Entry-wise relative error of `a` against `b`, relative to each entry's
/// size but not below 1e-3 of the largest entry (so round-off on entries that
/// are zero in exact arithmetic does not count).
fn rel_err<const M: usize>(a: &[[f64; NXU]; M], b: &[[f64; NXU]; M]) -> f64 {
    let big = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for (ra, rb) in a.iter().zip(b.iter()) {
        for (va, vb) in ra.iter().zip(rb.iter()) {
            let scale = va.abs().max(1e-3 * big).max(1e-12);
            worst = worst.max((va - vb).abs() / scale);
        }
    }
    worst
}

#[test]
fn wind_triangle_round_trip() {
    let winds = [
        Wind::default(),
        Wind {
            north: -4.33,
            east: 2.5,
            down: 0.0,
        },
        Wind {
            north: 6.0,
            east: -5.0,
            down: 1.0,
        },
        Wind {
            north: 0.0,
            east: 8.0,
            down: -1.5,
        },
    ];
    let mut worst = 0.0f64;
    for w in &winds {
        for v in [10.0, 14.0, 18.0, 24.0] {
            for ic in 0..24 {
                let chi = -3.0 + 0.26 * ic as f64;
                for gamma in [-0.2, -0.05, 0.0, 0.1, 0.25] {
                    let a = air_data(v, chi, gamma, w);
                    let g = ground_velocity(a.airspeed, a.heading, a.flight_path, w);
                    let vh = (g[0] * g[0] + g[1] * g[1]).sqrt();
                    let v2 = (vh * vh + g[2] * g[2]).sqrt();
                    let chi2 = g[1].atan2(g[0]);
                    let gamma2 = (-g[2]).atan2(vh);
                    let dchi = (chi2 - chi + std::f64::consts::PI)
                        .rem_euclid(2.0 * std::f64::consts::PI)
                        - std::f64::consts::PI;
                    worst = worst
                        .max((v2 - v).abs() / v)
                        .max(dchi.abs())
                        .max((gamma2 - gamma).abs());
                    // the crab angle's cosine from its sine, and the form
                    // that takes the trigonometric values from its caller
                    worst = worst.max((a.crab_cos - a.crab.cos()).abs());
                    let trig = |angle: f64| rdv_core::ad::Scalar::sin_cos(angle);
                    let t = air_data_trig(v, chi, trig(chi), trig(gamma), w);
                    assert_eq!(t, a);
                }
            }
        }
    }
    assert!(worst < 1e-12, "round trip error {worst:e}");
    // zero wind: air and ground coincide
    let a = air_data(15.0, 0.3, 0.05, &Wind::default());
    assert!((a.airspeed - 15.0).abs() < 1e-14 && a.crab.abs() < 1e-15);
}

#[test]
fn error_dynamics_derivatives_match_finite_differences() {
    let model = turn_model();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for _ in 0..20 {
        let (x, u) = random_point(&mut rng);
        let y = stack(&x, &u);
        let f = |y: &[f64; NXU]| {
            let (x, u) = split(y);
            model.error_dynamics(&x, &u)
        };
        let xd: [Dual<NXU>; NX] = core::array::from_fn(|i| Dual::var(x[i], i));
        let ud: [Dual<NXU>; NU] = core::array::from_fn(|i| Dual::var(u[i], NX + i));
        let fd = model.error_dynamics(&xd, &ud);
        let jac: [[f64; NXU]; NX] = core::array::from_fn(|i| fd[i].g);
        let e = rel_err(&jac, &fd_jacobian(f, &y));
        assert!(e < 1e-6, "Jacobian of f: {e:e}");
        // Hessians of each f_i: central differences of the exact gradient
        let x2: [Dual2<NXU>; NX] = core::array::from_fn(|i| Dual2::var(x[i], i));
        let u2: [Dual2<NXU>; NU] = core::array::from_fn(|i| Dual2::var(u[i], NX + i));
        let f2 = model.error_dynamics(&x2, &u2);
        for i in 0..NX {
            let gi = |y: &[f64; NXU]| {
                let (x, u) = split(y);
                let xd: [Dual<NXU>; NX] = core::array::from_fn(|k| Dual::var(x[k], k));
                let ud: [Dual<NXU>; NU] = core::array::from_fn(|k| Dual::var(u[k], NX + k));
                model.error_dynamics(&xd, &ud)[i].g
            };
            let hess: [[f64; NXU]; NXU] =
                core::array::from_fn(|r| core::array::from_fn(|c| f2[i].hess(r, c)));
            let e = rel_err(&hess, &fd_jacobian(gi, &y));
            assert!(e < 1e-6, "Hessian of f_{i}: {e:e}");
            assert_eq!(f2[i].g, jac[i]);
        }
    }
}

#[test]
fn rk4_derivatives_match_finite_differences() {
    let model = turn_model();
    let dt = 0.1;
    let mut rng = Rng(0x0bad_cafe_f00d_1234);
    for _ in 0..10 {
        let (x, u) = random_point(&mut rng);
        let y = stack(&x, &u);
        let lam: [f64; NX] = core::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let lam = State::from(lam);
        let big_f = |y: &[f64; NXU]| {
            let (x, u) = split(y);
            let v = step(&model, &State::from(x), &Input::from(u), dt);
            core::array::from_fn::<f64, NX, _>(|i| v[i])
        };
        let (xs, us) = (State::from(x), Input::from(u));
        let (v, a, b) = step_jacobian(&model, &xs, &us, dt);
        assert!((v - step(&model, &xs, &us, dt)).amax() < 1e-12);
        let jac: [[f64; NXU]; NX] = core::array::from_fn(|i| {
            core::array::from_fn(|j| if j < NX { a[(i, j)] } else { b[(i, j - NX)] })
        });
        let e = rel_err(&jac, &fd_jacobian(big_f, &y));
        assert!(e < 1e-6, "RK4 Jacobian: {e:e}");
        // costate-weighted Hessian against differences of lambda^T dF
        let (v2, a2, b2, h) = step_hessian(&model, &xs, &us, dt, &lam);
        assert!((v2 - v).amax() < 1e-12 && (a2 - a).amax() < 1e-12 && (b2 - b).amax() < 1e-12);
        let grad = |y: &[f64; NXU]| {
            let (x, u) = split(y);
            let (_, a, b) = step_jacobian(&model, &State::from(x), &Input::from(u), dt);
            let ga = a.transpose() * lam;
            let gb = b.transpose() * lam;
            core::array::from_fn::<f64, NXU, _>(|j| if j < NX { ga[j] } else { gb[j - NX] })
        };
        let hm: [[f64; NXU]; NXU] = core::array::from_fn(|r| core::array::from_fn(|c| h[(r, c)]));
        let e = rel_err(&hm, &fd_jacobian(grad, &y));
        assert!(e < 1e-6, "RK4 costate Hessian: {e:e}");
    }
}

#[test]
fn stagewise_hessian_equals_full_dual_reference() {
    let model = turn_model();
    let mut rng = Rng(7);
    for _ in 0..50 {
        let (x, u) = random_point(&mut rng);
        let lam = State::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let (xs, us) = (State::from(x), Input::from(u));
        let (v1, a1, b1, h1) = step_hessian(&model, &xs, &us, 0.1, &lam);
        let (v2, a2, b2, h2) = step_hessian_reference(&model, &xs, &us, 0.1, &lam);
        assert!((v1 - v2).amax() < 1e-12);
        assert!((a1 - a2).amax() < 1e-12 * a2.amax());
        assert!((b1 - b2).amax() < 1e-12 * b2.amax().max(1.0));
        assert!(
            (h1 - h2).amax() < 1e-11 * h2.amax(),
            "{:e}",
            (h1 - h2).amax() / h2.amax()
        );
    }
}

#[test]
fn constraint_derivatives_match_finite_differences() {
    let sc = Scenario::turn90();
    let model = sc.model();
    let lim = sc.limits;
    let mut rng = Rng(0x5eed_5eed_5eed_5eed);
    // the coordinates each constraint was seen to depend on
    let mut seen = [0u32; NC];
    for _ in 0..20 {
        let (x, u) = random_point(&mut rng);
        let y = stack(&x, &u);
        let c = |y: &[f64; NXU]| {
            let (x, u) = split(y);
            scaled(&model, &lim, &x, &u)
        };
        let x2: [Dual2<NXU>; NX] = core::array::from_fn(|i| Dual2::var(x[i], i));
        let u2: [Dual2<NXU>; NU] = core::array::from_fn(|i| Dual2::var(u[i], NX + i));
        let c2 = scaled(&model, &lim, &x2, &u2);
        let jac: [[f64; NXU]; NC] = core::array::from_fn(|j| c2[j].g);
        for (j, row) in jac.iter().enumerate() {
            for (k, d) in row.iter().enumerate() {
                if *d != 0.0 {
                    seen[j] |= 1 << k;
                }
            }
        }
        let e = rel_err(&jac, &fd_jacobian(c, &y));
        assert!(e < 1e-6, "constraint Jacobian: {e:e}");
        for j in 0..NC {
            let gj = |y: &[f64; NXU]| {
                let (x, u) = split(y);
                let xd: [Dual<NXU>; NX] = core::array::from_fn(|k| Dual::var(x[k], k));
                let ud: [Dual<NXU>; NU] = core::array::from_fn(|k| Dual::var(u[k], NX + k));
                scaled(&model, &lim, &xd, &ud)[j].g
            };
            let hess: [[f64; NXU]; NXU] =
                core::array::from_fn(|r| core::array::from_fn(|k| c2[j].hess(r, k)));
            let fdh = fd_jacobian(gj, &y);
            // Linear constraints have a zero Hessian: compare absolutely.
            let e = if hess.iter().flatten().all(|v| *v == 0.0) {
                fdh.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
            } else {
                rel_err(&hess, &fdh)
            };
            assert!(e < 1e-6, "Hessian of constraint {j}: {e:e}");
        }
    }
    // the declared sparsity (which the compressed gradients rely on) is
    // exactly what the derivatives show, in wind, through a turn
    for (j, info) in CONSTRAINTS.iter().enumerate() {
        assert_eq!(
            seen[j], info.depends,
            "{}: depends on {:013b}, declared {:013b}",
            info.name, seen[j], info.depends
        );
    }
}

/// A knot of turn90's turn for the knot cost tests: state, input, knot
/// kind (by `trial`), barrier stage, and on odd trials elastic and shifted
/// constraints.
fn knot_cost_sample(
    rng: &mut Rng,
    trial: usize,
) -> (State, Input, KnotKind, StageParams, Relaxation) {
    let mut uniform = |lo: f64, hi: f64| rng.uniform(lo, hi);
    let x = State::from([
        uniform(-20.0, 20.0),
        uniform(-10.0, 10.0),
        uniform(-40.0, -0.5),
        uniform(-2.0, 3.0),
        uniform(-0.2, 0.2),
        uniform(-0.3, 0.3),
        uniform(-0.5, 0.5),
        uniform(8.0, 14.0),
        uniform(1150.0, 1300.0),
    ]);
    let u = Input::from([
        uniform(-0.5, 3.0),
        uniform(-0.4, 0.4),
        uniform(0.1, 1.2),
        uniform(-1.5, 1.5),
    ]);
    let kind = [KnotKind::First, KnotKind::Interior, KnotKind::Terminal][trial % 3];
    let sp = StageParams {
        eps: uniform(1e-4, 1.0),
        delta: uniform(1e-3, 0.5),
        kappa: 1.0,
        rho: 20.0,
        tracking_scale: uniform(1e-3, 1.0),
    };
    let mut rel = Relaxation::default();
    if trial % 2 == 1 {
        rel.mask = 0b1_0000_0000_0000_0011;
        rel.shift[1] = 0.3;
        rel.shift[16] = 0.1;
    }
    (x, u, kind, sp, rel)
}

/// The knot cost's gradient and exact Hessian (the margins' curvature taken
/// over the 10 coordinates they are nonlinear in) equal second-order duals in all 13
/// directions through the whole knot cost, at points through turn90's
/// turn, at every knot kind, with elastic and shifted constraints: the
/// coordinates left out really enter every margin linearly.
#[test]
fn knot_cost_derivatives_equal_full_second_order_duals() {
    let p = Problem::new(&Scenario::turn90(), 0.5).unwrap();
    let mut rng = Rng(7);
    for trial in 0..60 {
        let (x, u, kind, sp, rel) = knot_cost_sample(&mut rng, trial);
        let (xd, ud) = p.desired(80.0);
        let (g, h) = p.cost_derivatives(kind, &x, &u, &xd, &ud, &sp, &rel, None, false);
        let xs: [Dual2<NXU>; NX] = core::array::from_fn(|i| Dual2::var(x[i], i));
        let us: [Dual2<NXU>; NU] = core::array::from_fn(|i| Dual2::var(u[i], NX + i));
        let full = p.tracking(kind, &xs, &us, &xd, &ud) * sp.tracking_scale
            + p.barrier(kind, &xs, &us, &sp, &rel);
        let scale = h.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for r in 0..NXU {
            assert!(
                (g[r] - full.g[r]).abs() <= 1e-10 * (1.0 + full.g[r].abs()),
                "trial {trial} gradient {r}: {} vs {}",
                g[r],
                full.g[r]
            );
            for c in 0..NXU {
                let (a, b) = (h[(r, c)], full.hess(r, c));
                assert!(
                    (a - b).abs() <= 1e-11 * scale,
                    "trial {trial} Hessian ({r}, {c}): {a} vs {b}"
                );
            }
        }
    }
}

/// The first-order knot cost derivatives (gradient, Gauss-Newton Hessian of
/// the barrier, with and without primal-dual curvature), whose margin
/// gradients come from one compressed pass in 6 dual directions, equal
/// first-order duals in all 13 directions through the same formulas.
#[test]
fn compressed_first_order_cost_derivatives_equal_full_duals() {
    let p = Problem::new(&Scenario::turn90(), 0.5).unwrap();
    let mut rng = Rng(11);
    for trial in 0..60 {
        let (x, u, kind, sp, rel) = knot_cost_sample(&mut rng, trial);
        let (xd, ud) = p.desired(80.0);
        let duals: [f64; NC] = core::array::from_fn(|_| rng.uniform(0.0, 0.1));
        let pd = (trial / 2) % 2 == 1;
        let (g, h) = p.cost_derivatives(
            kind,
            &x,
            &u,
            &xd,
            &ud,
            &sp,
            &rel,
            pd.then_some(&duals),
            true,
        );
        // the reference: tracking's derivatives from second-order duals,
        // the barrier's beta' grad z and beta'' grad z grad z^T from
        // 13-direction margins
        let xs: [Dual2<NXU>; NX] = core::array::from_fn(|i| Dual2::var(x[i], i));
        let us: [Dual2<NXU>; NU] = core::array::from_fn(|i| Dual2::var(u[i], NX + i));
        let tracking = p.tracking(kind, &xs, &us, &xd, &ud) * sp.tracking_scale;
        let mut g_ref = tracking.g;
        let mut h_ref: [[f64; NXU]; NXU] =
            core::array::from_fn(|r| core::array::from_fn(|c| tracking.hess(r, c)));
        let xs: [Dual<NXU>; NX] = core::array::from_fn(|i| Dual::var(x[i], i));
        let us: [Dual<NXU>; NU] = core::array::from_fn(|i| Dual::var(u[i], NX + i));
        let margins = p.margins(kind, &xs, &us, sp.kappa, &rel.shift);
        for (j, z) in margins.iter().enumerate() {
            let Some(z) = z else { continue };
            let (d1, mut d2) = sp.slopes(j, rel.mask, z.v);
            if pd && rel.mask & (1 << j) == 0 && z.v > sp.delta && duals[j] > 0.0 {
                d2 = duals[j] / z.v;
            }
            for r in 0..NXU {
                g_ref[r] += p.dt * d1 * z.g[r];
                for c in 0..NXU {
                    h_ref[r][c] += p.dt * d2 * z.g[r] * z.g[c];
                }
            }
        }
        let scale = h_ref.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
        for r in 0..NXU {
            assert!(
                (g[r] - g_ref[r]).abs() <= 1e-12 * (1.0 + g_ref[r].abs()),
                "trial {trial} gradient {r}: {} vs {}",
                g[r],
                g_ref[r]
            );
            for c in 0..NXU {
                assert!(
                    (h[(r, c)] - h_ref[r][c]).abs() <= 1e-12 * scale,
                    "trial {trial} Hessian ({r}, {c}): {} vs {}",
                    h[(r, c)],
                    h_ref[r][c]
                );
            }
        }
    }
}
