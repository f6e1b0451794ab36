//! One simulated flight (model.md §10): the truth integrated at the
//! simulation step in the true wind, seen through the sensors by the
//! onboard loop of rdv-core at its control rate, replanning at its period,
//! until touchdown, a go-around's climb-out, or the horizon's end.

use super::sensors::{Estimate, Estimator, SensorDraws, SensorNoise};
use super::truth::{Truth, UgvResponse};
use super::wind::{TrueWind, WindParts, WindSettings};
use crate::error::Error;
use crate::solve::Env;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rdv_core::constraints::{physical_violation, NC};
use rdv_core::model::{state, Model, NU, NX};
use rdv_core::onboard::{LoopError, LoopMemory, LoopSettings, Mode, OnboardLoop, Touchdown};
use rdv_core::problem::Problem;
use rdv_core::pronto::{IterationRecord, Knot, Outcome, Settings};
use rdv_core::rk4::State;

/// Everything a flight is made of beyond its scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightSettings {
    /// The seed of every random draw.
    pub seed: u64,
    /// The truth's integration step \[s\].
    pub step: f64,
    /// The true wind.
    pub wind: WindSettings,
    /// The sensors.
    pub sensors: SensorNoise,
    /// The true UGV's response to its commands.
    pub ugv: UgvResponse,
    /// The onboard loop.
    pub onboard: LoopSettings,
    /// Threads of the solver's per-knot work (the result does not depend on it).
    pub threads: usize,
}

/// One control step, as flown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// The true error state (model.md §4).
    pub x: [f64; NX],
    /// The estimated error state.
    pub x_estimate: [f64; NX],
    /// The plan in force at `t` (its state, linear between knots).
    pub x_plan: [f64; NX],
    /// The commanded inputs (held to the next control step).
    pub u: [f64; NU],
    /// The true UAV (inertial).
    pub uav: rdv_core::model::UavState,
    /// The true UGV's position (north, east) \[m\] and heading \[rad\].
    pub ugv: ([f64; 2], f64),
    /// The true airspeed \[m/s\].
    pub airspeed: f64,
    /// The UAV's heading \[rad\].
    pub heading: f64,
    /// The true wind's parts.
    pub wind: WindParts,
    /// The wind estimate \[m/s, NED\].
    pub wind_estimate: [f64; 3],
    /// Whether the loop was tracking (else: in a go-around).
    pub tracking: bool,
}

/// A replan and its plan.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplanEntry {
    /// What the onboard loop reported.
    pub report: rdv_core::onboard::ReplanReport,
    /// The UAV's path in the new plan (if it took over) \[m, NED\].
    pub plan: Vec<[f64; 3]>,
    /// The plan's predicted touchdown errors (e_x, e_y, e_chi, e_v, sink rate), if it lands.
    pub predicted: Option<[f64; 5]>,
}

/// Why a flight did not land.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissReason {
    /// It touched down outside a tolerance (the miss named).
    Outside(rdv_core::onboard::Miss),
    /// It touched the ground before the manoeuvre began.
    EarlyGroundContact,
    /// It touched the ground during its go-around.
    GroundContactInGoAround,
    /// It did not touch down within the plan's horizon.
    NoTouchdown,
}

/// How a flight ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightOutcome {
    /// Touched down within every tolerance.
    Landed,
    /// Touched down outside one, or not at all: unsafe.
    Missed(MissReason),
    /// Aborted into a go-around before touchdown and climbed out: safe.
    Aborted(rdv_core::onboard::AbortReason),
}

