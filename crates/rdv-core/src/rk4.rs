//! One classical Runge-Kutta step `x_{k+1} = F(x_k, u_k)` of the error
//! dynamics with zero-order-hold input (SPEC 9), with its exact Jacobians
//! and the costate-weighted Hessian `sum_i lambda_i d2F_i/d(x,u)^2`.

use crate::ad::{Dual, Dual2, Scalar};
use crate::model::{Model, NU, NX, NXU};
use nalgebra::{SMatrix, SVector};

/// State vector (SPEC 4 order).
pub type State = SVector<f64, NX>;
/// Input vector (SPEC 4 order).
pub type Input = SVector<f64, NU>;
/// `dF/dx`.
pub type JacX = SMatrix<f64, NX, NX>;
/// `dF/du`.
pub type JacU = SMatrix<f64, NX, NU>;
/// A Hessian over the stacked `(x, u)`.
pub type HessXU = SMatrix<f64, NXU, NXU>;

/// One RK4 step of length `dt` \[s\] from `x` under constant `u`, generic over the scalar.
pub fn step_generic<S: Scalar>(model: &Model, x: &[S; NX], u: &[S; NU], dt: f64) -> [S; NX] {
    let axpy = |a: &[S; NX], h: f64, k: &[S; NX]| -> [S; NX] {
        let mut o = *a;
        for (oi, ki) in o.iter_mut().zip(k.iter()) {
            *oi = *oi + *ki * h;
        }
        o
    };
    let k1 = model.error_dynamics(x, u);
    let k2 = model.error_dynamics(&axpy(x, 0.5 * dt, &k1), u);
    let k3 = model.error_dynamics(&axpy(x, 0.5 * dt, &k2), u);
    let k4 = model.error_dynamics(&axpy(x, dt, &k3), u);
    let mut out = *x;
    for i in 0..NX {
        out[i] = out[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (dt / 6.0);
    }
    out
}

fn seed<S: Scalar>(x: &State, u: &Input, var: impl Fn(f64, usize) -> S) -> ([S; NX], [S; NU]) {
    let xs = core::array::from_fn(|i| var(x[i], i));
    let us = core::array::from_fn(|i| var(u[i], NX + i));
    (xs, us)
}

/// `F(x, u)`: one RK4 step.
pub fn step(model: &Model, x: &State, u: &Input, dt: f64) -> State {
    let xs: [f64; NX] = core::array::from_fn(|i| x[i]);
    let us: [f64; NU] = core::array::from_fn(|i| u[i]);
    State::from(step_generic(model, &xs, &us, dt))
}

/// `F(x, u)` with `A = dF/dx` and `B = dF/du`.
pub fn step_jacobian(model: &Model, x: &State, u: &Input, dt: f64) -> (State, JacX, JacU) {
    let (xs, us) = seed(x, u, Dual::<NXU>::var);
    let f = step_generic(model, &xs, &us, dt);
    let mut a = JacX::zeros();
    let mut b = JacU::zeros();
    let mut v = State::zeros();
    for (i, fi) in f.iter().enumerate() {
        v[i] = fi.v;
        for j in 0..NX {
            a[(i, j)] = fi.g[j];
        }
        for j in 0..NU {
            b[(i, j)] = fi.g[NX + j];
        }
    }
    (v, a, b)
}

/// `F(x, u)`, its Jacobians, and the costate-weighted Hessian
/// `H = sum_i lambda_i d2F_i/d(x,u)^2` over the stacked `(x, u)` (SPEC 9, step 3).
pub fn step_hessian(
    model: &Model,
    x: &State,
    u: &Input,
    dt: f64,
    lambda: &State,
) -> (State, JacX, JacU, HessXU) {
    let (xs, us) = seed(x, u, Dual2::<NXU>::var);
    let f = step_generic(model, &xs, &us, dt);
    let mut a = JacX::zeros();
    let mut b = JacU::zeros();
    let mut v = State::zeros();
    let mut h = HessXU::zeros();
    for (i, fi) in f.iter().enumerate() {
        v[i] = fi.v;
        for j in 0..NX {
            a[(i, j)] = fi.g[j];
        }
        for j in 0..NU {
            b[(i, j)] = fi.g[NX + j];
        }
        let li = lambda[i];
        for r in 0..NXU {
            for c in r..NXU {
                h[(r, c)] += li * fi.h[r][c];
            }
        }
    }
    for r in 0..NXU {
        for c in 0..r {
            h[(r, c)] = h[(c, r)];
        }
    }
    (v, a, b, h)
}
