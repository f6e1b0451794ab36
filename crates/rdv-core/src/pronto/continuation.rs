//! The barrier continuation (solver.md §2): Newton iterations per stage,
//! `eps` and `delta` shrinking stage by stage, then `delta` refined until
//! it is below every margin; and the policy that chooses each direction's
//! curvature ([`SecondOrderPolicy`]).

use super::duals::BarrierCurvature;
use super::merit::Value;
use super::record::{IterationRecord, SolverPhase};
use super::settings::{Curvature, Settings};
use super::status::{FailureSite, Status};
use super::Pronto;
use crate::problem::StageParams;

/// Iterations taken first-order after a second-order direction was not
/// positive definite or uphill: the next attempt would most likely fail
/// too, and each failure costs a second-order pass on top of the
/// first-order one (solver.md §3).
const SECOND_ORDER_BACKOFF: usize = 4;

/// Full steps in a row whose decrement fell by less than [`SLOW_RATE`]
/// after which a stage's second-order directions take Newton's full
/// curvature ([`Escalation::SlowSteps`], solver.md §3, §10).
const SLOW_STEPS: usize = 3;

/// A decrement above this fraction of the one before is slow progress:
/// Gauss-Newton's linear rate, set by the curvature it leaves out.
const SLOW_RATE: f64 = 0.5;

/// Whether a stage whose full steps make slow progress takes Newton's full
/// curvature (the costate-weighted RK4 Hessian) for the rest of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Escalation {
    /// After [`SLOW_STEPS`] slow full steps (a solve's continuation).
    SlowSteps,
    /// Never: a real-time iteration's cost stays that of its settings, and
    /// `second_order = none` (Gauss-Newton by choice) stays first-order.
    Never,
}

/// Chooses each direction's curvature: first-order at a stage's start,
/// second-order after `second_order_switch` consecutive short steps (or
/// after `first_order_iterations` with a switch of 0), first-order again
/// for [`SECOND_ORDER_BACKOFF`] iterations after a second-order direction
/// failed; and the barrier's primal-dual curvature in a stage that cut a
/// step, or follows one that did (solver.md §3). With
/// [`Escalation::SlowSteps`], after [`SLOW_STEPS`] full steps in a row
/// that each cut the decrement by less than half, the rest of the stage is
/// second-order with the full curvature (unless `second_order` is `none`).
pub(super) struct SecondOrderPolicy {
    second_order: Curvature,
    escalation: Escalation,
    switch: usize,
    first_order_iterations: usize,
    /// Consecutive steps the line search cut below 1/2, this stage.
    short_steps: usize,
    /// Iterations left before the next second-order attempt.
    backoff: usize,
    /// The barrier curvature of this stage's directions.
    barrier: BarrierCurvature,
    /// Whether this stage cut a step (the next one then starts primal-dual).
    cut: bool,
    /// The decrement before the last accepted step's, this stage.
    last_decrement: f64,
    /// Slow full steps in a row, this stage (kept once it reaches
    /// [`SLOW_STEPS`]).
    slow_steps: usize,
}

impl SecondOrderPolicy {
    pub(super) fn new(s: &Settings, escalation: Escalation) -> Self {
        // Gauss-Newton by choice stays Gauss-Newton
        let escalation = match s.second_order {
            Curvature::None => Escalation::Never,
            _ => escalation,
        };
        Self {
            second_order: s.second_order,
            escalation,
            switch: s.second_order_switch,
            first_order_iterations: s.first_order_iterations,
            short_steps: 0,
            backoff: 0,
            barrier: BarrierCurvature::Primal,
            cut: false,
            last_decrement: f64::INFINITY,
            slow_steps: 0,
        }
    }

    /// A new barrier stage: first-order, primal-dual if the stage before
    /// cut a step.
    fn start_stage(&mut self) {
        self.short_steps = 0;
        self.backoff = 0;
        self.barrier = if self.cut {
            BarrierCurvature::PrimalDual
        } else {
            BarrierCurvature::Primal
        };
        self.cut = false;
        self.last_decrement = f64::INFINITY;
        self.slow_steps = 0;
    }

    /// The curvature of the next direction, at solve iteration `iteration`.
    pub(super) fn curvature(&mut self, iteration: usize) -> Curvature {
        let slow = self.escalation == Escalation::SlowSteps && self.slow_steps >= SLOW_STEPS;
        let switched = if self.switch == 0 {
            iteration >= self.first_order_iterations
        } else {
            self.short_steps >= self.switch
        };
        let second = self.backoff == 0 && (slow || switched);
        self.backoff = self.backoff.saturating_sub(1);
        match (second, slow) {
            (false, _) => Curvature::None,
            (true, true) => Curvature::Full,
            (true, false) => self.second_order,
        }
    }

    /// Whether this is a solve's continuation (not a real-time iteration,
    /// whose steps stay those it asked for).
    pub(super) fn escalates(&self) -> bool {
        self.escalation == Escalation::SlowSteps
    }

    /// The barrier curvature of the next direction.
    pub(super) fn barrier(&self) -> BarrierCurvature {
        self.barrier
    }