impl FlightOutcome {
    /// `landed`, `missed` or `aborted`.
    pub fn name(&self) -> &'static str {
        match self {
            FlightOutcome::Landed => "landed",
            FlightOutcome::Missed(_) => "missed",
            FlightOutcome::Aborted(_) => "aborted",
        }
    }

    /// Why, in a few words (empty when landed).
    pub fn reason(&self) -> String {
        match self {
            FlightOutcome::Landed => String::new(),
            FlightOutcome::Missed(MissReason::Outside(m)) => format!(
                "touched down outside the {} tolerance",
                m.name().replace('_', " ")
            ),
            FlightOutcome::Missed(MissReason::EarlyGroundContact) => {
                "touched the ground before the manoeuvre".into()
            }
            FlightOutcome::Missed(MissReason::GroundContactInGoAround) => {
                "touched the ground during the go-around".into()
            }
            FlightOutcome::Missed(MissReason::NoTouchdown) => {
                "no touchdown within the horizon".into()
            }
            FlightOutcome::Aborted(r) => match r {
                rdv_core::onboard::AbortReason::PredictedMiss(
                    rdv_core::onboard::Miss::NoTouchdown,
                ) => "the plan predicted no touchdown below the decision height".into(),
                rdv_core::onboard::AbortReason::PredictedMiss(m) => {
                    format!(
                        "the plan predicted a {} miss below the decision height",
                        m.name().replace('_', " ")
                    )
                }
                rdv_core::onboard::AbortReason::ReplanFailures(n) => {
                    format!("{n} replans in a row failed")
                }
                rdv_core::onboard::AbortReason::Commanded => "commanded".into(),
            },
        }
    }
}

/// The state at touchdown (the first instant after `t_m` with `e_z >= -0.1 m`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownState {
    /// Time after `t_m` \[s\].
    pub time: f64,
    /// `e_x` \[m\].
    pub e_x: f64,
    /// `e_y` \[m\].
    pub e_y: f64,
    /// `e_chi` \[rad\].
    pub e_chi: f64,
    /// `e_v` \[m/s\].
    pub e_v: f64,
    /// Sink rate \[m/s\].
    pub sink_rate: f64,
    /// The UAV's speed relative to the UGV \[m/s\].
    pub relative_speed: f64,
}

/// A flown flight.
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    /// The problem of the first plan.
    pub problem: Problem,
    /// The first plan's solve.
    pub first_plan: Outcome,
    /// The first plan's UAV path \[m, NED\].
    pub first_path: Vec<[f64; 3]>,
    /// The first plan's rendezvous time after `t_m` \[s\], if it lands.
    pub first_rendezvous_time: Option<f64>,
    /// One sample per control step.
    pub samples: Vec<Sample>,
    /// Every replan.
    pub replans: Vec<ReplanEntry>,
    /// How it ended.
    pub outcome: FlightOutcome,
    /// The touchdown, if it touched down after `t_m`.
    pub touchdown: Option<TouchdownState>,
    /// The worst true violation of each constraint in flight (physical
    /// units, 0: never violated) and its time \[s\].
    pub worst_violation: [(f64, f64); NC],
    /// The replans' counts.
    pub stats: rdv_core::onboard::ReplanStats,
}

/// Independent random streams of one seed: turbulence, sensors, UGV.
struct Streams {
    turbulence: ChaCha8Rng,
    sensors: ChaCha8Rng,
    ugv: ChaCha8Rng,
}

impl Streams {
    fn new(seed: u64) -> Self {
        let stream = |k: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(k);
            r
        };
        Self {
            turbulence: stream(1),
            sensors: stream(2),
            ugv: stream(3),
        }
    }
}

/// `N` standard normal draws from `rng`.
pub(crate) fn normals<const N: usize>(rng: &mut ChaCha8Rng) -> [f64; N] {
    std::array::from_fn(|_| StandardNormal.sample(rng))
}

/// The UAV's path of a plan (NED).
fn path_of(problem: &Problem, knots: &[Knot]) -> Vec<[f64; 3]> {
    knots
        .iter()
        .map(|k| problem.model.to_inertial(&k.plan.x.into()).0.position)
        .collect()
}

