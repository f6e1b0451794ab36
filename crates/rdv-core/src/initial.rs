//! The initial trajectory of model.md §8: the UAV flies straight and level at
//! its initial height, course and ground speed; the UGV drives its path at
//! constant speed; rolled out through the discretised error dynamics, so it
//! is an exact trajectory of the problem the solver sees.

use crate::desired::trim;
use crate::model::{input, Model, UavState, UgvState, NU};
use crate::rk4::{step, Input, State};
use crate::wind::air_data;

/// The constant inputs of the initial trajectory (model.md §8): level trim at the
/// UAV's airspeed, zero roll rate and zero UGV acceleration.
pub fn initial_inputs(model: &Model, uav: &UavState) -> Input {
    let air = air_data(uav.speed, uav.course, 0.0, &model.wind);
    let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
    let mut u = [0.0; NU];
    u[input::THRUST] = thrust;
    u[input::LIFT] = cl;
    Input::from(u)
}

/// Rolls constant inputs `u0` out from `x0` through `steps` RK4 steps of
/// `dt` \[s\], calling `visit(k, x_k, u0)` for knots `k = 0..=steps`.
pub fn roll(
    model: &Model,
    x0: &State,
    u0: &Input,
    dt: f64,
    steps: usize,
    mut visit: impl FnMut(usize, &State, &Input),
) {
    let mut xk = *x0;
    for k in 0..=steps {
        visit(k, &xk, u0);
        if k < steps {
            xk = step(model, &xk, u0, dt);
        }
    }
}

/// Rolls the initial trajectory out from the inertial initial states with
/// step `dt` \[s\] into `x` (knots `0..=N`) and `u` (knots `0..N`); the grid
/// length is `N = min(u.len(), x.len() - 1)`. Returns `N`.
pub fn rollout(
    model: &Model,
    uav: &UavState,
    ugv: &UgvState,
    dt: f64,
    x: &mut [State],
    u: &mut [Input],
) -> usize {
    let u0 = initial_inputs(model, uav);
    let x0 = State::from(model.to_error(uav, ugv));
    let n = u.len().min(x.len().saturating_sub(1));
    roll(model, &x0, &u0, dt, n, |k, xk, uk| {
        if let Some(slot) = x.get_mut(k) {
            *slot = *xk;
        }
        if let Some(slot) = u.get_mut(k) {
            *slot = *uk;
        }
    });
    n
}
