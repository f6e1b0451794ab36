//! The vehicles' telemetry as received (docs/companion.md, "Messages"):
//! the latest `HEARTBEAT`, `LOCAL_POSITION_NED`, `ATTITUDE` and `WIND_COV`
//! of the UAV and of the UGV, with the companion's receive time; every
//! message that is not one of these from one of the two system ids, or
//! older than the one it would replace, is counted and dropped. From them
//! [`Telemetry::estimate`] makes the onboard loop's estimate.

use super::frame::Placement;
use mavlink::dialects::common::MavMessage;
use mavlink::MavHeader;
use rdv_core::model::{Model, UavState, UgvState, NX};
use rdv_core::path::Path;
use rdv_core::wind::Wind;
use serde::Serialize;

/// Which vehicle a message is from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vehicle {
    /// The fixed-wing UAV.
    Uav,
    /// The ground vehicle.
    Ugv,
}

/// What became of a received message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Received {
    /// Stored: it is the newest of its kind from that vehicle.
    Accepted(Vehicle),
    /// From a system id that is neither vehicle's.
    OtherSystem,
    /// A message rdv does not read.
    Unused,
    /// Older than the stored one of its kind (its timestamp went back).
    OutOfOrder,
    /// A field that is not a finite number.
    NonFinite,
}

/// The counts of what was received, by what became of it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Messages stored.
    pub accepted: u64,
    /// Errors the MAVLink parser returned. rust-mavlink skips frames with
    /// a bad checksum, truncated frames and unknown ids itself, silently:
    /// those are not counted here (they never reach rdv).
    pub parse_errors: u64,
    /// Messages from another system id.
    pub other_system: u64,
    /// Messages rdv does not read.
    pub unused: u64,
    /// Messages whose timestamp went back.
    pub out_of_order: u64,
    /// Messages with a non-finite field.
    pub non_finite: u64,
    /// Errors of the link itself (reads that failed).
    pub link_errors: u64,
    /// Frames missing from each sender's sequence numbers (MAVLink's
    /// measure of link loss, as ground stations show it): frames lost on
    /// the way or skipped by the parser as corrupt.
    pub sequence_gaps: u64,
}

impl Counters {
    /// Counts one outcome.
    pub fn count(&mut self, r: Received) {
        match r {
            Received::Accepted(_) => self.accepted += 1,
            Received::OtherSystem => self.other_system += 1,
            Received::Unused => self.unused += 1,
            Received::OutOfOrder => self.out_of_order += 1,
            Received::NonFinite => self.non_finite += 1,
        }
    }
}

/// A stored message: its content, its own timestamp and when it arrived
/// \[s on the companion's clock\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamped<T> {
    /// The content.
    pub value: T,
    /// Its timestamp (ms since the sender's boot; `WIND_COV`: us).
    pub stamp: u64,
    /// When it arrived \[s\].
    pub received: f64,
}

/// Position and velocity in the local NED frame \[m, m/s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionVelocity {
    /// Position (north, east, down) \[m\].
    pub position: [f64; 3],
    /// Velocity (north, east, down) \[m/s\].
    pub velocity: [f64; 3],
}

/// One vehicle's latest messages.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleTelemetry {
    /// When its last `HEARTBEAT` arrived \[s\].
    pub heartbeat: Option<f64>,
    /// Its last `LOCAL_POSITION_NED`.
    pub position: Option<Stamped<PositionVelocity>>,
    /// Its last `ATTITUDE`: roll, pitch, yaw \[rad\].
    pub attitude: Option<Stamped<[f64; 3]>>,
    /// Its last `WIND_COV`: the wind (north, east, down) \[m/s\].
    pub wind: Option<Stamped<[f64; 3]>>,
}

impl VehicleTelemetry {
    /// When its last position arrived \[s\], if one did.
    pub fn position_time(&self) -> Option<f64> {
        self.position.map(|p| p.received)
    }
}

/// Both vehicles' telemetry.
#[derive(Clone, Debug, PartialEq)]
pub struct Telemetry {
    uav_sysid: u8,
    ugv_sysid: u8,
    /// The UAV's messages.
    pub uav: VehicleTelemetry,
    /// The UGV's messages.
    pub ugv: VehicleTelemetry,
    /// What was received.
    pub counters: Counters,
    /// When each vehicle's positions have arrived without a gap over the
    /// timeout, since \[s\] (engagement needs 1 s of it).
    fresh_since: [Option<f64>; 2],
    /// The last sequence number of each sender (system, component).
    sequences: std::collections::BTreeMap<(u32, u8), u8>,
}

