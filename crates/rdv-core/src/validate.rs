//! Input validation: one checker for every number a caller hands the core
//! (scenarios, aggressiveness index, solver settings, replanning states), so
//! that nothing non-finite or out of range reaches the solver, and every
//! rejection names the field, its value and what is allowed.

use crate::desired::{Descent, ANCHORS, ANCHOR_INTERVAL};
use crate::params::Limits;
use crate::scenario::{DesiredSpeed, Horizon, Scenario};

/// Largest number of steps a problem may have (a guard against absurd grids:
/// 200 000 knots need about 740 MB of workspace).
pub const MAX_STEPS: usize = 200_000;

/// A rejected input: which field, its value, and what is allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputError {
    /// The field, as named in scenario files' sections (e.g. `uav.mass`).
    pub field: &'static str,
    /// The element of an array field (e.g. 3 for `weights.q[3]`).
    pub index: Option<usize>,
    /// The offending value.
    pub value: f64,
    /// The allowed range or rule, in words.
    pub allowed: &'static str,
}

impl core::fmt::Display for InputError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}", self.field)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        write!(f, " = {} is invalid: allowed {}", self.value, self.allowed)
    }
}

/// `Ok` if `value` is finite and `ok` holds, else the error naming `field`.
pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), InputError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(InputError {
            field,
            index: None,
            value,
            allowed,
        })
    }
}

/// A finite number > 0.
pub(crate) fn positive(field: &'static str, v: f64) -> Result<(), InputError> {
    check(field, v, v > 0.0, "a finite number > 0")
}

/// A finite number.
pub(crate) fn finite(field: &'static str, v: f64) -> Result<(), InputError> {
    check(field, v, true, "a finite number")
}

/// A finite number >= 0.
pub(crate) fn non_negative(field: &'static str, v: f64) -> Result<(), InputError> {
    check(field, v, v >= 0.0, "a finite number >= 0")
}

/// Every element of `values` a finite number > 0, the error naming the element.
fn all_positive(field: &'static str, values: &[f64]) -> Result<(), InputError> {
    for (i, v) in values.iter().enumerate() {
        positive(field, *v).map_err(|e| InputError {
            index: Some(i),
            ..e
        })?;
    }
    Ok(())
}

/// An angle strictly between `-90 deg` and `90 deg`.
fn below_right_angle(field: &'static str, v: f64, allowed: &'static str) -> Result<(), InputError> {
    check(
        field,
        v,
        libm::fabs(v) < core::f64::consts::FRAC_PI_2,
        allowed,
    )
}

/// Validates every number of a scenario and an aggressiveness index.
pub fn scenario(sc: &Scenario, k_aggr: f64) -> Result<(), InputError> {
    scenario_descent(sc, k_aggr).map(|_| ())
}

