//! The companion's threads (docs/companion.md, "Threads"): the receiver
//! (telemetry in), the stream (heartbeat, setpoints at the rate, the
//! telemetry watchdog), and the planner on the caller's thread
//! (engagement, the first plan, replans, the safety monitor). They share
//! the telemetry and the guidance (phase, plan copy, climb-out) under two
//! short-held locks; the stream reads a copy of the plan, so a replan
//! never delays a setpoint. Events go to the log over a channel.

use super::mission::Mission;
use super::phase::{GoAroundReason, Phase};
use super::setpoint::{message, ClimbOut, PlanCopy, Setpoints};
use super::telemetry::{Counters, Estimate, Received, Telemetry, Vehicle};
use super::{LinkSettings, COMPONENT_ID};
use crate::error::Error;
use crate::solve::Env;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, STATUSTEXT_DATA,
};
use mavlink::error::MessageReadError;
use mavlink::{MavConnection, MavHeader};
use rdv_core::model::state;
use rdv_core::onboard::{AbortReason, LoopMemory, Mode, OnboardLoop, ReplanReport};
use rdv_core::pronto::{IterationRecord, Knot};
use rdv_core::rk4::State;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// The link to the vehicles.
pub type Link = mavlink::Connection<MavMessage>;

/// What the companion logs, as it happens (times on its clock \[s\]).
#[derive(Clone, Debug)]
// each event is moved once, into the log thread's channel: boxing the
// setpoint ticks would allocate 20 times a second for nothing
#[allow(clippy::large_enum_variant)]
pub enum Event {
    /// A message received, and what became of it.
    Received {
        /// When.
        t: f64,
        /// Its header.
        header: MavHeader,
        /// The message.
        message: Box<MavMessage>,
        /// Its fate.
        outcome: Received,
    },
    /// The setpoints sent, with the estimate they were made for.
    Sent {
        /// When.
        t: f64,
        /// The setpoints.
        setpoints: Setpoints,
        /// The estimate (plan frame) and the plan's error state at `t`.
        estimate: Option<(Estimate, [f64; 9])>,
        /// The phase.
        phase: Phase,
    },
    /// A phase change and its `STATUSTEXT`.
    Status {
        /// When.
        t: f64,
        /// The text sent.
        text: String,
    },
    /// A plan that took over (the UAV's path, local NED).
    Plan {
        /// When.
        t: f64,
        /// Its path.
        path: Vec<[f64; 3]>,
    },
    /// A replan.
    Replan {
        /// When (the companion's clock).
        t: f64,
        /// The loop's report.
        report: ReplanReport,
    },
}

/// What the threads share.
pub struct Shared {
    link: Link,
    settings: LinkSettings,
    clock: Instant,
    /// Set by a signal: everything winds down.
    pub stop: Arc<AtomicBool>,
    telemetry: Mutex<Telemetry>,
    guidance: Mutex<Guidance>,
    log: Mutex<Option<Sender<Event>>>,
}

/// The guidance the stream follows.
#[derive(Clone, Debug)]
struct Guidance {
    phase: Phase,
    plan: Option<Arc<PlanCopy>>,
    climb: Option<ClimbOut>,
    /// The companion's time of plan time 0 \[s\].
    engaged_at: f64,
    /// The UGV's arc length at the last estimate \[m\].
    arc_hint: f64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    /// The shared state of a companion on `link`.
    pub fn new(
        link: Link,
        settings: LinkSettings,
        log: Sender<Event>,
        stop: Arc<AtomicBool>,
    ) -> Self {
        Self {
            telemetry: Mutex::new(Telemetry::new(settings.uav_sysid, settings.ugv_sysid)),
            link,
            settings,
            clock: Instant::now(),
            stop,
            guidance: Mutex::new(Guidance {
                phase: Phase::Waiting("telemetry".into()),
                plan: None,
                climb: None,
                engaged_at: 0.0,
                arc_hint: 0.0,
            }),
            log: Mutex::new(Some(log)),
        }
    }

    /// Seconds since the companion started.
    pub fn now(&self) -> f64 {
        self.clock.elapsed().as_secs_f64()
    }

    fn log(&self, e: Event) {
        // a closed log (it failed) must not stop the flight
        if let Some(tx) = lock(&self.log).as_ref() {
            let _ = tx.send(e);
        }
    }

    /// Closes the log's channel: the log thread then finishes.
    pub fn close_log(&self) {
        lock(&self.log).take();
    }

    fn header(&self) -> MavHeader {
        MavHeader {
            system_id: u32::from(self.settings.uav_sysid),
            component_id: COMPONENT_ID,
            sequence: 0,
        }
    }

