//! One RK4 step of the error dynamics: value only, with Jacobians, and with
//! the costate-weighted Hessian (SPEC 9), at a point in the turn of turn90
//! where the curvature blends.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
