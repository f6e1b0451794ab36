//! The go-around's climb-out (solver.md §8): wings level, a climb at the
//! climb angle (or the steepest the thrust holds, if less) until the safe
//! height, the airspeed held, the UGV holding
//! its speed. Feedback on the estimated state, within the limits of
//! model.md §2 (thrust, roll rate, lift coefficient) and the go-around's
//! own load-factor allowance.

use super::settings::GoAround;
use crate::model::{input, state, Model};
use crate::params::Limits;
use crate::rk4::{Input, State};
use crate::wind::Wind;

/// The climb-out command for the estimated error state `x` in the wind
/// estimate `wind`.
pub fn climb_out(model: &Model, limits: &Limits, g: &GoAround, x: &State, wind: &Wind) -> Input {
    let at = |i: usize| x.get(i).copied().unwrap_or(f64::NAN);
    let (gamma, phi) = (at(state::EGAMMA), at(state::EPHI));
    let height = -at(state::EZ);
    let speed = (at(state::EV) + at(state::VG)).max(1.0);
    let xa: [f64; crate::model::NX] = (*x).into();
    let airspeed = model.air_data_at(&xa, wind).airspeed.max(1.0);
    let uav = &model.uav;
    let weight = uav.mass * uav.gravity;
    let q_s = 0.5 * uav.air_density * airspeed * airspeed * uav.wing_area;
    // the climb the thrust can hold at this airspeed, with a fifth of the
    // excess thrust kept for the airspeed loop: at 16 m/s the straight
    // scenario's 2 N leave about 3 deg, less than the default 6 deg
    let cl_level = (weight / q_s).clamp(-limits.lift_coefficient_max, limits.lift_coefficient_max);
    let drag_level = q_s * (uav.drag_zero_lift + uav.drag_induced * cl_level * cl_level);
    let gradient = 0.8 * (limits.thrust_max - drag_level) / weight;
    let climb = g.climb_angle.min(libm::asin(gradient.clamp(0.0, 1.0)));
    // the flight path: climb below the safe height, level above it
    // (levelling off 1 m above it over the last 5 m, so the climb passes it);
    // faster than the target airspeed, climb more steeply to trade the
    // excess speed for height instead of cutting the thrust (energy first:
    // a go-around that sheds speed by sinking can meet the ground)
    let level = ((g.safe_height + 1.0 - height) / 5.0).clamp(0.0, 1.0);
    let excess = (airspeed - g.airspeed).max(0.0);
    let trade = libm::asin((g.airspeed_gain * excess / uav.gravity).min(1.0));
    let target = ((climb + trade) * level).min(limits.flight_path_max);
    let normal =
        weight * libm::cos(gamma) + uav.mass * speed * g.flight_path_gain * (target - gamma);
    let n = (normal / weight).clamp(
        limits.load_factor_min,
        g.load_factor_max.max(limits.load_factor_max),
    );
    let cl = (n * weight / (q_s * libm::cos(phi).max(0.5)))
        .clamp(-limits.lift_coefficient_max, limits.lift_coefficient_max);
    let drag = q_s * (uav.drag_zero_lift + uav.drag_induced * cl * cl);
    // thrust for the climb (not the present flight path: a descent must not
    // take the thrust away), more when slower than the target airspeed
    let thrust = drag
        + weight * libm::sin(climb * level)
        + uav.mass * g.airspeed_gain * (g.airspeed - airspeed).max(0.0);
    let roll_rate = (-g.roll_gain * phi).clamp(-limits.roll_rate_max, limits.roll_rate_max);
    let mut u = Input::zeros();
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    if let Some(v) = u.get_mut(input::THRUST) {
        *v = finite(thrust).clamp(0.0, limits.thrust_max);
    }
    if let Some(v) = u.get_mut(input::ROLL_RATE) {
        *v = finite(roll_rate);
    }
    if let Some(v) = u.get_mut(input::LIFT) {
        *v = finite(cl);
    }
    // the UGV holds its speed: u4 = 0
    u
}
