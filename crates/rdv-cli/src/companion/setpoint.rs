//! The setpoints rdv streams (docs/companion.md, "Setpoints"): for the UAV
//! the plan's position and velocity at the stream's time and the
//! acceleration that the PRONTO regulator's command gives through the
//! point-mass model (model.md §2) at the estimated state; for the UGV its
//! planned position and velocity along its path and its planned
//! acceleration. In a go-around: a climb-out along the course held at the
//! abort, and the UGV told to hold its speed. All in the local NED frame.

use super::frame::Placement;
use super::telemetry::Estimate;
use mavlink::dialects::common::{
    MavFrame, MavMessage, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use rdv_core::model::{input, Model, UavState};
use rdv_core::onboard::tracking::{plan_at, track};
use rdv_core::problem::Problem;
use rdv_core::pronto::Knot;
use rdv_core::rk4::State;
use serde::Serialize;

/// A plan as the stream reads it: a copy of the plan in force, made when
/// it took over, so the stream never waits for a replan.
#[derive(Clone, Debug)]
pub struct PlanCopy {
    /// Its problem (its clock: `problem.start_time`).
    pub problem: Problem,
    /// Its knots.
    pub knots: Vec<Knot>,
    /// Where it sits in the local frame.
    pub placement: Placement,
}

/// One vehicle's setpoint in the local NED frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Setpoint {
    /// Position \[m\]; `None`: not set (velocity only).
    pub position: Option<[f64; 3]>,
    /// Velocity \[m/s\].
    pub velocity: [f64; 3],
    /// Acceleration \[m/s^2\].
    pub acceleration: [f64; 3],
}

/// Both vehicles' setpoints at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Setpoints {
    /// The UAV's.
    pub uav: Setpoint,
    /// The UGV's.
    pub ugv: Setpoint,
}

/// The inertial velocity \[m/s, NED\] of a UAV state.
pub fn velocity(a: &UavState) -> [f64; 3] {
    let (cg, sg) = (libm::cos(a.flight_path), libm::sin(a.flight_path));
    [
        a.speed * libm::cos(a.course) * cg,
        a.speed * libm::sin(a.course) * cg,
        -a.speed * sg,
    ]
}

/// The inertial acceleration \[m/s^2, NED\] of the UAV in state `a` under
/// the inputs `u` (model.md §2): the derivative of [`velocity`] along the
/// dynamics, `dv/dt t + v dgamma/dt n_gamma + v cos(gamma) dchi/dt n_chi`.
pub fn acceleration(model: &Model, a: &UavState, u: &[f64; 4]) -> [f64; 3] {
    let d = model.uav_dynamics(a, u);
    let (v, g, c) = (a.speed, a.flight_path, a.course);
    let (cg, sg, cc, sc) = (libm::cos(g), libm::sin(g), libm::cos(c), libm::sin(c));
    [
        d.speed * cc * cg - v * d.flight_path * sg * cc - v * d.course * cg * sc,
        d.speed * sc * cg - v * d.flight_path * sg * sc + v * d.course * cg * cc,
        -d.speed * sg - v * d.flight_path * cg,
    ]
}

impl PlanCopy {
    /// The setpoints at plan time `t` \[s\] for the estimate `est` (in the
    /// plan frame): the plan's positions and velocities, the regulator's
    /// acceleration for the UAV, the plan's acceleration for the UGV.
    pub fn setpoints(&self, t: f64, est: Option<&Estimate>) -> Option<Setpoints> {
        let p = &self.problem;
        let (xp, up, _) = plan_at(p, &self.knots, t)?;
        let xa: [f64; 9] = xp.into();
        let (uav, ugv) = p.model.to_inertial(&xa);
        let u: [f64; 4] = match est {
            Some(e) => track(p, &self.knots, t, &State::from(e.x)).into(),
            None => up.into(),
        };
        // the regulator's command acts on the aircraft as it is
        let (at, model) = match est {
            Some(e) => (
                p.model.to_inertial(&e.x).0,
                Model {
                    wind: e.wind,
                    ..p.model
                },
            ),
            None => (uav, p.model),
        };
        let pl = &self.placement;
        let heading = p.model.path.heading_at(ugv.arc_length);
        let (ch, sh) = (libm::cos(heading), libm::sin(heading));
        let a4 = u[input::ACCEL];
        let lateral = ugv.speed * ugv.speed * p.model.path.curvature(ugv.arc_length);
        let out = Setpoints {
            uav: Setpoint {
                position: Some(pl.point_to_local(&uav.position)),
                velocity: pl.vector_to_local(&velocity(&uav)),
                acceleration: pl.vector_to_local(&acceleration(&model, &at, &u)),
            },
            ugv: Setpoint {
                position: Some(pl.point_to_local(&[ugv.position[0], ugv.position[1], 0.0])),
                velocity: pl.vector_to_local(&[ugv.speed * ch, ugv.speed * sh, 0.0]),
                acceleration: pl.vector_to_local(&[
                    a4 * ch - lateral * sh,
                    a4 * sh + lateral * ch,
                    0.0,
                ]),
            },
        };
        let all = [
            out.uav.velocity,
            out.uav.acceleration,
            out.ugv.velocity,
            out.ugv.acceleration,
        ];
        let finite = all.iter().flatten().all(|v| v.is_finite())
            && out
                .uav
                .position
                .is_some_and(|q| q.iter().all(|v| v.is_finite()));
        finite.then_some(out)
    }
}