/// Flies `problem` (the scenario at its `k_aggr`) with `solver`'s settings
/// and the flight's `settings`.
pub fn fly(
    problem: &Problem,
    solver: &Settings,
    settings: &FlightSettings,
) -> Result<Flight, Error> {
    let mut silent = |_: &IterationRecord| {};
    let mut env = Env::new(settings.threads, &mut silent)?;
    let n = problem.knots();
    let (mut plan, mut spare) = (vec![Knot::default(); n], vec![Knot::default(); n]);
    let mut log = vec![IterationRecord::default(); 64];
    let memory = LoopMemory {
        plan: &mut plan,
        spare: &mut spare,
        log: &mut log,
    };
    let (onboard, first_plan) =
        OnboardLoop::new(*problem, *solver, settings.onboard, memory, &mut env).map_err(
            |e| match e {
                LoopError::Settings(e) => Error::from_core(e),
                LoopError::Memory => Error::Internal("onboard loop memory".into()),
                LoopError::FirstPlan(o) => Error::NoFirstPlan {
                    status: o.status.name().to_string(),
                    iterations: o.iterations,
                },
            },
        )?;
    let first_path = path_of(problem, onboard.plan());
    let first_rendezvous_time = onboard.prediction().rendezvous.map(|r| r.time);
    let mut run = Run::new(problem, settings, onboard);
    run.fly(&mut env);
    Ok(Flight {
        problem: *problem,
        first_plan,
        first_path,
        first_rendezvous_time,
        stats: run.onboard.stats(),
        samples: run.samples,
        replans: run.replans,
        outcome: run
            .outcome
            .unwrap_or(FlightOutcome::Missed(MissReason::NoTouchdown)),
        touchdown: run.touchdown,
        worst_violation: run.worst,
    })
}

/// A flight in progress.
struct Run<'a, 'm> {
    problem: &'a Problem,
    s: &'a FlightSettings,
    onboard: OnboardLoop<'m>,
    truth: Truth,
    wind: TrueWind,
    estimator: Estimator,
    rng: Streams,
    samples: Vec<Sample>,
    replans: Vec<ReplanEntry>,
    outcome: Option<FlightOutcome>,
    touchdown: Option<TouchdownState>,
    worst: [(f64, f64); NC],
}

impl<'a, 'm> Run<'a, 'm> {
    fn new(problem: &'a Problem, s: &'a FlightSettings, onboard: OnboardLoop<'m>) -> Self {
        let mut rng = Streams::new(s.seed);
        let m = &problem.model;
        let uav = problem.uav0;
        let airspeed = m.air_data_at(&problem.x0.into(), &m.wind).airspeed;
        let wind = TrueWind::new(
            s.wind.clone(),
            &normals(&mut rng.turbulence),
            -uav.position[2],
            airspeed,
        );
        let d: [f64; 1] = normals(&mut rng.ugv);
        Self {
            problem,
            s,
            onboard,
            truth: Truth {
                uav,
                ugv_arc: 0.0,
                ugv_speed: problem.ugv_speed0,
                ugv_accel: 0.0,
                ugv_disturbance: s.ugv.noise * d[0],
            },
            wind,
            estimator: Estimator::new(s.sensors, &s.wind.mean),
            rng,
            samples: Vec::new(),
            replans: Vec::new(),
            outcome: None,
            touchdown: None,
            worst: [(0.0, 0.0); NC],
        }
    }

    /// The truth's steps per control step.
    fn control_every(&self) -> usize {
        let k = (1.0 / (self.s.onboard.control_rate * self.s.step)).round();
        if k >= 1.0 {
            k as usize
        } else {
            1
        }
    }

