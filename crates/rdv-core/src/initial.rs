//! The initial trajectory of SPEC 8: the UAV flies straight and level at
//! its initial height, course and ground speed; the UGV drives its path at
//! constant speed; rolled out through the discretised error dynamics, so it
//! is an exact trajectory of the problem the solver sees.

use crate::desired::trim;
use crate::model::{input, Model, UavState, UgvState, NU};
use crate::rk4::{step, Input, State};
use crate::wind::air_data;

/// The constant inputs of the initial trajectory (SPEC 8): level trim at the
/// UAV's airspeed, zero roll rate and zero UGV acceleration.
pub fn initial_inputs(model: &Model, uav: &UavState) -> Input {
    let air = air_data(uav.speed, uav.course, 0.0, &model.wind);
    let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
    let mut u = [0.0; NU];
    u[input::THRUST] = thrust;
    u[input::LIFT] = cl;
    Input::from(u)
}

/// Rolls the initial trajectory out from the inertial initial states with
/// step `dt` \[s\] into `x` (knots `0..=N`) and `u` (knots `0..N`); the grid
/// length is `N = u.len()`, and `x` must hold at least `N + 1` states.
/// Returns the number of steps written.
pub fn rollout(
    model: &Model,
    uav: &UavState,
    ugv: &UgvState,
    dt: f64,
    x: &mut [State],
    u: &mut [Input],
) -> usize {
    let u0 = initial_inputs(model, uav);
    let mut xk = State::from(model.to_error(uav, ugv));
    let n = u.len().min(x.len().saturating_sub(1));
    if let Some(first) = x.first_mut() {
        *first = xk;
    }
    for (uk, xnext) in u.iter_mut().zip(x.iter_mut().skip(1)).take(n) {
        *uk = u0;
        xk = step(model, &xk, &u0, dt);
        *xnext = xk;
    }
    n
}