    fn send(&self, msg: &MavMessage) {
        // a send that fails (no peer yet on udpin, a full buffer) is not
        // retried: the next tick sends again
        let _ = self.link.send(&self.header(), msg);
    }

    /// Enters `phase` (if it is a change) and announces it. A go-around
    /// is latched: only a stop leaves it, whatever thread asks.
    pub fn enter(&self, phase: Phase) {
        {
            let mut g = lock(&self.guidance);
            let latched = matches!(g.phase, Phase::GoAround(_)) && phase != Phase::Stopped;
            if g.phase == phase || latched {
                return;
            }
            g.phase = phase.clone();
        }
        self.announce(&phase);
    }

    fn announce(&self, phase: &Phase) {
        let (severity, text) = phase.status_text();
        self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: text.as_str().into(),
        }));
        self.log(Event::Status {
            t: self.now(),
            text,
        });
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        lock(&self.telemetry).counters
    }

    /// The phase now.
    pub fn phase(&self) -> Phase {
        lock(&self.guidance).phase.clone()
    }
}

/// The receiver: every frame parsed, counted and stored; never returns
/// before `stop` (a read error is counted and waited out).
pub fn receive(shared: &Shared) {
    while !shared.stop.load(Ordering::Relaxed) {
        match shared.link.recv() {
            Ok((header, msg)) => {
                let now = shared.now();
                let timeout = shared.settings.telemetry_timeout;
                let outcome = lock(&shared.telemetry).receive(&header, &msg, now, timeout);
                shared.log(Event::Received {
                    t: now,
                    header,
                    message: Box::new(msg),
                    outcome,
                });
            }
            Err(MessageReadError::Parse(_)) => lock(&shared.telemetry).counters.parse_errors += 1,
            Err(MessageReadError::Io(e)) => {
                use std::io::ErrorKind::{TimedOut, WouldBlock};
                if !matches!(e.kind(), WouldBlock | TimedOut) {
                    lock(&shared.telemetry).counters.link_errors += 1;
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
        }
    }
}

fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// The stream: a heartbeat every second, and while the phase streams,
/// both vehicles' setpoints every `1 / rate` s; the telemetry watchdog
/// aborts a landing whose telemetry went stale. Runs until `stop`.
pub fn stream(shared: &Shared, mission: &Mission) {
    let period = 1.0 / shared.settings.rate;
    let mut next = shared.now();
    let mut next_heartbeat = next;
    while !shared.stop.load(Ordering::Relaxed) {
        let now = shared.now();
        if now >= next_heartbeat {
            shared.send(&heartbeat());
            next_heartbeat += 1.0;
        }
        watchdog(shared, mission, now);
        tick(shared, now);
        next += period;
        let wait = next - shared.now();
        if wait > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wait));
        } else if wait < -period {
            // fell behind (the machine stalled): restart the grid, no burst
            next = shared.now();
        }
    }
}

/// Aborts a landing whose vehicles' telemetry is older than the timeout.
fn watchdog(shared: &Shared, mission: &Mission, now: f64) {
    let flying = lock(&shared.guidance).phase.flying_plan();
    if !flying {
        return;
    }
    let timeout = shared.settings.telemetry_timeout;
    let stale = {
        let t = lock(&shared.telemetry);
        if t.age(Vehicle::Uav, now) > timeout {
            Some("UAV")
        } else if t.age(Vehicle::Ugv, now) > timeout {
            Some("UGV")
        } else {
            None
        }
    };
    if let Some(v) = stale {
        go_around(shared, mission, now, GoAroundReason::Telemetry(v));
    }
}

/// Latches the go-around: the climb-out from the last known UAV state.
pub fn go_around(shared: &Shared, mission: &Mission, now: f64, reason: GoAroundReason) {
    let (uav, ugv_velocity) = {
        let t = lock(&shared.telemetry);
        (
            t.uav_state(),
            t.ugv.position.map_or([0.0; 3], |p| p.value.velocity),
        )
    };
    let g = &mission.onboard.go_around;
    let climb = uav.map(|a| ClimbOut {
        since: now,
        start: a.position,
        course: a.course,
        speed: a.speed.max(g.airspeed),
        climb_angle: g.climb_angle,
        safe_height: g.safe_height,
        ugv_velocity,
    });
    {
        let mut gd = lock(&shared.guidance);
        if matches!(gd.phase, Phase::GoAround(_)) {
            return;
        }
        gd.climb = climb;
    }
    shared.enter(Phase::GoAround(reason));
}

