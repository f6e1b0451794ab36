//! The onboard loop ([`OnboardLoop`], solver.md §8): the plan in force is
//! tracked at the control rate; every replan period a new plan is solved
//! from the estimated state into a second buffer and, if usable, takes
//! over; the safety monitor aborts the landing into a go-around when the
//! plan predicts a miss below the decision height or replanning keeps
//! failing. All memory is the caller's; nothing allocates.

use super::go_around::climb_out;
use super::monitor::{check, predict, Miss, Prediction};
use super::settings::{LoopSettings, Replanning};
use super::tracking::track;
use crate::model::state;
use crate::problem::Problem;
use crate::pronto::{
    solve, solve_real_time, Environment, IterationRecord, Knot, Outcome, Settings, Status,
    Workspace,
};
use crate::rk4::{Input, State};
use crate::wind::Wind;

/// Why a landing was aborted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AbortReason {
    /// Below the decision height the plan predicted this miss.
    PredictedMiss(Miss),
    /// This many replans in a row failed.
    ReplanFailures(usize),
    /// The caller aborted (for example: telemetry lost).
    Commanded,
}

impl AbortReason {
    /// Short lowercase name (`predicted_miss`, `replan_failures`, `commanded`).
    pub fn name(&self) -> &'static str {
        match self {
            AbortReason::PredictedMiss(_) => "predicted_miss",
            AbortReason::ReplanFailures(_) => "replan_failures",
            AbortReason::Commanded => "commanded",
        }
    }
}

/// What the loop is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Tracking the plan in force.
    Tracking,
    /// Climbing out of an aborted landing (latched).
    GoAround {
        /// Why.
        reason: AbortReason,
        /// When it began \[s\].
        since: f64,
    },
}

/// One replan and what became of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplanReport {
    /// When \[s\] (a knot time of the plan it replaced).
    pub time: f64,
    /// The solver's outcome.
    pub outcome: Outcome,
    /// Wall-clock time the replan took \[s\] (0 without a clock).
    pub solve_time: f64,
    /// Whether its plan took over.
    pub used: bool,
    /// Whether it ran out of its deadline.
    pub deadline_missed: bool,
}

/// Counts over the loop's replans.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReplanStats {
    /// Replans made.
    pub replans: usize,
    /// Of which their plan took over.
    pub used: usize,
    /// Replans that missed their deadline (the previous plan stayed).
    pub deadline_misses: usize,
    /// Replans without a usable plan (the previous plan stayed).
    pub failures: usize,
    /// Failures (misses included) in a row, now.
    pub consecutive_failures: usize,
}

/// Why the loop could not start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopError {
    /// A setting out of range (named).
    Settings(crate::validate::InputError),
    /// The two plan buffers are smaller than the problem.
    Memory,
    /// The first plan's solve ended with this outcome (its status, and
    /// the iterations it took to fail), which the loop does not fly.
    FirstPlan(Outcome),
}

/// The caller's memory for the loop: two plan buffers of at least
/// `problem.knots()` knots each, and a log.
pub struct LoopMemory<'m> {
    /// The plan in force (at first: the first plan).
    pub plan: &'m mut [Knot],
    /// Where a replan solves.
    pub spare: &'m mut [Knot],
    /// The solver's iteration log (may be empty).
    pub log: &'m mut [IterationRecord],
}

/// The command of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Inputs for both vehicles (model.md §4).
    pub u: Input,
    /// The loop's mode.
    pub mode: Mode,
}

/// The onboard loop.
pub struct OnboardLoop<'m> {
    settings: LoopSettings,
    solver: Settings,
    problem: Problem,
    memory: LoopMemory<'m>,
    mode: Mode,
    stats: ReplanStats,
    prediction: Prediction,
}