/// Stores `new` in `slot` unless its stamp is older than the stored one.
fn store<T: Copy>(slot: &mut Option<Stamped<T>>, new: Stamped<T>) -> bool {
    match slot {
        Some(old) if new.stamp < old.stamp => false,
        _ => {
            *slot = Some(new);
            true
        }
    }
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Telemetry {
    /// Telemetry of the UAV `uav_sysid` and the UGV `ugv_sysid`, none yet.
    pub fn new(uav_sysid: u8, ugv_sysid: u8) -> Self {
        Self {
            uav_sysid,
            ugv_sysid,
            uav: VehicleTelemetry::default(),
            ugv: VehicleTelemetry::default(),
            counters: Counters::default(),
            fresh_since: [None; 2],
            sequences: std::collections::BTreeMap::new(),
        }
    }

    /// Takes one received message (arrived at `now` \[s\]); a position
    /// that arrives more than `timeout` \[s\] after the previous one
    /// restarts its vehicle's freshness.
    pub fn receive(
        &mut self,
        header: &MavHeader,
        msg: &MavMessage,
        now: f64,
        timeout: f64,
    ) -> Received {
        self.count_sequence(header);
        let r = self.classify(header, msg, now, timeout);
        self.counters.count(r);
        r
    }

    /// Counts the frames missing between a sender's last sequence number
    /// and this one (a jump back of more than half the range is a reorder
    /// or a restart, not a loss).
    fn count_sequence(&mut self, header: &MavHeader) {
        let key = (header.system_id, header.component_id);
        if let Some(last) = self.sequences.insert(key, header.sequence) {
            let gap = header.sequence.wrapping_sub(last).wrapping_sub(1);
            if gap < 128 {
                self.counters.sequence_gaps += u64::from(gap);
            }
        }
    }

    fn classify(
        &mut self,
        header: &MavHeader,
        msg: &MavMessage,
        now: f64,
        timeout: f64,
    ) -> Received {
        let (vehicle, index) = if header.system_id == u32::from(self.uav_sysid) {
            (Vehicle::Uav, 0)
        } else if header.system_id == u32::from(self.ugv_sysid) {
            (Vehicle::Ugv, 1)
        } else {
            return Received::OtherSystem;
        };
        let previous = self.of(vehicle).position_time();
        let v = match vehicle {
            Vehicle::Uav => &mut self.uav,
            Vehicle::Ugv => &mut self.ugv,
        };
        let stored = match msg {
            MavMessage::HEARTBEAT(_) => {
                v.heartbeat = Some(now);
                true
            }
            MavMessage::LOCAL_POSITION_NED(m) => {
                if !finite(&[m.x, m.y, m.z, m.vx, m.vy, m.vz]) {
                    return Received::NonFinite;
                }
                let value = PositionVelocity {
                    position: [m.x.into(), m.y.into(), m.z.into()],
                    velocity: [m.vx.into(), m.vy.into(), m.vz.into()],
                };
                let ok = store(
                    &mut v.position,
                    Stamped {
                        value,
                        stamp: m.time_boot_ms.into(),
                        received: now,
                    },
                );
                if ok {
                    let gap = previous.is_none_or(|p| now - p > timeout);
                    if gap {
                        self.fresh_since[index] = Some(now);
                    }
                }
                ok
            }
            MavMessage::ATTITUDE(m) if vehicle == Vehicle::Uav => {
                if !finite(&[m.roll, m.pitch, m.yaw]) {
                    return Received::NonFinite;
                }
                store(
                    &mut v.attitude,
                    Stamped {
                        value: [m.roll.into(), m.pitch.into(), m.yaw.into()],
                        stamp: m.time_boot_ms.into(),
                        received: now,
                    },
                )
            }
            MavMessage::WIND_COV(m) if vehicle == Vehicle::Uav => {
                if !finite(&[m.wind_x, m.wind_y, m.wind_z]) {
                    return Received::NonFinite;
                }
                store(
                    &mut v.wind,
                    Stamped {
                        value: [m.wind_x.into(), m.wind_y.into(), m.wind_z.into()],
                        stamp: m.time_usec,
                        received: now,
                    },
                )
            }
            _ => return Received::Unused,
        };
        if stored {
            Received::Accepted(vehicle)
        } else {
            Received::OutOfOrder
        }
    }

    /// One vehicle's messages.
    pub fn of(&self, v: Vehicle) -> &VehicleTelemetry {
        match v {
            Vehicle::Uav => &self.uav,
            Vehicle::Ugv => &self.ugv,
        }
    }

    /// How old \[s\] each vehicle's latest position is at `now`
    /// (infinite: none yet).
    pub fn age(&self, v: Vehicle, now: f64) -> f64 {
        self.of(v)
            .position_time()
            .map_or(f64::INFINITY, |t| now - t)
    }

    /// Whether vehicle `v`'s positions are fresh (younger than `timeout`)
    /// and have been without a gap for `span` \[s\] at `now`.
    pub fn fresh_for(&self, v: Vehicle, now: f64, timeout: f64, span: f64) -> bool {
        let index = match v {
            Vehicle::Uav => 0,
            Vehicle::Ugv => 1,
        };
        self.age(v, now) <= timeout
            && self.fresh_since[index].is_some_and(|since| now - since >= span)
    }

    /// The UAV's inertial state in the local frame (speed, course and
    /// flight path from its velocity, roll from `ATTITUDE`).
    pub fn uav_state(&self) -> Option<UavState> {
        let p = self.uav.position?.value;
        let roll = self.uav.attitude.map_or(0.0, |a| a.value[0]);
        let v = p.velocity;
        let horizontal = libm::hypot(v[0], v[1]);
        Some(UavState {
            position: p.position,
            speed: libm::sqrt(horizontal * horizontal + v[2] * v[2]),
            flight_path: libm::atan2(-v[2], horizontal),
            course: libm::atan2(v[1], v[0]),
            roll,
        })
    }

    /// The UAV's wind estimate (`WIND_COV`) in the plan frame of
    /// `placement` \[m/s, NED\], if one arrived.
    pub fn wind_in(&self, placement: &Placement) -> Option<Wind> {
        let v = placement.vector_to_plan(&self.uav.wind?.value);
        Some(Wind {
            north: v[0],
            east: v[1],
            down: v[2],
        })
    }

    /// The UGV's course in the local frame \[rad\] (from its velocity).
    pub fn ugv_course(&self) -> Option<f64> {
        let v = self.ugv.position?.value.velocity;
        Some(libm::atan2(v[1], v[0]))
    }

    /// The onboard loop's estimate in the plan frame of `placement`: the
    /// error state of model.md §4 (the UGV's arc length by projection onto
    /// the path, searched near `arc_hint` \[m\]) and the wind (the UAV's
    /// `WIND_COV`, else `default_wind`).
    pub fn estimate(
        &self,
        model: &Model,
        placement: &Placement,
        arc_hint: f64,
        default_wind: &Wind,
    ) -> Option<Estimate> {
        let uav_local = self.uav_state()?;
        let g = self.ugv.position?.value;
        let pos = placement.point_to_plan(&uav_local.position);
        let vel = placement.vector_to_plan(&self.uav.position?.value.velocity);
        let uav = UavState {
            position: pos,
            course: libm::atan2(vel[1], vel[0]),
            ..uav_local
        };
        let gp = placement.point_to_plan(&g.position);
        let arc = project(&model.path, [gp[0], gp[1]], arc_hint);
        let gv = placement.vector_to_plan(&g.velocity);
        let heading = model.path.heading_at(arc);
        let speed = gv[0] * libm::cos(heading) + gv[1] * libm::sin(heading);
        let ugv = UgvState {
            position: model.path.position(arc),
            speed,
            arc_length: arc,
        };
        // the course error comes in [-pi, pi] (Model::to_error)
        let x = model.to_error(&uav, &ugv);
        let wind = self.wind_in(placement).unwrap_or(*default_wind);
        x.iter()
            .all(|v| v.is_finite())
            .then_some(Estimate { x, wind, arc })
    }
}

/// The onboard estimate made from telemetry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The error state (model.md §4).
    pub x: [f64; NX],
    /// The wind in the plan frame \[m/s, NED\].
    pub wind: Wind,
    /// The UGV's arc length along its path \[m\].
    pub arc: f64,
}

