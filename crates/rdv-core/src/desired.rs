//! Trims, the aggressiveness index and the desired curve `(x_d(t), u_d(t))`
//! of model.md §7.

use crate::model::{state, Model, NU, NX};
use crate::params::Uav;
use crate::wind::air_data;

/// Thrust \[N\] and lift coefficient \[-\] that hold airspeed `airspeed` \[m/s\]
/// on a straight, wings-level path at air-mass flight path angle `gamma` \[rad\]
/// (`gamma = 0`: level flight, model.md §7): `L = m g cos(gamma)`, `T = D + m g sin(gamma)`.
pub fn trim(uav: &Uav, airspeed: f64, gamma: f64) -> (f64, f64) {
    let q = 0.5 * uav.air_density * airspeed * airspeed * uav.wing_area;
    let w = uav.mass * uav.gravity;
    let cl = w * libm::cos(gamma) / q;
    let thrust = q * (uav.drag_zero_lift + uav.drag_induced * cl * cl) + w * libm::sin(gamma);
    (thrust, cl)
}

/// Steepest trimmed glide at airspeed `airspeed` \[m/s\] with zero thrust,
/// in the small-angle form of model.md §7: `gamma_1 = -D/L` at level-flight lift \[rad\].
pub fn glide_angle(uav: &Uav, airspeed: f64) -> f64 {
    let q = 0.5 * uav.air_density * airspeed * airspeed * uav.wing_area;
    let cl = uav.mass * uav.gravity / q;
    -(q / (uav.mass * uav.gravity)) * (uav.drag_zero_lift + uav.drag_induced * cl * cl)
}

/// Inputs that define a descent (model.md §7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DescentSpec {
    /// Aggressiveness index `k_aggr` in [0, 1].
    pub k_aggr: f64,
    /// Initial UAV height `z0` \[m\], negative (NED).
    pub z0: f64,
    /// Longest ground distance allowed for the descent `s_f` \[m\].
    pub s_f: f64,
    /// Initial cruise speed `v0` \[m/s\].
    pub v0: f64,
    /// Final (touch-down) speed `v_f` \[m/s\].
    pub v_f: f64,
    /// Manoeuvre start time `t_m` \[s\].
    pub t_m: f64,
    /// Airspeed of the steepest glide `gamma_1` \[m/s\]: `v_max` in
    /// model.md §7 ([`Scenario::glide_airspeed`](crate::scenario::Scenario::glide_airspeed)).
    pub glide_airspeed: f64,
}

/// The descent that the aggressiveness index selects (model.md §7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Descent {
    /// The inputs it was made from.
    pub spec: DescentSpec,
    /// `gamma_0 = asin(z0 / s_f)` \[rad\] (`k_aggr = 0`).
    pub gamma_0: f64,
    /// `gamma_1` \[rad\], the zero-thrust glide at the glide airspeed
    /// (`v_max` in model.md §7; `k_aggr = 1`).
    pub gamma_1: f64,
    /// Desired flight path angle `gamma_d` \[rad\].
    pub gamma_d: f64,
    /// Descent length `s_r` \[m\].
    pub s_r: f64,
    /// Predicted time to rendezvous `T_r,d` \[s\], measured from `t_m`.
    pub rendezvous_time: f64,
    /// Desired deceleration rate `a = (v_f - v0) / s_r` \[1/s\].
    rate: f64,
}

impl Descent {
    /// Builds the descent for `spec` with the UAV `uav` (model.md §7).
    pub fn new(uav: &Uav, spec: DescentSpec) -> Self {
        let gamma_0 = libm::asin(spec.z0 / spec.s_f);
        let gamma_1 = glide_angle(uav, spec.glide_airspeed);
        let gamma_d = spec.k_aggr * gamma_1 + (1.0 - spec.k_aggr) * gamma_0;
        let s_r = spec.z0 / libm::sin(gamma_d);
        let dv = spec.v_f - spec.v0;
        let rate = dv / s_r;
        // T = s_r ln(v_f / v0) / (v_f - v0), and its limit s_r / v0 when v_f = v0.
        let rendezvous_time = if libm::fabs(dv) > 1e-12 * spec.v0 {
            s_r * libm::log(spec.v_f / spec.v0) / dv
        } else {
            s_r / spec.v0
        };
        Self {
            spec,
            gamma_0,
            gamma_1,
            gamma_d,
            s_r,
            rendezvous_time,
            rate,
        }
    }

    /// Distance flown since `t_m` \[m\] at time `t` \[s\] (0 before `t_m`).
    pub fn distance_since_start(&self, t: f64) -> f64 {
        let tau = t - self.spec.t_m;
        if tau <= 0.0 {
            0.0
        } else if tau >= self.rendezvous_time {
            self.s_r + self.spec.v_f * (tau - self.rendezvous_time)
        } else if libm::fabs(self.rate) > 1e-15 {
            (self.spec.v0 / self.rate) * libm::expm1(self.rate * tau)
        } else {
            self.spec.v0 * tau
        }
    }

    /// Desired speed `v_d` \[m/s\] and height `e_z,d` \[m\] at time `t` \[s\].
    pub fn speed_height(&self, t: f64) -> (f64, f64) {
        let tau = t - self.spec.t_m;
        if tau <= 0.0 {
            (self.spec.v0, self.spec.z0)
        } else if tau >= self.rendezvous_time {
            (self.spec.v_f, 0.0)
        } else {
            let sigma = self.distance_since_start(t);
            (
                self.spec.v0 + self.rate * sigma,
                self.spec.z0 - sigma * libm::sin(self.gamma_d),
            )
        }
    }

    /// Desired arc length travelled by the UGV `s_d` \[m\] at time `t` \[s\].
    pub fn arc_length(&self, t: f64) -> f64 {
        let before = if t < self.spec.t_m { t } else { self.spec.t_m };
        self.spec.v0 * before + self.distance_since_start(t)
    }
}

/// The desired state and input at time `t` \[s\] (model.md §7): zero errors, the
/// desired speed and height, and the level-flight trim at the desired airspeed.
pub fn desired(model: &Model, descent: &Descent, t: f64) -> ([f64; NX], [f64; NU]) {
    let (v_d, ez_d) = descent.speed_height(t);
    let s_d = descent.arc_length(t);
    let mut x = [0.0; NX];
    x[state::EZ] = ez_d;
    x[state::VG] = v_d;
    x[state::SG] = s_d;
    let chi = model.path.heading_at(s_d);
    let air = air_data(v_d, chi, 0.0, &model.wind);
    let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
    (x, [thrust, 0.0, cl, 0.0])
}