impl<'m> OnboardLoop<'m> {
    /// A loop flying `problem` (from its initial state), whose first plan
    /// is solved now, cold, with `solver`'s settings; replans warm-start
    /// from it.
    pub fn new(
        problem: Problem,
        solver: Settings,
        settings: LoopSettings,
        memory: LoopMemory<'m>,
        env: &mut dyn Environment,
    ) -> Result<(Self, Outcome), LoopError> {
        settings.validate(problem.dt).map_err(LoopError::Settings)?;
        let n = problem.knots();
        if memory.plan.len() < n || memory.spare.len() < n {
            return Err(LoopError::Memory);
        }
        let mut this = Self {
            settings,
            solver: Settings {
                warm_start: false,
                ..solver
            },
            problem,
            memory,
            mode: Mode::Tracking,
            stats: ReplanStats::default(),
            prediction: Prediction {
                rendezvous: None,
                sink_rate: f64::NAN,
            },
        };
        let mem = &mut this.memory;
        let mut ws = Workspace::new(mem.plan, mem.log);
        let outcome = solve(&this.problem, &this.solver, &mut ws, env);
        if !this.flyable(&outcome) {
            return Err(LoopError::FirstPlan(outcome));
        }
        this.prediction = predict(&this.problem, this.plan());
        Ok((this, outcome))
    }

    /// The plan in force: its problem (the clock starts at
    /// `problem.start_time`) and its knots.
    pub fn plan(&self) -> &[Knot] {
        self.memory.plan.get(..self.problem.knots()).unwrap_or(&[])
    }

    /// The problem of the plan in force.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The loop's mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The replans' counts.
    pub fn stats(&self) -> ReplanStats {
        self.stats
    }

    /// The touchdown the plan in force predicts.
    pub fn prediction(&self) -> Prediction {
        self.prediction
    }

    /// The command at time `t` \[s\] for the estimated error state `x` and
    /// wind `wind`: tracking the plan, or the go-around's climb-out.
    pub fn command(&self, t: f64, x: &State, wind: &Wind) -> Command {
        let u = match self.mode {
            Mode::Tracking => track(&self.problem, self.plan(), t, x),
            Mode::GoAround { .. } => {
                let p = &self.problem;
                climb_out(&p.model, &p.limits, &self.settings.go_around, x, wind)
            }
        };
        Command { u, mode: self.mode }
    }

    /// Whether a replan is due at time `t` \[s\] for the estimated error
    /// state `x`: tracking, replanning on, the UAV not below the commit
    /// height, `t` at a whole replan period into the plan in force, and the
    /// plan not at its end.
    pub fn replan_due(&self, t: f64, x: &State) -> bool {
        if self.settings.replanning == Replanning::Off || self.mode != Mode::Tracking {
            return false;
        }
        // a committed landing flies the plan in force to touchdown: a replan
        // there starts from the measured sink and keeps it (solver.md §8)
        if height(x) < self.settings.commit_height {
            return false;
        }
        let p = &self.problem;
        let period = self.settings.replan_steps(p.dt);
        let s = (t - p.start_time) / p.dt;
        let k = libm::round(s);
        libm::fabs(s - k) < 1e-6
            && k >= period as f64
            && (k as usize) < p.steps
            && (k as usize) % period == 0
    }

