//! Trims, the aggressiveness index and the desired curve `(x_d(t), u_d(t))`
//! of model.md §7.

use crate::lead::UavSpeedBand;
use crate::model::{principal_angle, state, Model, NU, NX};
use crate::params::Uav;
use crate::road_speed::RoadSpeedLimit;
use crate::wind::air_data;

/// Interval \[s\] between the stored points of an integrated desired curve
/// (road-limited or with the UAV's lead).
pub const ANCHOR_INTERVAL: f64 = 4.0;
/// Stored points of an integrated desired curve: it is integrated over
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
    /// The UAV's flyable ground speeds, by which it leads or trails the UGV
    /// (`None`: the UAV over the UGV, model.md §7; [`crate::lead`]).
    pub uav_band: Option<UavSpeedBand>,
}

/// How far the desired curve has come at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Desired UGV arc length `s_d` \[m\].
    pub arc_length: f64,
    /// Distance flown since `t_m`, `sigma` \[m\].
    pub distance: f64,
    /// Desired UAV lead along the road \[m\] of arc length ([`crate::lead`]).
    pub lead: f64,
}

/// The desired curve at one time, beyond its zero errors (model.md §7).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DesiredPoint {
    /// Desired UGV speed `v_G` \[m/s\].
    pub ugv_speed: f64,
    /// Desired UAV ground speed `v_A = v_G + e_v` \[m/s\] (the UGV's
    /// without a lead).
    pub uav_speed: f64,
    /// Desired height `e_z,d` \[m\] (negative, NED).
    pub height: f64,
    /// Desired UGV arc length `s_d` \[m\].
    pub arc_length: f64,
    /// Desired lead \[m\]: the UAV is on the road at arc length `s_d +
    /// lead` (0 without a lead).
    pub lead: f64,
}