/// [`scenario`], returning the descent `k_aggr` selects (built once: an
/// integrated descent takes milliseconds).
pub fn scenario_descent(sc: &Scenario, k_aggr: f64) -> Result<Descent, InputError> {
    check(
        "k_aggr",
        k_aggr,
        (0.0..=1.0).contains(&k_aggr),
        "0 <= k_aggr <= 1",
    )?;
    let u = &sc.uav;
    positive("uav.mass", u.mass)?;
    positive("uav.wing_area", u.wing_area)?;
    non_negative("uav.drag_zero_lift", u.drag_zero_lift)?;
    non_negative("uav.drag_induced", u.drag_induced)?;
    positive("uav.air_density", u.air_density)?;
    positive("uav.gravity", u.gravity)?;
    limits(&sc.limits)?;
    // the descent (model.md §7) needs a glide: a mass, wing and air for
    // which the steepest glide at airspeed_max is an angle at all
    let gamma_1 = crate::desired::glide_angle(u, sc.limits.airspeed_max);
    check(
        "gamma_1",
        gamma_1,
        gamma_1 < 0.0 && gamma_1 > -core::f64::consts::FRAC_PI_2,
        "-pi/2 < gamma_1 < 0 rad: the steepest glide -D/L at limits.airspeed_max \
         (model.md §7), from uav.mass, uav.wing_area, uav.air_density and the drag coefficients",
    )?;
    finite("wind.north", sc.wind.north)?;
    finite("wind.east", sc.wind.east)?;
    finite("wind.down", sc.wind.down)?;
    let wind = sc.wind.speed();
    check(
        "wind speed",
        wind,
        wind < sc.limits.airspeed_min,
        "below limits.airspeed_min (the wind triangle needs airspeed > wind)",
    )?;
    let a = &sc.uav0;
    finite("uav0.north", a.position[0])?;
    finite("uav0.east", a.position[1])?;
    check(
        "uav0.down",
        a.position[2],
        a.position[2] < 0.0,
        "a finite number < 0 (NED: above ground)",
    )?;
    check(
        "uav0.speed",
        a.speed,
        a.speed > wind,
        "a finite number > the wind speed",
    )?;
    below_right_angle("uav0.flight_path", a.flight_path, "|flight_path| < 90 deg")?;
    finite("uav0.course", a.course)?;
    below_right_angle("uav0.roll", a.roll, "|roll| < 90 deg")?;
    positive("ugv0.speed", sc.ugv_speed0)?;
    non_negative("t_m", sc.t_m)?;
    check(
        "s_f",
        sc.s_f,
        sc.s_f > libm::fabs(a.position[2]),
        "a finite number > the initial height",
    )?;
    positive("v0", sc.v0)?;
    positive("v_f", sc.v_f)?;
    check(
        "glide_airspeed",
        sc.glide_airspeed,
        (sc.limits.airspeed_min..=sc.limits.airspeed_max).contains(&sc.glide_airspeed),
        "an airspeed within [limits.airspeed_min, limits.airspeed_max]",
    )?;
    check("dt", sc.dt, sc.dt > 0.0 && sc.dt <= 1.0, "0 < dt <= 1 s")?;
    match sc.horizon {
        Horizon::Tail(t) => non_negative("t_tail", t)?,
        Horizon::Fixed(t) => check("horizon", t, t > sc.dt, "a finite number > dt")?,
    }
    let w = &sc.weights;
    all_positive("weights.q", &w.q)?;
    all_positive("weights.p1", &w.p1)?;
    all_positive("weights.q_reg", &w.q_reg)?;
    all_positive("weights.p_reg", &w.p_reg)?;
    all_positive("weights.r", &w.r)?;
    all_positive("weights.r_reg", &w.r_reg)?;
    let descent = sc.descent(k_aggr);
    let descent_time = descent.rendezvous_time;
    check(
        "T_r,d",
        descent_time,
        descent_time > 0.0,
        "a finite descent time > 0 s (model.md §7; reached within 1024 s when road- or vehicle-limited), from uav0.down, s_f, v0, v_f and gamma_1",
    )?;
    if sc.desired_speed != DesiredSpeed::Descent {
        let t = sc.horizon_time_for(&descent);
        check(
            "horizon",
            t,
            t <= ANCHORS as f64 * ANCHOR_INTERVAL,
            "at most 1024 s with a road- or vehicle-limited desired speed",
        )?;
    }
    let steps = sc.step_count(&descent);
    check(
        "horizon / dt",
        steps,
        (1.0..=MAX_STEPS as f64).contains(&steps),
        "between 1 and 200000 steps",
    )?;
    Ok(descent)
}

/// Validates the operating limits.
fn limits(l: &Limits) -> Result<(), InputError> {
    positive("limits.airspeed_min", l.airspeed_min)?;
    check(
        "limits.airspeed_max",
        l.airspeed_max,
        l.airspeed_max > l.airspeed_min,
        "a finite number > limits.airspeed_min",
    )?;
    positive("limits.load_factor_min", l.load_factor_min)?;
    check(
        "limits.load_factor_max",
        l.load_factor_max,
        l.load_factor_max > l.load_factor_min,
        "a finite number > limits.load_factor_min",
    )?;
    check(
        "limits.flight_path_min",
        l.flight_path_min,
        l.flight_path_min < 0.0 && l.flight_path_min > -core::f64::consts::FRAC_PI_2,
        "-90 deg < flight_path_min < 0",
    )?;
    check(
        "limits.flight_path_max",
        l.flight_path_max,
        l.flight_path_max > 0.0 && l.flight_path_max < core::f64::consts::FRAC_PI_2,
        "0 < flight_path_max < 90 deg",
    )?;
    positive("limits.thrust_max", l.thrust_max)?;
    check(
        "limits.roll_max",
        l.roll_max,
        l.roll_max > 0.0 && l.roll_max < core::f64::consts::FRAC_PI_2,
        "0 < roll_max < 90 deg",
    )?;
    positive("limits.roll_rate_max", l.roll_rate_max)?;
    positive("limits.lift_coefficient_max", l.lift_coefficient_max)?;
    positive("limits.ugv_accel_max", l.ugv_accel_max)?;
    positive("limits.ground_scale", l.ground_scale)?;
    positive("limits.dock_x", l.dock_x)?;
    positive("limits.dock_y", l.dock_y)?;
    positive("limits.dock_z", l.dock_z)?;
    positive("limits.dock_course", l.dock_course)
}