    /// A second-order direction failed and its first-order one was taken.
    pub(super) fn fell_back(&mut self) {
        self.backoff = SECOND_ORDER_BACKOFF;
    }

    /// A step of length `gamma` was accepted, its direction's decrement
    /// `decrement`.
    fn stepped(&mut self, gamma: f64, decrement: f64) {
        if gamma == 1.0 && decrement > SLOW_RATE * self.last_decrement {
            self.slow_steps += 1;
        } else if self.slow_steps < SLOW_STEPS {
            self.slow_steps = 0;
        }
        self.last_decrement = decrement;
        if gamma < 0.5 {
            self.short_steps += 1;
            self.barrier = BarrierCurvature::PrimalDual;
            self.cut = true;
        } else if self.short_steps < self.switch {
            self.short_steps = 0;
        }
    }
}

/// How one Newton iteration ended a stage, or did not.
pub(super) enum Iterated {
    /// The stage's tolerance is met: the stage is done.
    Converged,
    /// The stage ends early (no decrease left before the last stage, or a
    /// full step made a nearly converged trajectory feasible).
    StageDone,
    /// Go on iterating in this stage.
    Continue,
}

/// The stage being iterated: whether it is the last and its tolerance.
#[derive(Clone, Copy)]
pub(super) struct Stage {
    pub(super) last: bool,
    pub(super) tolerance: f64,
}

/// Whether a stage at barrier weight `eps` is the last one of a
/// continuation down to `eps_final` (`eps` shrinks by factors, so it may
/// end a rounding above).
pub(crate) fn last_stage(eps: f64, eps_final: f64) -> bool {
    eps <= eps_final * (1.0 + 1e-12)
}

/// The next barrier stage's parameters (solver.md §2): `eps` shrunk by
/// `eps_factor` but not below `eps_final`, `delta` by `delta_factor`.
pub(super) fn next_stage(sp: &mut StageParams, s: &Settings, eps_final: f64) {
    sp.eps = (sp.eps * s.eps_factor).max(eps_final);
    sp.delta *= s.delta_factor;
}

