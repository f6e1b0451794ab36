//! The per-knot work of one PRONTO iteration at a point in the turn of
//! turn90 where the curvature blends: one RK4 step of the error dynamics
//! (value only, with Jacobians, with the costate-weighted Hessian, solver.md),
//! and the knot's cost derivatives (first-order and exact).
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use rdv_core::problem::{KnotKind, Problem, Relaxation, StageParams};
use rdv_core::rk4::{step, step_hessian, step_hessian_reference, step_jacobian, Input, State};
use rdv_core::scenario::Scenario;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = Scenario::turn90().model();
    let x = State::from([3.0, -2.0, -30.0, 0.5, -0.03, 0.1, 0.2, 12.0, 1205.0]);
    let u = Input::from([0.8, 0.01, 0.45, -0.5]);
    let lam = State::from([0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7, -0.8, 0.9]);
    let dt = 0.1;
    let mut g = c.benchmark_group("rk4");
    g.bench_function("step", |b| {
        b.iter(|| step(&model, black_box(&x), black_box(&u), dt))
    });
    g.bench_function("step_jacobian", |b| {
        b.iter(|| step_jacobian(&model, black_box(&x), black_box(&u), dt))
    });
    g.bench_function("step_hessian", |b| {
        b.iter(|| step_hessian(&model, black_box(&x), black_box(&u), dt, black_box(&lam)))
    });
    g.bench_function("step_hessian_full_dual", |b| {
        b.iter(|| step_hessian_reference(&model, black_box(&x), black_box(&u), dt, black_box(&lam)))
    });
    g.finish();
    let Ok(p) = Problem::new(&Scenario::turn90(), 0.5) else {
        return;
    };
    let (xd, ud) = p.desired(80.0);
    let sp = StageParams {
        eps: 1e-4,
        delta: 1e-3,
        kappa: 1.0,
        rho: 20.0,
        tracking_scale: 1.0,
    };
    let rel = Relaxation::default();
    let mut g = c.benchmark_group("knot_cost");
    for (name, gauss_newton) in [("first_order", true), ("second_order", false)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                p.cost_derivatives(
                    KnotKind::Interior,
                    black_box(&x),
                    black_box(&u),
                    &xd,
                    &ud,
                    &sp,
                    &rel,
                    None,
                    gauss_newton,
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