    /// Replans at time `t` \[s\] (see [`Self::replan_due`]) from the
    /// estimated error state `x` and wind `wind`, the deadline through
    /// `env`'s clock; the new plan takes over if usable.
    pub fn replan(
        &mut self,
        t: f64,
        x: &State,
        wind: &Wind,
        env: &mut dyn Environment,
    ) -> ReplanReport {
        let start = env.now();
        let p = self.problem;
        let k = libm::round((t - p.start_time) / p.dt).max(0.0) as usize;
        let report = match p.advance(k, x) {
            Ok(mut next) => {
                next.model.wind = *wind;
                let outcome = self.solve_into_spare(&p, &next, k, env);
                let used = self.usable(&outcome);
                if used {
                    core::mem::swap(&mut self.memory.plan, &mut self.memory.spare);
                    self.problem = next;
                    self.prediction = predict(&self.problem, self.plan());
                }
                ReplanReport {
                    time: t,
                    outcome,
                    solve_time: 0.0,
                    used,
                    deadline_missed: outcome.status == Status::TimeLimit,
                }
            }
            Err(_) => ReplanReport {
                time: t,
                outcome: Outcome::nothing(Status::InvalidSetup(
                    "replan state or time out of range",
                )),
                solve_time: 0.0,
                used: false,
                deadline_missed: false,
            },
        };
        let solve_time = match (start, env.now()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        self.count(&report);
        ReplanReport {
            solve_time,
            ..report
        }
    }

    /// The replan's solve: the plan in force copied into the spare buffer,
    /// shifted `k` knots, retrimmed if the wind changed, then solved.
    fn solve_into_spare(
        &mut self,
        planned: &Problem,
        next: &Problem,
        k: usize,
        env: &mut dyn Environment,
    ) -> Outcome {
        let n = planned.knots();
        let mem = &mut self.memory;
        if let (Some(dst), Some(src)) = (mem.spare.get_mut(..n), mem.plan.get(..n)) {
            dst.copy_from_slice(src);
        }
        let mut ws = Workspace::new(mem.spare.get_mut(..n).unwrap_or(&mut []), mem.log);
        ws.shift(k);
        if next.model.wind != planned.model.wind {
            ws.retrim(&planned.model, &next.model.wind);
        }
        let settings = Settings {
            max_time: self.settings.deadline,
            ..self.solver
        };
        match self.settings.replanning {
            Replanning::RealTime { iterations } => {
                solve_real_time(next, &settings, iterations, &mut ws, env)
            }
            Replanning::Full | Replanning::Off => {
                let warm = Settings {
                    warm_start: true,
                    ..settings
                };
                solve(next, &warm, &mut ws, env)
            }
        }
    }

    fn count(&mut self, r: &ReplanReport) {
        let s = &mut self.stats;
        s.replans += 1;
        if r.used {
            s.used += 1;
            s.consecutive_failures = 0;
        } else {
            s.consecutive_failures += 1;
            if r.deadline_missed {
                s.deadline_misses += 1;
            } else {
                s.failures += 1;
            }
        }
    }

    /// The safety monitor at time `t` \[s\] for the estimated error state
    /// `x`: aborts the landing (a latched go-around) if replanning failed
    /// too often, or if between the decision height and the commit height
    /// the plan in force predicts a miss; below the commit height, never
    /// (a climb-out from there is more dangerous than the touchdown).
    /// Returns the mode.
    pub fn monitor(&mut self, t: f64, x: &State) -> Mode {
        if self.mode != Mode::Tracking {
            return self.mode;
        }
        let failures = self.stats.consecutive_failures;
        let height = height(x);
        let reason = if height < self.settings.commit_height {
            None
        } else if failures >= self.settings.max_failed_replans {
            Some(AbortReason::ReplanFailures(failures))
        } else if height < self.settings.decision_height {
            let pr = &self.prediction;
            check(
                pr.rendezvous.as_ref(),
                pr.sink_rate,
                &self.settings.touchdown,
            )
            .map(AbortReason::PredictedMiss)
        } else {
            None
        };
        if let Some(reason) = reason {
            self.mode = Mode::GoAround { reason, since: t };
        }
        self.mode
    }

    /// Aborts the landing now (for example when telemetry is lost).
    pub fn abort(&mut self, t: f64) {
        if self.mode == Mode::Tracking {
            self.mode = Mode::GoAround {
                reason: AbortReason::Commanded,
                since: t,
            };
        }
    }
}

/// The UAV's height \[m\] above the UGV in the error state `x`, `-e_z`
/// (NaN if `x` has no such component: never below a height).
fn height(x: &State) -> f64 {
    -x.get(state::EZ).copied().unwrap_or(f64::NAN)
}

/// Whether a solve's trajectory may be flown: converged, or a budget's
/// best so far (a real-time iteration's normal end), or converged on the
/// least violation it found (which the monitor then judges, as it judges a
/// budget's best); or stalled (its line search found no decrease) in the
/// optimisation's last barrier stage (`eps` at `eps_final`, after at least
/// one optimisation step) as near its optimum as a real-time replan must
/// be ([`near_optimum`]). Such a trajectory is the best one found and
/// dynamically feasible, and the replans go on improving it; a stall
/// earlier (say, from the initial trajectory) is not a plan. None of them
/// is flown if its barrier prices violations ([`violating`]) (solver.md §8).
fn flyable(o: &Outcome, max_relative_decrement: f64, eps_final: f64) -> bool {
    let candidate = match o.status {
        Status::Converged | Status::IterationLimit | Status::Infeasible => true,
        Status::Stalled => {
            o.iterations > o.feasibility_iterations
                && crate::pronto::last_stage(o.eps, eps_final)
                && near_optimum(o, max_relative_decrement)
        }
        _ => false,
    };
    candidate && !violating(o, eps_final)
}

/// The largest violation, in scaled units (a fraction of a two-sided
/// bound's range), that a plan whose barrier prices violations may still
/// keep on every constraint and be flown: 2 % is 0.16 m/s of airspeed,
/// 1 deg of roll, 0.04 N of thrust, far inside what the turbulence does to
/// the truth. At `delta` of 1e-7 so small a violation makes a barrier of
/// thousands and stalls the line search; turn90's stalled first plans
/// kept at most 1.0 % (docs/campaign.md, "Slight violations flown").
pub const SLIGHT_VIOLATION: f64 = 0.02;

/// Whether a trajectory of the last barrier stage (`eps` at `eps_final`)
/// has a barrier above its cost (at least 1) and a constraint violated by
/// more than [`SLIGHT_VIOLATION`] (or beyond the shift its start forces):
/// within its constraints the barrier is of order `eps_final` a knot, so
/// one that large prices violations in its quadratic branch (solver.md
/// §2), however small the decrement beside it; at the last stage's tiny
/// `delta` a slight violation is priced so too. `true` for a non-finite
/// barrier or cost. Earlier stages weigh the barrier more, and a budget's
/// best from one is judged by the monitor.
fn violating(o: &Outcome, eps_final: f64) -> bool {
    let finite = o.cost.is_finite() && o.barrier.is_finite();
    let unpriced = o.barrier <= o.cost.abs().max(1.0);
    let slight = o.smallest_margin >= -SLIGHT_VIOLATION;
    let within = finite && (unpriced || slight);
    crate::pronto::last_stage(o.eps, eps_final) && !within
}

/// Whether the Newton decrement is within `max_relative_decrement` of the
/// merit's magnitude (at least 1); `false` for a non-finite one.
fn near_optimum(o: &Outcome, max_relative_decrement: f64) -> bool {
    let merit = (o.cost + o.barrier).abs().max(1.0);
    o.decrement <= max_relative_decrement * merit
}

impl OnboardLoop<'_> {
    /// [`flyable`] under this loop's settings.
    fn flyable(&self, o: &Outcome) -> bool {
        flyable(
            o,
            self.settings.max_relative_decrement,
            self.solver.eps_final,
        )
    }