impl Pronto<'_, '_, '_> {
    /// One barrier continuation (solver.md §2): Newton iterations per
    /// stage, `eps` and `delta` shrinking from `sp` down to `eps_final`,
    /// then `delta` refined until it is below every margin, from the current
    /// trajectory, whose value under `sp` is `value`. In the feasibility
    /// phase the state constraints still violated after a stage turn
    /// elastic (solver.md §4).
    pub(super) fn continuation(
        &mut self,
        sp: &mut StageParams,
        mut value: Value,
        eps_final: f64,
        (stage_tolerance, last_tolerance): (f64, f64),
    ) -> Result<Value, Status> {
        let s = self.s;
        if !value.merit.is_finite() {
            let site = FailureSite::Initial;
            return Err(Status::NumericalFailure { site, knot: 0 });
        }
        let mut refinements = 0usize;
        self.reset_duals(sp);
        let mut policy = SecondOrderPolicy::new(s, Escalation::SlowSteps);
        loop {
            let last = last_stage(sp.eps, eps_final);
            let tolerance = if last {
                last_tolerance
            } else {
                stage_tolerance
            };
            let stage = Stage { last, tolerance };
            policy.start_stage();
            while let Iterated::Continue = self.iterate(sp, &mut value, &mut policy, stage)? {}
            if last {
                if value.smallest_margin > sp.delta || refinements >= s.max_refinements {
                    return Ok(value);
                }
                // a refinement: only delta shrinks
                refinements += 1;
                sp.delta *= s.delta_factor;
            } else {
                next_stage(sp, s, eps_final);
            }
            self.stage += 1;
            if self.phase == SolverPhase::Feasibility {
                self.mark_violations();
            }
            value = self.revalue(sp);
        }
    }

    /// One Newton iteration of a stage: direction, convergence and budget
    /// checks, line search, multipliers, acceptance and its record.
    pub(super) fn iterate(
        &mut self,
        sp: &StageParams,
        value: &mut Value,
        policy: &mut SecondOrderPolicy,
        stage: Stage,
    ) -> Result<Iterated, Status> {
        let s = self.s;
        let t_start = self.elapsed();
        // an iteration the budget cannot finish is not started: it is
        // predicted to take as long as the mean of those before it
        if self.iteration > 0 {
            let mean = (self.timing.direction + self.timing.line_search) / self.iteration as f64;
            if t_start + mean > s.max_time {
                return Err(Status::TimeLimit);
            }
        }
        let (dh, curvature) = self.search_direction(sp, policy)?;
        let t_direction = self.elapsed();
        self.timing.direction += t_direction - t_start;
        let decrement = -dh;
        self.decrement = decrement;
        let scale = value.merit.abs().max(1.0);
        // an intermediate stage ends early only on a trajectory that is
        // feasible or violates no margin by more than this stage's delta: a
        // deeper violation left behind meets the next stage's smaller delta,
        // whose quadratic branch is (1/delta_factor)^2 stiffer, and the steps
        // stall; a shallower one the next stage's first steps remove
        // (solver.md §2, §10)
        let within = decrement <= stage.tolerance * scale;
        let converged = within
            && (stage.last
                || decrement <= s.feasibility_tolerance * scale
                || value.worst_violation <= sp.delta);
        if converged {
            return Ok(Iterated::Converged);
        }
        if self.iteration >= s.max_iterations {
            return Err(Status::IterationLimit);
        }
        if self.elapsed() > s.max_time {
            return Err(Status::TimeLimit);
        }
        let accepted = self.line_search(sp, value.merit, dh);
        self.timing.line_search += self.elapsed() - t_direction;
        let Some((gamma, trial)) = accepted else {
            // no decrease left at round-off level: in a solve's last
            // optimisation stage, perhaps a saddle to step off
            let solve = self.phase == SolverPhase::Optimisation && policy.escalates();
            if stage.last && solve {
                if let Some(it) = self.negative_curvature_step(sp, value) {
                    return Ok(it);
                }
            }
            return if stage.last {
                Err(Status::Stalled)
            } else {
                Ok(Iterated::StageDone)
            };
        };
        self.update_duals(sp, gamma);
        self.accept();
        policy.stepped(gamma, decrement);
        *value = trial;
        self.record(sp, value, decrement, gamma, curvature);
        // an intermediate stage that had converged but for a violation ends
        // once a full step has made the trajectory feasible: the check's
        // direction would pass (solver.md §2)
        if !stage.last && within && gamma == 1.0 && value.smallest_margin >= 0.0 {
            return Ok(Iterated::StageDone);
        }
        Ok(Iterated::Continue)
    }

    /// Logs an accepted iteration (in the workspace's log while it has
    /// room, and to the environment) and counts it.
    pub(super) fn record(
        &mut self,
        sp: &StageParams,
        value: &Value,
        decrement: f64,
        gamma: f64,
        curvature: Curvature,
    ) {
        let rec = IterationRecord {
            iteration: self.iteration,
            phase: self.phase,
            stage: self.stage,
            eps: sp.eps,
            delta: sp.delta,
            cost: value.cost,
            barrier: value.barrier,
            decrement,
            step: gamma,
            first_order: curvature == Curvature::None,
            worst_violation: value.worst_violation,
            elapsed: self.elapsed(),
            knots: self.n + 1,
        };
        if let Some(slot) = self.log.get_mut(self.log_len) {
            *slot = rec;
            self.log_len += 1;
        }
        self.env.iteration(&rec);
        self.iteration += 1;
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::{Escalation, SecondOrderPolicy, SLOW_STEPS};
    use crate::pronto::settings::{Curvature, Settings};

    /// The curvatures a policy gives over full steps whose decrements fall
    /// by `rate` each, from iteration 10 on (past `first_order_iterations`).
    fn curvatures(s: &Settings, escalation: Escalation, rate: f64) -> [Curvature; 6] {
        let mut policy = SecondOrderPolicy::new(s, escalation);
        policy.start_stage();
        let mut decrement = 1.0;
        core::array::from_fn(|i| {
            let c = policy.curvature(10 + i);
            policy.stepped(1.0, decrement);
            decrement *= rate;
            c
        })
    }

    #[test]
    fn slow_full_steps_take_the_full_curvature_for_the_rest_of_the_stage() {
        let s = Settings::default();
        let slow = curvatures(&s, Escalation::SlowSteps, 0.9);
        // the first step has nothing to compare with; three slow ones follow
        let first = SLOW_STEPS + 1;
        assert!(
            slow[..first].iter().all(|c| *c == Curvature::None),
            "{slow:?}"
        );
        assert!(
            slow[first..].iter().all(|c| *c == Curvature::Full),
            "{slow:?}"
        );
        // fast progress, a real-time iteration, or Gauss-Newton by choice: never
        let fast = curvatures(&s, Escalation::SlowSteps, 0.1);
        assert!(fast.iter().all(|c| *c == Curvature::None), "{fast:?}");
        let never = curvatures(&s, Escalation::Never, 0.9);
        assert!(never.iter().all(|c| *c == Curvature::None), "{never:?}");
        let gauss_newton = Settings {
            second_order: Curvature::None,
            ..Settings::default()
        };
        let gn = curvatures(&gauss_newton, Escalation::SlowSteps, 0.9);
        assert!(gn.iter().all(|c| *c == Curvature::None), "{gn:?}");
    }

    #[test]
    fn a_failed_full_direction_backs_off_then_escalates_again() {
        let s = Settings::default();
        let mut policy = SecondOrderPolicy::new(&s, Escalation::SlowSteps);
        policy.start_stage();
        let mut decrement = 1.0;
        for i in 0..=SLOW_STEPS {
            let _ = policy.curvature(10 + i);
            policy.stepped(1.0, decrement);
            decrement *= 0.9;
        }
        assert_eq!(policy.curvature(20), Curvature::Full);
        policy.fell_back();
        let backoff: [Curvature; 4] = core::array::from_fn(|i| policy.curvature(21 + i));
        assert!(backoff.iter().all(|c| *c == Curvature::None), "{backoff:?}");
        assert_eq!(policy.curvature(25), Curvature::Full);
    }
}