/// A go-around's climb-out (docs/companion.md, "Go-around"): from where the
/// UAV was at the abort, along its course then, at its speed then, climbing
/// at `climb_angle` to `safe_height`; the UGV holds its velocity then.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClimbOut {
    /// When it began \[s, the companion's clock\].
    pub since: f64,
    /// The UAV's position then \[m, local NED\].
    pub start: [f64; 3],
    /// Its course \[rad, local\].
    pub course: f64,
    /// Its ground speed \[m/s\] (at least the go-around's airspeed).
    pub speed: f64,
    /// The climb's flight path angle \[rad\].
    pub climb_angle: f64,
    /// The height to climb to \[m\].
    pub safe_height: f64,
    /// The UGV's velocity then \[m/s, local NED\].
    pub ugv_velocity: [f64; 3],
}

impl ClimbOut {
    /// The setpoints at `now` \[s, the companion's clock\].
    pub fn setpoints(&self, now: f64) -> Setpoints {
        let dt = (now - self.since).max(0.0);
        let (cc, sc) = (libm::cos(self.course), libm::sin(self.course));
        let along = self.speed * libm::cos(self.climb_angle);
        let climb = self.speed * libm::sin(self.climb_angle);
        let h0 = -self.start[2];
        let h = (h0 + climb * dt).min(self.safe_height.max(h0));
        let climbing = h < self.safe_height;
        Setpoints {
            uav: Setpoint {
                position: Some([
                    self.start[0] + along * dt * cc,
                    self.start[1] + along * dt * sc,
                    -h,
                ]),
                velocity: [along * cc, along * sc, if climbing { -climb } else { 0.0 }],
                acceleration: [0.0; 3],
            },
            ugv: Setpoint {
                position: None,
                velocity: self.ugv_velocity,
                acceleration: [0.0; 3],
            },
        }
    }
}

/// `SET_POSITION_TARGET_LOCAL_NED` (84) for `target_system` (component 1,
/// the autopilot) in `MAV_FRAME_LOCAL_NED`: position, velocity and
/// acceleration set, yaw and yaw rate ignored (position ignored where the
/// setpoint has none); `time_boot_ms` the companion's.
pub fn message(s: &Setpoint, target_system: u8, time_boot_ms: u32) -> MavMessage {
    let mut mask = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    let p = match s.position {
        Some(p) => p,
        None => {
            mask |= PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE;
            [0.0; 3]
        }
    };
    let f = |v: f64| v as f32;
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x: f(p[0]),
        y: f(p[1]),
        z: f(p[2]),
        vx: f(s.velocity[0]),
        vy: f(s.velocity[1]),
        vz: f(s.velocity[2]),
        afx: f(s.acceleration[0]),
        afy: f(s.acceleration[1]),
        afz: f(s.acceleration[2]),
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: mask,
        target_system,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use rdv_core::scenario::Scenario;

    /// The acceleration is the derivative of the velocity along the
    /// dynamics: against a central difference of one RK4-free Euler pair.
    #[test]
    fn acceleration_is_the_velocity_derivative() {
        let s = Scenario::straight();
        let model = s.model();
        let a = UavState {
            position: [0.0, 0.0, -30.0],
            speed: 17.0,
            flight_path: -0.05,
            course: 0.7,
            roll: 0.2,
        };
        let u = [6.0, 0.1, 0.6, 0.0];
        let acc = acceleration(&model, &a, &u);
        let d = model.uav_dynamics(&a, &u);
        let h = 1e-6;
        let moved = |k: f64| UavState {
            speed: a.speed + k * h * d.speed,
            flight_path: a.flight_path + k * h * d.flight_path,
            course: a.course + k * h * d.course,
            ..a
        };
        let (vp, vm) = (velocity(&moved(1.0)), velocity(&moved(-1.0)));
        for i in 0..3 {
            let fd = (vp[i] - vm[i]) / (2.0 * h);
            assert!(
                (fd - acc[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                "{i}: {fd} vs {}",
                acc[i]
            );
        }
    }

    /// The climb-out climbs along the course to the safe height and stays.
    #[test]
    fn climb_out_climbs_to_the_safe_height_along_the_course() {
        let c = ClimbOut {
            since: 10.0,
            start: [0.0, 0.0, -8.0],
            course: core::f64::consts::FRAC_PI_2,
            speed: 16.0,
            climb_angle: 0.1,
            safe_height: 30.0,
            ugv_velocity: [0.0, 10.0, 0.0],
        };
        let s = c.setpoints(12.0).uav;
        let p = s.position.unwrap();
        assert!(p[0].abs() < 1e-9 && p[1] > 30.0 && -p[2] > 8.0 && s.velocity[2] < 0.0);
        let late = c.setpoints(100.0).uav;
        assert_eq!(late.position.unwrap()[2], -30.0);
        assert_eq!(late.velocity[2], 0.0);
        assert!(c.setpoints(12.0).ugv.position.is_none());
    }

    /// The message carries the setpoint and its mask: position ignored
    /// only where there is none.
    #[test]
    fn message_sets_the_mask_for_what_is_given() {
        let s = Setpoint {
            position: None,
            velocity: [1.0, 2.0, 0.0],
            acceleration: [0.0; 3],
        };
        match message(&s, 2, 5) {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                assert!(m
                    .type_mask
                    .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE));
                assert!(!m
                    .type_mask
                    .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE));
                assert_eq!(
                    (m.target_system, m.vy, m.coordinate_frame),
                    (2, 2.0, MavFrame::MAV_FRAME_LOCAL_NED)
                );
            }
            _ => panic!("not a setpoint"),
        }
    }
}