    /// Whether a replan's plan takes over: flyable, and for real-time
    /// iterations near its optimum.
    fn usable(&self, o: &Outcome) -> bool {
        let near = match self.settings.replanning {
            Replanning::RealTime { .. } => near_optimum(o, self.settings.max_relative_decrement),
            _ => true,
        };
        self.flyable(o) && near
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A solve's outcome after 100 iterations (30 in a feasibility
    /// phase), ending at `eps` = 1e-4, merit 50.
    fn outcome(status: Status, decrement: f64) -> Outcome {
        Outcome {
            iterations: 100,
            feasibility_iterations: 30,
            eps: 1.0000000000000003e-4, // 1e-4 as 0.1^4 gives it
            cost: 40.0,
            barrier: 10.0,
            decrement,
            ..Outcome::nothing(status)
        }
    }

    const EPS_FINAL: f64 = 1e-4;

    #[test]
    fn a_stall_is_flown_only_near_its_optimum_in_the_last_stage() {
        let flown = |o: &Outcome, max: f64| flyable(o, max, EPS_FINAL);
        // merit 50, so a relative decrement of 10 allows 500
        assert!(flown(&outcome(Status::Stalled, 8.5), 10.0));
        assert!(flown(&outcome(Status::Stalled, 500.0), 10.0));
        assert!(!flown(&outcome(Status::Stalled, 501.0), 10.0));
        assert!(!flown(&outcome(Status::Stalled, f64::NAN), 10.0));
        assert!(!flown(&outcome(Status::Stalled, 8.5), 0.1));
        // a stall before the last stage, or with no optimisation step
        let early = Outcome {
            eps: 1e-2,
            ..outcome(Status::Stalled, 8.5)
        };
        assert!(!flown(&early, 10.0));
        let unoptimised = Outcome {
            iterations: 30,
            ..outcome(Status::Stalled, 8.5)
        };
        assert!(!flown(&unoptimised, 10.0));
        assert!(!flown(&Outcome::nothing(Status::Stalled), 10.0));
    }

    /// In the last stage a barrier above the cost is a violated plan,
    /// whatever its status or decrement; earlier, a budget's best is flown.
    #[test]
    fn a_plan_whose_barrier_prices_violations_is_not_flown() {
        for status in [
            Status::Converged,
            Status::IterationLimit,
            Status::Infeasible,
            Status::Stalled,
        ] {
            let priced = |barrier: f64| Outcome {
                barrier,
                ..outcome(status, 1e-3)
            };
            assert!(flyable(&priced(40.0), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&priced(40.1), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&priced(9e11), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&priced(f64::NAN), 10.0, EPS_FINAL), "{status:?}");
            assert!(
                !flyable(&priced(f64::INFINITY), 10.0, EPS_FINAL),
                "{status:?}"
            );
            let no_cost = Outcome {
                cost: f64::NAN,
                ..priced(0.5)
            };
            assert!(!flyable(&no_cost, 10.0, EPS_FINAL), "{status:?}");
        }
        // a barrier that prices slight violations alone is flown
        for status in [Status::Stalled, Status::IterationLimit] {
            let slight = |margin: f64| Outcome {
                barrier: 1.1e4,
                smallest_margin: margin,
                ..outcome(status, 1e-3)
            };
            assert!(flyable(&slight(-0.0098), 10.0, EPS_FINAL), "{status:?}");
            assert!(flyable(&slight(-0.02), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&slight(-0.0201), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&slight(-7.9), 10.0, EPS_FINAL), "{status:?}");
            assert!(!flyable(&slight(f64::NAN), 10.0, EPS_FINAL), "{status:?}");
            let unbounded = Outcome {
                barrier: f64::INFINITY,
                ..slight(0.0)
            };
            assert!(!flyable(&unbounded, 10.0, EPS_FINAL), "{status:?}");
        }
        // a cost below 1 allows a barrier of 1
        let small = Outcome {
            cost: 0.2,
            barrier: 0.9,
            ..outcome(Status::IterationLimit, 1e-3)
        };
        assert!(flyable(&small, 10.0, EPS_FINAL));
        // before the last stage the barrier weighs more: a budget's best
        let early = Outcome {
            eps: 1e-2,
            barrier: 1e4,
            ..outcome(Status::IterationLimit, 1e-3)
        };
        assert!(flyable(&early, 10.0, EPS_FINAL));
    }

    #[test]
    fn budgets_and_least_violations_are_flown_failures_are_not() {
        for status in [
            Status::Converged,
            Status::IterationLimit,
            Status::Infeasible,
        ] {
            assert!(
                flyable(&outcome(status, 1e9), 10.0, EPS_FINAL),
                "{status:?}"
            );
        }
        let failures = [
            Status::TimeLimit,
            Status::NumericalFailure {
                site: crate::pronto::FailureSite::Initial,
                knot: 0,
            },
            Status::InvalidSetup("test"),
        ];
        for status in failures {
            assert!(
                !flyable(&outcome(status, 0.0), 10.0, EPS_FINAL),
                "{status:?}"
            );
        }
    }
}