/// One tick of the stream: the setpoints of the phase, sent and logged.
fn tick(shared: &Shared, now: f64) {
    let g = lock(&shared.guidance).clone();
    if !g.phase.streams() {
        return;
    }
    let (setpoints, estimate) = match (&g.phase, g.climb, &g.plan) {
        (Phase::GoAround(_), Some(c), _) => (Some(c.setpoints(now)), None),
        (Phase::GoAround(_), None, _) => (None, None),
        (_, _, Some(plan)) => {
            let t = now - g.engaged_at;
            let est = estimate(shared, plan, g.arc_hint);
            let planned = rdv_core::onboard::tracking::plan_at(&plan.problem, &plan.knots, t)
                .map(|(x, _, _)| <[f64; 9]>::from(x));
            (plan.setpoints(t, est.as_ref()), est.zip(planned))
        }
        _ => (None, None),
    };
    let Some(sp) = setpoints else { return };
    let ms = (now * 1000.0) as u32;
    shared.send(&message(&sp.uav, shared.settings.uav_sysid, ms));
    shared.send(&message(&sp.ugv, shared.settings.ugv_sysid, ms));
    shared.log(Event::Sent {
        t: now,
        setpoints: sp,
        estimate,
        phase: g.phase,
    });
}

/// The estimate from the telemetry now, in `plan`'s frame.
fn estimate(shared: &Shared, plan: &PlanCopy, arc_hint: f64) -> Option<Estimate> {
    let t = lock(&shared.telemetry);
    let m = &plan.problem.model;
    t.estimate(m, &plan.placement, arc_hint, &m.wind)
}

/// The planner, on the caller's thread until `stop`: waits for
/// engagement, solves the first plan, then replans, monitors and detects
/// the touchdown at the loop's control rate.
pub fn plan(shared: &Shared, mission: &Mission) -> Result<(), Error> {
    let dt = 1.0 / mission.onboard.control_rate.clamp(1.0, 100.0);
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        let Some(first) = wait_for_engagement(shared, mission, dt) else {
            return Ok(());
        };
        if fly(shared, mission, first, dt)? {
            return Ok(());
        }
    }
}

/// The problem and placement of an engagement, and when it was made.
type Engagement = (rdv_core::problem::Problem, super::frame::Placement, f64);

/// Waits (announcing what for) until the mission engages; `None` if stopped.
fn wait_for_engagement(shared: &Shared, mission: &Mission, dt: f64) -> Option<Engagement> {
    let s = &shared.settings;
    // (an Option: `Instant::now() - 10 s` would panic within 10 s of boot)
    let mut last_text: Option<Instant> = None;
    while !shared.stop.load(Ordering::Relaxed) {
        let now = shared.now();
        let result = {
            let t = lock(&shared.telemetry);
            let fresh = (
                t.fresh_for(Vehicle::Uav, now, s.telemetry_timeout, s.engage_after),
                t.fresh_for(Vehicle::Ugv, now, s.telemetry_timeout, s.engage_after),
            );
            mission.engage(&t, fresh)
        };
        match result {
            Ok((p, pl)) => return Some((p, pl, now)),
            Err(why) => {
                let phase = Phase::Waiting(why.text());
                // the same wait is said again every 5 s
                let due = last_text.is_none_or(|t| t.elapsed() > Duration::from_secs(5));
                if shared.phase() != phase || due {
                    lock(&shared.guidance).phase = phase.clone();
                    shared.announce(&phase);
                    last_text = Some(Instant::now());
                }
            }
        }
        std::thread::sleep(Duration::from_secs_f64(dt));
    }
    None
}