/// The arc length \[m\] of the path point nearest `q` (plan frame), in
/// `[0, length]`: a scan of 0.5 m steps over `hint - 20 m .. hint + 60 m`
/// (the UGV moves forward by less than that between two estimates), then
/// Newton steps along the tangent.
pub fn project(path: &Path, q: [f64; 2], hint: f64) -> f64 {
    let len = path.length();
    let clamp = |s: f64| s.clamp(0.0, len.max(0.0));
    let dist2 = |s: f64| {
        let p = path.position(s);
        (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1])
    };
    let lo = clamp(if hint.is_finite() { hint } else { 0.0 } - 20.0);
    let mut best = (lo, dist2(lo));
    for i in 1..=160 {
        let s = clamp(lo + 0.5 * f64::from(i));
        let d = dist2(s);
        if d < best.1 {
            best = (s, d);
        }
    }
    let mut s = best.0;
    for _ in 0..4 {
        let p = path.position(s);
        let h = path.heading_at(s);
        let along = (q[0] - p[0]) * libm::cos(h) + (q[1] - p[1]) * libm::sin(h);
        s = clamp(s + along);
    }
    s
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA};

    fn header(sysid: u32) -> MavHeader {
        MavHeader {
            system_id: sysid,
            component_id: 1,
            sequence: 0,
        }
    }

    /// Gaps in a sender's sequence numbers are counted across the wrap;
    /// a repeat or a jump back is not a loss.
    #[test]
    fn sequence_gaps_count_the_missing_frames() {
        let mut t = Telemetry::new(1, 2);
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        for (seq, sysid) in [
            (250u8, 1u32),
            (251, 1),
            (254, 1),
            (1, 1),
            (7, 2),
            (1, 1),
            (0, 1),
        ] {
            let h = MavHeader {
                sequence: seq,
                ..header(sysid)
            };
            t.receive(&h, &hb, 0.0, 0.5);
        }
        // 252, 253 and 255, 0 missing; system 2 apart; the repeat of 1 and
        // the step back to 0 are not losses
        assert_eq!(t.counters.sequence_gaps, 4);
    }

    fn position(t: u32, x: f32) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: t,
            x,
            y: 0.0,
            z: -10.0,
            vx: 15.0,
            vy: 0.0,
            vz: 0.0,
        })
    }

    /// Other system ids, unused messages, timestamps that go back and
    /// non-finite fields are dropped and counted; the newest is kept.
    #[test]
    fn telemetry_drops_and_counts_what_it_cannot_use() {
        let mut t = Telemetry::new(1, 2);
        assert_eq!(
            t.receive(&header(1), &position(100, 1.0), 0.0, 0.5),
            Received::Accepted(Vehicle::Uav)
        );
        assert_eq!(
            t.receive(&header(255), &position(200, 2.0), 0.01, 0.5),
            Received::OtherSystem
        );
        assert_eq!(
            t.receive(&header(1), &position(50, 3.0), 0.02, 0.5),
            Received::OutOfOrder
        );
        assert_eq!(
            t.receive(&header(1), &position(60, f32::NAN), 0.03, 0.5),
            Received::NonFinite
        );
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        assert_eq!(
            t.receive(&header(2), &hb, 0.04, 0.5),
            Received::Accepted(Vehicle::Ugv)
        );
        let unused =
            MavMessage::SYSTEM_TIME(mavlink::dialects::common::SYSTEM_TIME_DATA::default());
        assert_eq!(t.receive(&header(1), &unused, 0.05, 0.5), Received::Unused);
        assert_eq!(t.uav.position.unwrap().value.position[0], 1.0);
        let c = t.counters;
        assert_eq!(
            (
                c.accepted,
                c.other_system,
                c.out_of_order,
                c.non_finite,
                c.unused
            ),
            (2, 1, 1, 1, 1)
        );
    }

    /// Freshness needs a second of positions without a gap over the timeout.
    #[test]
    fn freshness_restarts_after_a_gap() {
        let mut t = Telemetry::new(1, 2);
        for k in 0..30u32 {
            let now = 0.04 * f64::from(k);
            t.receive(&header(1), &position(40 * k, 0.0), now, 0.5);
        }
        assert!(t.fresh_for(Vehicle::Uav, 1.17, 0.5, 1.0));
        assert!(!t.fresh_for(Vehicle::Ugv, 1.17, 0.5, 1.0));
        // a gap of 0.8 s restarts it
        t.receive(&header(1), &position(2000, 0.0), 2.0, 0.5);
        assert!(!t.fresh_for(Vehicle::Uav, 2.1, 0.5, 1.0));
        assert!(!t.fresh_for(Vehicle::Uav, 2.6, 0.5, 1.0));
    }

    /// The projection finds the arc length of a point beside a turning path.
    #[test]
    fn projection_finds_the_nearest_arc_length() {
        let s = rdv_core::scenario::Scenario::turn90();
        let path = s.path;
        for arc in [0.0, 35.0, 80.5, 140.0] {
            let p = path.position(arc);
            let h = path.heading_at(arc);
            let q = [p[0] - 0.7 * libm::sin(h), p[1] + 0.7 * libm::cos(h)];
            let found = project(&path, q, arc - 10.0);
            assert!((found - arc).abs() < 1e-6, "{arc}: {found}");
        }
    }
}