/// Where an evaluation of an integrated desired curve left off: a full
/// sub-step of a stored interval and the progress there
/// ([`Descent::progress_from`]). The default is nowhere.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurveCursor {
    anchor: Option<usize>,
    step: usize,
    at: Progress,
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
    /// An integrated curve's progress every [`ANCHOR_INTERVAL`] from
    /// time 0 (under `spec.speed_limit` and `spec.uav_band`).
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
        let road = spec.speed_limit.filter(|l| !l.is_empty());
        if road.is_some() || spec.uav_band.is_some() {
            d.integrate();
        }
        d
    }

    /// Integrates the desired curve under the road's limit and the UAV's
    /// band from time 0 to the last anchor, and the rendezvous time where
    /// its distance reaches `s_r`.
    fn integrate(&mut self) {
        // the UGV's curve, and its rendezvous time, do not depend on the
        // lead; the lead's envelope closes at that time
        let band = self.spec.uav_band.take();
        self.integrate_pass();
        if band.is_some() {
            self.spec.uav_band = band;
            self.integrate_pass();
        }
    }

    fn integrate_pass(&mut self) {
        let mut anchors = [Progress::default(); ANCHORS];
        let h = ANCHOR_INTERVAL / SUBSTEPS as f64;
        let (mut p, mut t_r) = (Progress::default(), f64::INFINITY);
        for (i, slot) in anchors.iter_mut().enumerate().skip(1) {
            let t0 = (i - 1) as f64 * ANCHOR_INTERVAL;
            for j in 0..SUBSTEPS {
                let t = t0 + j as f64 * h;
                let next = self.substep(t, p, h);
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

    /// The desired UGV and UAV ground speeds \[m/s\] at time `t` \[s\] and
    /// progress `p`: the descent's speed under the road's limit, and the
    /// UAV's held to its band.
    fn speeds(&self, t: f64, p: Progress) -> (f64, f64) {
        let mut v = self.descent_speed(t, p.distance);
        if let Some(limit) = &self.spec.speed_limit {
            let cap = limit.speed(p.arc_length);
            if cap < v {
                v = cap;
            }
        }
        match &self.spec.uav_band {
            Some(band) => {
                let remaining = self.spec.t_m + self.rendezvous_time - t;
                (v, band.uav_speed(v, p.lead, p.arc_length, remaining))
            }
            None => (v, v),
        }
    }

    /// `p` moved on by `h` \[s\] at the speeds `(v_G, v_A)` from time `t`;
    /// the distance counts only the part after `t_m`.
    fn moved(&self, t: f64, p: Progress, h: f64, (v, v_a): (f64, f64)) -> Progress {
        let from = if t > self.spec.t_m { t } else { self.spec.t_m };
        let after = t + h - from;
        Progress {
            arc_length: p.arc_length + h * v,
            distance: p.distance + if after > 0.0 { after * v } else { 0.0 },
            lead: p.lead + h * (v_a - v),
        }
    }

    /// One midpoint-rule step of `h` \[s\] from `(t, p)`.
    fn substep(&self, t: f64, p: Progress, h: f64) -> Progress {
        let v1 = self.speeds(t, p);
        let mid = self.moved(t, p, 0.5 * h, v1);
        let v2 = self.speeds(t + 0.5 * h, mid);
        self.moved(t, p, h, v2)
    }

    /// The desired curve's progress at time `t` \[s\]: closed form (model.md
    /// §7), or integrated from the anchor before `t` under the road's limit
    /// and the UAV's band.
    pub fn progress(&self, t: f64) -> Progress {
        self.progress_from(&mut CurveCursor::default(), t)
    }

    /// [`Descent::progress`], integrating on from `cursor` where it is
    /// before `t` on the same stored interval, and leaving it at the last
    /// full sub-step before `t`: at increasing times each query costs a
    /// few sub-steps, not up to a whole interval's. The same bits as
    /// `progress(t)`.
    pub fn progress_from(&self, cursor: &mut CurveCursor, t: f64) -> Progress {
        let Some(anchors) = &self.anchors else {
            return Progress {
                arc_length: self.closed_arc_length(t),
                distance: self.closed_distance(t),
                lead: 0.0,
            };
        };
        if t.is_nan() {
            return Progress {
                arc_length: f64::NAN,
                distance: f64::NAN,
                lead: f64::NAN,
            };
        }
        if t <= 0.0 {
            // before the start: the start's speeds, held
            let v = self.speeds(0.0, Progress::default());
            let before = if t < 0.0 { t } else { 0.0 };
            return Progress {
                arc_length: v.0 * before,
                distance: 0.0,
                lead: (v.1 - v.0) * before,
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
            // beyond the table: on at the last speeds
            let v = self.speeds(t_i, p_i);
            return self.moved(t_i, p_i, span, v);
        }
        // the anchors' own sub-steps, then the part of one: every time
        // between two sub-steps shares the full steps before it, and the
        // cursor keeps them if it has taken none that `t` would not
        let h = ANCHOR_INTERVAL / SUBSTEPS as f64;
        let c = cursor;
        let last = c.step.checked_sub(1).map(|j| t_i + j as f64 * h);
        if c.anchor != Some(i) || last.is_some_and(|t_j| t - t_j < h) {
            *c = CurveCursor {
                anchor: Some(i),
                step: 0,
                at: p_i,
            };
        }
        while c.step < SUBSTEPS {
            let t_j = t_i + c.step as f64 * h;
            let rest = t - t_j;
            if rest < h {
                return if rest > 0.0 {
                    self.substep(t_j, c.at, rest)
                } else {
                    c.at
                };
            }
            c.at = self.substep(t_j, c.at, h);
            c.step += 1;
        }
        c.at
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

    /// The desired curve at time `t` \[s\] (model.md §7).
    pub fn point(&self, t: f64) -> DesiredPoint {
        self.point_from(&mut CurveCursor::default(), t)
    }

    /// [`Descent::point`] from `cursor` ([`Descent::progress_from`]).
    pub fn point_from(&self, cursor: &mut CurveCursor, t: f64) -> DesiredPoint {
        if self.anchors.is_none() {
            let (v, z) = self.closed_speed_height(t);
            return DesiredPoint {
                ugv_speed: v,
                uav_speed: v,
                height: z,
                arc_length: self.closed_arc_length(t),
                lead: 0.0,
            };
        }
        let p = self.progress_from(cursor, t);
        let (v, v_a) = self.speeds(t, p);
        let z = if p.distance < self.s_r {
            self.spec.z0 - p.distance * libm::sin(self.gamma_d)
        } else {
            0.0
        };
        DesiredPoint {
            ugv_speed: v,
            uav_speed: v_a,
            height: z,
            arc_length: p.arc_length,
            lead: p.lead,
        }
    }

    /// Desired UGV speed `v_d` \[m/s\], height `e_z,d` \[m\] and UGV arc
    /// length `s_d` \[m\] at time `t` \[s\].
    pub fn speed_height_arc_length(&self, t: f64) -> (f64, f64, f64) {
        let d = self.point(t);
        (d.ugv_speed, d.height, d.arc_length)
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

/// The desired state and input at time `t` \[s\] (model.md §7): zero errors
/// (but the UAV's lead and its speed error, if any), the desired speed and
/// height, and the level-flight trim at the desired UAV's airspeed;
/// `cursor` as in [`Descent::point_from`].
pub fn desired(
    model: &Model,
    descent: &Descent,
    cursor: &mut CurveCursor,
    t: f64,
) -> ([f64; NX], [f64; NU]) {
    let d = descent.point_from(cursor, t);
    let mut x = [0.0; NX];
    let chi_g = model.path.heading_at(d.arc_length);
    // the UAV on the road `lead` ahead: its place and course in the UGV's
    // frame (model.md §4)
    let chi = if d.lead == 0.0 {
        chi_g
    } else {
        let [dn, de] = model.path.displacement(d.arc_length, d.arc_length + d.lead);
        let (c, s) = (libm::cos(chi_g), libm::sin(chi_g));
        x[state::EX] = c * dn + s * de;
        x[state::EY] = -s * dn + c * de;
        let chi = model.path.heading_at(d.arc_length + d.lead);
        x[state::ECHI] = principal_angle(chi - chi_g);
        chi
    };
    x[state::EZ] = d.height;
    x[state::EV] = d.uav_speed - d.ugv_speed;
    x[state::VG] = d.ugv_speed;
    x[state::SG] = d.arc_length;
    let air = air_data(d.uav_speed, chi, 0.0, &model.wind);
    let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
    (x, [thrust, 0.0, cl, 0.0])
}