    fn fly(&mut self, env: &mut Env<'_>) {
        let every = self.control_every();
        let control_dt = every as f64 * self.s.step;
        let end = self.problem.time(self.problem.steps) + 10.0;
        let mut u = rdv_core::rk4::Input::zeros();
        let mut tracking_since_abort = None;
        for i in 0.. {
            let t = i as f64 * self.s.step;
            let m = self.problem.model;
            let x_true = State::from(self.truth.error_state(&m));
            let airspeed = m
                .air_data_at(&x_true.into(), &self.truth_wind_guess())
                .airspeed;
            let heading = self.truth.uav.course;
            let height = -self.truth.uav.position[2];
            let draws = normals(&mut self.rng.turbulence);
            let parts = self
                .wind
                .step(t, self.s.step, height, airspeed, heading, &draws);
            let wind = parts.total();
            if i % every == 0 {
                let sd: SensorDraws = normals(&mut self.rng.sensors);
                let est = self
                    .estimator
                    .estimate(&m, &self.truth, &wind, control_dt, &sd);
                u = self.control(t, &est, env);
                self.sample(t, &x_true, &est, &u, &parts);
                self.track_violations(t, &x_true, &u, &wind);
            }
            if let (Mode::GoAround { .. }, None) = (self.onboard.mode(), tracking_since_abort) {
                tracking_since_abort = Some(t);
            }
            let before = x_true;
            let fault = self.fault(t);
            let d: [f64; 1] = normals(&mut self.rng.ugv);
            self.truth
                .step(&m, &wind, &u, self.s.step, &self.s.ugv, (fault, d[0]));
            let after = State::from(self.truth.error_state(&m));
            if self.ended(t, &before, &after, tracking_since_abort) || t > end {
                break;
            }
        }
        if self.outcome.is_none() {
            self.outcome = Some(match self.onboard.mode() {
                Mode::GoAround { reason, .. } => FlightOutcome::Aborted(reason),
                Mode::Tracking => FlightOutcome::Missed(MissReason::NoTouchdown),
            });
        }
    }

    /// The mean wind the truth flies in, for the turbulence's airspeed.
    fn truth_wind_guess(&self) -> rdv_core::wind::Wind {
        let m = self.wind.mean_at(-self.truth.uav.position[2]);
        rdv_core::wind::Wind {
            north: m[0],
            east: m[1],
            down: m[2],
        }
    }

    /// The UGV's fault acceleration at `t` \[s\].
    fn fault(&self, t: f64) -> f64 {
        self.s
            .ugv
            .faults
            .iter()
            .filter(|f| t >= f.start && t < f.start + f.duration)
            .map(|f| f.accel)
            .sum()
    }

    /// One control step: replan if due, monitor, command.
    fn control(&mut self, t: f64, est: &Estimate, env: &mut Env<'_>) -> rdv_core::rk4::Input {
        let x = State::from(est.x);
        if self.onboard.replan_due(t, &x) {
            let report = self.onboard.replan(t, &x, &est.wind, env);
            let (plan, predicted) = if report.used {
                let pr = self.onboard.prediction();
                let predicted = pr
                    .rendezvous
                    .map(|r| [r.e_x, r.e_y, r.e_chi, r.e_v, pr.sink_rate]);
                (
                    path_of(self.onboard.problem(), self.onboard.plan()),
                    predicted,
                )
            } else {
                (Vec::new(), None)
            };
            self.replans.push(ReplanEntry {
                report,
                plan,
                predicted,
            });
        }
        self.onboard.monitor(t, &x);
        self.onboard.command(t, &x, &est.wind).u
    }

    fn sample(
        &mut self,
        t: f64,
        x: &State,
        est: &Estimate,
        u: &rdv_core::rk4::Input,
        parts: &WindParts,
    ) {
        let m = &self.problem.model;
        let plan =
            rdv_core::onboard::tracking::plan_at(self.onboard.problem(), self.onboard.plan(), t)
                .map_or([f64::NAN; NX], |(xp, _, _)| xp.into());
        let ugv = self.truth.ugv(m);
        let xa: [f64; NX] = (*x).into();
        let air = m.air_data_at(&xa, &parts.total());
        self.samples.push(Sample {
            t,
            x: xa,
            x_estimate: est.x,
            x_plan: plan,
            u: (*u).into(),
            uav: self.truth.uav,
            ugv: (ugv.position, m.path.heading_at(ugv.arc_length)),
            airspeed: air.airspeed,
            heading: air.heading,
            wind: *parts,
            wind_estimate: [est.wind.north, est.wind.east, est.wind.down],
            tracking: self.onboard.mode() == Mode::Tracking,
        });
    }

