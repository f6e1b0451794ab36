//! Trims, the aggressiveness index and the desired curve `(x_d(t), u_d(t))`
//! of model.md §7.

use crate::model::{state, Model, NU, NX};
use crate::params::Uav;
use crate::road_speed::RoadSpeedLimit;
use crate::wind::air_data;

/// Interval \[s\] between the stored points of a road-limited desired curve.
pub const ANCHOR_INTERVAL: f64 = 4.0;
/// Stored points of a road-limited desired curve: it is integrated over
/// its first `ANCHORS * ANCHOR_INTERVAL` = 1024 s, and continues at its
/// last speed beyond.
pub const ANCHORS: usize = 256;
/// Midpoint-rule sub-steps per anchor interval (0.05 s each).
const SUBSTEPS: usize = 80;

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
    /// The road's speed limit on the desired speed (`None`: model.md §7's
    /// closed form, [`DesiredSpeed`](crate::scenario::DesiredSpeed)).
    pub speed_limit: Option<RoadSpeedLimit>,
}

/// How far the desired curve has come at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Desired UGV arc length `s_d` \[m\].
    pub arc_length: f64,
    /// Distance flown since `t_m`, `sigma` \[m\].
    pub distance: f64,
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
    /// Predicted time to rendezvous `T_r,d` \[s\], measured from `t_m`
    /// (infinite if a road-limited curve does not reach it in 1024 s).
    pub rendezvous_time: f64,
    /// Desired deceleration rate `a = (v_f - v0) / s_r` \[1/s\].
    rate: f64,
    /// A road-limited curve's progress every [`ANCHOR_INTERVAL`] from
    /// time 0 (its limit is `spec.speed_limit`).
    anchors: Option<[Progress; ANCHORS]>,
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
        let mut d = Self {
            spec,
            gamma_0,
            gamma_1,
            gamma_d,
            s_r,
            rendezvous_time,
            rate,
            anchors: None,
        };
        if let Some(limit) = spec.speed_limit.filter(|l| !l.is_empty()) {
            d.limit_by(limit);
        }
        d
    }

    /// Integrates the desired curve under `limit` from time 0 to the last
    /// anchor, and the rendezvous time where its distance reaches `s_r`.
    fn limit_by(&mut self, limit: RoadSpeedLimit) {
        let mut anchors = [Progress::default(); ANCHORS];
        let h = ANCHOR_INTERVAL / SUBSTEPS as f64;
        let (mut p, mut t_r) = (Progress::default(), f64::INFINITY);
        for (i, slot) in anchors.iter_mut().enumerate().skip(1) {
            let t0 = (i - 1) as f64 * ANCHOR_INTERVAL;
            for j in 0..SUBSTEPS {
                let t = t0 + j as f64 * h;
                let next = self.substep(&limit, t, p, h);
                if p.distance < self.s_r && next.distance >= self.s_r {
                    t_r = t + h * (self.s_r - p.distance) / (next.distance - p.distance);
                }
                p = next;
            }
            *slot = p;
        }
        self.rendezvous_time = t_r - self.spec.t_m;
        self.anchors = Some(anchors);
    }

    /// The road's limit and the stored points of a road-limited curve.
    fn limited(&self) -> Option<(&RoadSpeedLimit, &[Progress; ANCHORS])> {
        Some((self.spec.speed_limit.as_ref()?, self.anchors.as_ref()?))
    }

    /// model.md §7's desired speed \[m/s\] at time `t` \[s\] and distance
    /// since `t_m` `distance` \[m\], before any limit.
    fn descent_speed(&self, t: f64, distance: f64) -> f64 {
        if t < self.spec.t_m {
            self.spec.v0
        } else if distance < self.s_r {
            self.spec.v0 + self.rate * distance
        } else {
            self.spec.v_f
        }
    }

    fn limited_speed(&self, limit: &RoadSpeedLimit, t: f64, p: Progress) -> f64 {
        let v = self.descent_speed(t, p.distance);
        let cap = limit.speed(p.arc_length);
        if cap < v {
            cap
        } else {
            v
        }
    }

    /// `p` moved on by `h` \[s\] at speed `v` from time `t`; the distance
    /// counts only the part after `t_m`.
    fn moved(&self, t: f64, p: Progress, h: f64, v: f64) -> Progress {
        let from = if t > self.spec.t_m { t } else { self.spec.t_m };
        let after = t + h - from;
        Progress {
            arc_length: p.arc_length + h * v,
            distance: p.distance + if after > 0.0 { after * v } else { 0.0 },
        }
    }

    /// One midpoint-rule step of `h` \[s\] from `(t, p)` under `limit`.
    fn substep(&self, limit: &RoadSpeedLimit, t: f64, p: Progress, h: f64) -> Progress {
        let v1 = self.limited_speed(limit, t, p);
        let mid = self.moved(t, p, 0.5 * h, v1);
        let v2 = self.limited_speed(limit, t + 0.5 * h, mid);
        self.moved(t, p, h, v2)
    }

    /// The desired curve's progress at time `t` \[s\]: closed form (model.md
    /// §7), or integrated from the anchor before `t` under the road's limit.
    pub fn progress(&self, t: f64) -> Progress {
        let Some((limit, anchors)) = self.limited() else {
            return Progress {
                arc_length: self.closed_arc_length(t),
                distance: self.closed_distance(t),
            };
        };
        if t.is_nan() {
            return Progress {
                arc_length: f64::NAN,
                distance: f64::NAN,
            };
        }
        if t <= 0.0 {
            let v = self.limited_speed(limit, 0.0, Progress::default());
            return Progress {
                arc_length: v * if t < 0.0 { t } else { 0.0 },
                distance: 0.0,
            };
        }
        let i = libm::floor(t / ANCHOR_INTERVAL);
        let i = if i < (ANCHORS - 1) as f64 {
            i as usize
        } else {
            ANCHORS - 1
        };
        let t_i = i as f64 * ANCHOR_INTERVAL;
        let p_i = anchors.get(i).copied().unwrap_or_default();
        let span = t - t_i;
        if span > ANCHOR_INTERVAL {
            // beyond the table: on at the last speed
            let v = self.limited_speed(limit, t_i, p_i);
            return self.moved(t_i, p_i, span, v);
        }
        // the anchors' own sub-steps, then the part of one: every time
        // between two sub-steps shares the steps before it
        let h = ANCHOR_INTERVAL / SUBSTEPS as f64;
        let mut p = p_i;
        for j in 0..SUBSTEPS {
            let t_j = t_i + j as f64 * h;
            let rest = t - t_j;
            if rest <= 0.0 {
                break;
            }
            p = self.substep(limit, t_j, p, if rest < h { rest } else { h });
        }
        p
    }

    /// Distance flown since `t_m` \[m\] at time `t` \[s\] (0 before `t_m`).
    pub fn distance_since_start(&self, t: f64) -> f64 {
        self.progress(t).distance
    }

    fn closed_distance(&self, t: f64) -> f64 {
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

    /// Desired speed `v_d` \[m/s\], height `e_z,d` \[m\] and UGV arc length
    /// `s_d` \[m\] at time `t` \[s\].
    pub fn speed_height_arc_length(&self, t: f64) -> (f64, f64, f64) {
        let Some((limit, _)) = self.limited() else {
            let (v, z) = self.closed_speed_height(t);
            return (v, z, self.closed_arc_length(t));
        };
        let p = self.progress(t);
        let v = self.limited_speed(limit, t, p);
        let z = if p.distance < self.s_r {
            self.spec.z0 - p.distance * libm::sin(self.gamma_d)
        } else {
            0.0
        };
        (v, z, p.arc_length)
    }

    /// Desired speed `v_d` \[m/s\] and height `e_z,d` \[m\] at time `t` \[s\].
    pub fn speed_height(&self, t: f64) -> (f64, f64) {
        let (v, z, _) = self.speed_height_arc_length(t);
        (v, z)
    }

    fn closed_speed_height(&self, t: f64) -> (f64, f64) {
        let tau = t - self.spec.t_m;
        if tau <= 0.0 {
            (self.spec.v0, self.spec.z0)
        } else if tau >= self.rendezvous_time {
            (self.spec.v_f, 0.0)
        } else {
            let sigma = self.closed_distance(t);
            (
                self.spec.v0 + self.rate * sigma,
                self.spec.z0 - sigma * libm::sin(self.gamma_d),
            )
        }
    }

    /// Desired arc length travelled by the UGV `s_d` \[m\] at time `t` \[s\].
    pub fn arc_length(&self, t: f64) -> f64 {
        self.progress(t).arc_length
    }

    fn closed_arc_length(&self, t: f64) -> f64 {
        let before = if t < self.spec.t_m { t } else { self.spec.t_m };
        self.spec.v0 * before + self.closed_distance(t)
    }
}

/// The desired state and input at time `t` \[s\] (model.md §7): zero errors, the
/// desired speed and height, and the level-flight trim at the desired airspeed.
pub fn desired(model: &Model, descent: &Descent, t: f64) -> ([f64; NX], [f64; NU]) {
    let (v_d, ez_d, s_d) = descent.speed_height_arc_length(t);
    let mut x = [0.0; NX];
    x[state::EZ] = ez_d;
    x[state::VG] = v_d;
    x[state::SG] = s_d;
    let chi = model.path.heading_at(s_d);
    let air = air_data(v_d, chi, 0.0, &model.wind);
    let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
    (x, [thrust, 0.0, cl, 0.0])
}