/// Flies one engagement: the first plan, then the loop. `Ok(true)` when
/// the companion should stop (signal), `Ok(false)` to wait again (the
/// first plan failed).
fn fly(shared: &Shared, mission: &Mission, first: Engagement, dt: f64) -> Result<bool, Error> {
    let (problem, placement, engaged_at) = first;
    shared.enter(Phase::Planning);
    let mut silent = |_: &IterationRecord| {};
    let mut env = Env::new(1, &mut silent)?;
    let n = problem.knots();
    let (mut a, mut b) = (vec![Knot::default(); n], vec![Knot::default(); n]);
    let mut iterations = vec![IterationRecord::default(); 64];
    let memory = LoopMemory {
        plan: &mut a,
        spare: &mut b,
        log: &mut iterations,
    };
    let started = shared.now();
    let mut onboard =
        match OnboardLoop::new(problem, mission.solver, mission.onboard, memory, &mut env) {
            Ok((l, _)) => l,
            Err(e) => {
                let why = match e {
                    rdv_core::onboard::LoopError::FirstPlan(o) => {
                        format!("no plan ({})", o.status.name())
                    }
                    other => format!("no plan ({other:?})"),
                };
                shared.enter(Phase::Waiting(why));
                std::thread::sleep(Duration::from_secs(2));
                return Ok(false);
            }
        };
    // the plan's clock starts at the engagement's telemetry; the solve's
    // time has passed on it
    publish(shared, &onboard, placement, Some(engaged_at), started);
    shared.enter(Phase::Tracking);
    let period_steps = mission.onboard.replan_steps(problem.dt);
    let mut next_replan = period_steps;
    while !shared.stop.load(Ordering::Relaxed) {
        let now = shared.now();
        let t = now - engaged_at;
        let phase = shared.phase();
        if !phase.flying_plan() {
            if let Phase::GoAround(_) = phase {
                onboard.abort(t);
            }
            std::thread::sleep(Duration::from_secs_f64(dt));
            continue;
        }
        let est = {
            let g = lock(&shared.guidance);
            g.plan
                .as_ref()
                .and_then(|p| estimate(shared, p, g.arc_hint))
        };
        if let Some(e) = est {
            lock(&shared.guidance).arc_hint = e.arc;
            let x = State::from(e.x);
            let knot_time = problem.dt * next_replan as f64;
            if t >= knot_time {
                if onboard.replan_due(knot_time, &x) {
                    let report = onboard.replan(knot_time, &x, &e.wind, &mut env);
                    shared.log(Event::Replan {
                        t: shared.now(),
                        report,
                    });
                    if report.used {
                        publish(shared, &onboard, placement, None, now);
                    }
                }
                // the next slot after now, none skipped twice
                let behind = ((t - knot_time) / (problem.dt * period_steps as f64)).floor();
                next_replan += period_steps * (1 + behind.max(0.0) as usize);
            }
            monitor(shared, mission, &mut onboard, t, &x);
        }
        std::thread::sleep(Duration::from_secs_f64(dt));
    }
    Ok(true)
}

/// The safety monitor and the phase: landing below the decision height,
/// touchdown at the rendezvous height after `t_m`, go-around on the loop's abort.
fn monitor(shared: &Shared, mission: &Mission, onboard: &mut OnboardLoop<'_>, t: f64, x: &State) {
    let now = shared.now();
    if let Mode::GoAround { reason, .. } = onboard.monitor(t, x) {
        let r = match reason {
            AbortReason::PredictedMiss(m) => GoAroundReason::PredictedMiss(m.name()),
            AbortReason::ReplanFailures(n) => GoAroundReason::ReplanFailures(n),
            AbortReason::Commanded => GoAroundReason::Telemetry("lost"),
        };
        go_around(shared, mission, now, r);
        return;
    }
    let ez = x[state::EZ];
    let t_m = onboard.problem().descent.spec.t_m;
    if ez >= rdv_core::solution::RENDEZVOUS_HEIGHT && t >= t_m {
        shared.enter(Phase::Touchdown);
    } else if -ez < mission.onboard.decision_height {
        shared.enter(Phase::Landing);
    }
}

/// Copies the plan in force for the stream, and logs its path.
fn publish(
    shared: &Shared,
    onboard: &OnboardLoop<'_>,
    placement: super::frame::Placement,
    engaged_at: Option<f64>,
    now: f64,
) {
    let problem = *onboard.problem();
    let copy = PlanCopy {
        problem,
        knots: onboard.plan().to_vec(),
        placement,
    };
    let path = copy
        .knots
        .iter()
        .map(|k| placement.point_to_local(&problem.model.to_inertial(&k.plan.x.into()).0.position))
        .collect();
    {
        let mut g = lock(&shared.guidance);
        g.plan = Some(Arc::new(copy));
        if let Some(e) = engaged_at {
            g.engaged_at = e;
        }
    }
    shared.log(Event::Plan { t: now, path });
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// A go-around latches: the planner's `landing` after the stream's
    /// go-around (a race between the threads) does not undo it; a stop does.
    #[test]
    fn a_go_around_is_latched_against_every_thread() {
        let link = mavlink::connect::<MavMessage>("udpout:127.0.0.1:9").unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let shared = Shared::new(
            link,
            LinkSettings::default(),
            tx,
            Arc::new(AtomicBool::new(false)),
        );
        shared.enter(Phase::Tracking);
        shared.enter(Phase::GoAround(GoAroundReason::Telemetry("UAV")));
        shared.enter(Phase::Landing);
        shared.enter(Phase::Touchdown);
        assert_eq!(
            shared.phase(),
            Phase::GoAround(GoAroundReason::Telemetry("UAV"))
        );
        shared.enter(Phase::Stopped);
        assert_eq!(shared.phase(), Phase::Stopped);
        shared.close_log();
        let texts: Vec<String> = rx
            .iter()
            .filter_map(|e| match e {
                Event::Status { text, .. } => Some(text),
                _ => None,
            })
            .collect();
        assert_eq!(
            texts,
            [
                "rdv: tracking",
                "rdv: go-around: telemetry UAV",
                "rdv: stopped"
            ]
        );
    }
}