    fn track_violations(
        &mut self,
        t: f64,
        x: &State,
        u: &rdv_core::rk4::Input,
        wind: &rdv_core::wind::Wind,
    ) {
        let m = Model {
            wind: *wind,
            ..self.problem.model
        };
        let v = physical_violation(&m, &self.problem.limits, &(*x).into(), &(*u).into());
        for (w, vj) in self.worst.iter_mut().zip(v) {
            if vj > w.0 {
                *w = (vj, t);
            }
        }
    }

    /// Whether the flight ended over the step from `t` with the states
    /// before and after it; sets the outcome.
    fn ended(&mut self, t: f64, before: &State, after: &State, abort_since: Option<f64>) -> bool {
        let threshold = rdv_core::solution::RENDEZVOUS_HEIGHT;
        let (z0, z1) = (before[state::EZ], after[state::EZ]);
        if z1 >= threshold && z0 < threshold {
            let w = (threshold - z0) / (z1 - z0);
            let lerp = |i: usize| before[i] + w * (after[i] - before[i]);
            let tt = t + w * self.s.step;
            let t_m = self.problem.descent.spec.t_m;
            if abort_since.is_some() {
                self.outcome = Some(FlightOutcome::Missed(MissReason::GroundContactInGoAround));
            } else if tt < t_m {
                self.outcome = Some(FlightOutcome::Missed(MissReason::EarlyGroundContact));
            } else {
                self.touchdown_at(tt - t_m, &State::from_fn(|i, _| lerp(i)));
            }
            return true;
        }
        if let Some(since) = abort_since {
            let climbed = -after[state::EZ] >= self.s.onboard.go_around.safe_height;
            if climbed || t - since > 60.0 {
                if let Mode::GoAround { reason, .. } = self.onboard.mode() {
                    self.outcome = Some(FlightOutcome::Aborted(reason));
                }
                return true;
            }
        }
        false
    }

    fn touchdown_at(&mut self, time: f64, x: &State) {
        let a = &self.truth.uav;
        let (cg, sg) = (libm::cos(a.flight_path), libm::sin(a.flight_path));
        let chi_g = self.problem.model.path.heading_at(self.truth.ugv_arc);
        let va = [
            a.speed * libm::cos(a.course) * cg,
            a.speed * libm::sin(a.course) * cg,
            -a.speed * sg,
        ];
        let vg = [
            self.truth.ugv_speed * libm::cos(chi_g),
            self.truth.ugv_speed * libm::sin(chi_g),
            0.0,
        ];
        let rel = libm::sqrt(
            (0..3)
                .map(|i| (va[i] - vg[i]) * (va[i] - vg[i]))
                .sum::<f64>(),
        );
        let td = TouchdownState {
            time,
            e_x: x[state::EX],
            e_y: x[state::EY],
            e_chi: x[state::ECHI],
            e_v: x[state::EV],
            sink_rate: rdv_core::onboard::monitor::sink_rate(x),
            relative_speed: rel,
        };
        let tol: &Touchdown = &self.s.onboard.touchdown;
        let r = rdv_core::solution::Rendezvous {
            time,
            e_x: td.e_x,
            e_y: td.e_y,
            e_chi: td.e_chi,
            e_v: td.e_v,
        };
        self.outcome = Some(
            match rdv_core::onboard::monitor::check(Some(&r), td.sink_rate, tol) {
                None => FlightOutcome::Landed,
                Some(miss) => FlightOutcome::Missed(MissReason::Outside(miss)),
            },
        );
        self.touchdown = Some(td);
    }
}
