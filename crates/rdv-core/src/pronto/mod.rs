//! The projection-operator Newton method (PRONTO, Hauser 2002) in its
//! discrete-time form with the relaxed-barrier continuation of Hauser and
//! Saccon 2006 (docs/solver.md).
//!
//! Types follow the problem / settings / workspace / result split: the
//! problem ([`crate::problem::Problem`]) defines what is solved,
//! [`Settings`] how, [`Workspace`] holds all memory (provided by the
//! caller, sized by the number of knots), and [`Outcome`] reports the
//! result; the trajectory itself stays in the workspace. The solver never
//! allocates, never panics, and always returns a [`Status`].
//!
//! One concept per file, `impl Pronto` spread across them: [`settings`],
//! [`status`], [`record`], [`environment`], [`workspace`]; the algorithm's
//! parts `riccati` (the backward recursions), `direction` (the search
//! direction), `merit` and `duals` (the barrier's value and multipliers),
//! `line_search` (projection and Armijo), `continuation` (barrier stages
//! and the curvature policy), `feasibility` (forced violations) and
//! `warm_start` (replanning).
#![deny(clippy::indexing_slicing)]

mod continuation;
mod direction;
mod duals;
pub mod environment;
mod feasibility;
mod line_search;
mod merit;
mod negative_curvature;
mod real_time;
pub mod record;
mod riccati;
pub mod settings;
pub mod status;
mod warm_start;
pub mod workspace;

#[cfg(test)]
mod tests;

pub(crate) use continuation::last_stage;
pub use environment::{Environment, KnotSweep, KnotWork, Silent};
pub use real_time::solve_real_time;
pub use record::{IterationRecord, SolverPhase};
pub use settings::{Curvature, Initial, Settings};
pub use status::{FailureSite, Outcome, Status, Timing};
pub use workspace::{Gain, Knot, Point, Workspace};

use crate::desired::CurveCursor;
use crate::initial::{initial_inputs, roll};
use crate::problem::{KnotKind, Problem, Relaxation, StageParams};
use crate::rk4::Input;
use merit::{Value, Which};
use nalgebra::SMatrix;
use riccati::CostToGo;

/// The solver's mutable state over one solve.
struct Pronto<'p, 'w, 'e> {
    p: &'p Problem,
    s: &'p Settings,
    knots: &'w mut [Knot],
    log: &'w mut [IterationRecord],
    log_len: usize,
    env: &'e mut dyn Environment,
    t0: Option<f64>,
    /// Steps of the grid being solved (a feasibility window's, or the horizon's).
    n: usize,
    iteration: usize,
    stage: usize,
    decrement: f64,
    phase: SolverPhase,
    timing: Timing,
    /// The number of steps the current trajectory's linearisation and
    /// regulator are valid for (`None`: stale). A stage change keeps the
    /// trajectory, and with it the linearisation.
    linearised: Option<usize>,
    /// The stage and grid the regulator `K` was last computed for: within
    /// a stage the projection keeps its `K`.
    regulator: Option<(usize, usize)>,
    /// The terminal cost of a repair window (see [`Pronto::repair`]), set
    /// only while the repair's window phase runs; the problem's own
    /// otherwise.
    window_end: Option<CostToGo>,
    /// The value of the current trajectory when a budget ended the solve
    /// right after an evaluation of it (a real-time iteration's end), so
    /// that [`Pronto::finish`] need not evaluate it again.
    last_value: Option<Value>,
    /// Steps along negative curvature taken this solve.
    negative_steps: usize,
}

/// Where the optimisation's continuation starts.
enum Start {
    /// From `eps_initial` (or a feasibility phase's second stage), its
    /// value to be evaluated.
    Fresh,
    /// From a warm start at the last stage, whose evaluation the knots keep.
    Evaluated,
}

/// The kind of knot `k` on a grid of `n` steps.
fn knot_kind(k: usize, n: usize) -> KnotKind {
    if k == 0 {
        KnotKind::First
    } else if k >= n {
        KnotKind::Terminal
    } else {
        KnotKind::Interior
    }
}

/// Whether every entry of a matrix or vector is finite (over its storage
/// slice: nalgebra's element iterator is several times slower).
fn finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.as_slice().iter().all(|e| e.is_finite())
}

impl<'p, 'w, 'e> Pronto<'p, 'w, 'e> {
    /// A solver over the workspace's memory, at its first iteration.
    fn new(
        p: &'p Problem,
        s: &'p Settings,
        workspace: &'w mut Workspace<'_>,
        env: &'e mut dyn Environment,
        t0: Option<f64>,
    ) -> Self {
        Self {
            p,
            s,
            knots: &mut *workspace.knots,
            log: &mut *workspace.log,
            log_len: 0,
            env,
            t0,
            n: p.steps,
            iteration: 0,
            stage: 0,
            decrement: f64::NAN,
            phase: SolverPhase::Optimisation,
            timing: Timing::default(),
            linearised: None,
            regulator: None,
            negative_steps: 0,
            window_end: None,
            last_value: None,
        }
    }

    fn elapsed(&mut self) -> f64 {
        match (self.t0, self.env.now()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The desired curve (model.md §7) into the knots, and no relaxation.
    fn set_desired(&mut self) {
        let (p, n) = (self.p, self.n);
        let mut cursor = CurveCursor::default();
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let (x, u) = p.desired_from(&mut cursor, p.time(k));
            kn.desired = Point { x, u };
            kn.barrier.rel = Relaxation::default();
        }
    }

    /// The initial trajectory `settings.initial` names into the workspace.
    fn cold_start(&mut self) {
        let projected = self.s.initial == Initial::Projected && self.project_desired();
        if !projected {
            self.roll_straight();
        }
    }

    /// The desired curve's projection (solver.md §1) into the workspace, by
    /// the regulator linearised along the desired curve itself; `false` if
    /// that fails, the knots then holding no trajectory. The first search
    /// direction computes the regulator along the result.
    fn project_desired(&mut self) -> bool {
        for kn in self.knots.iter_mut().take(self.n + 1) {
            kn.plan = kn.desired;
        }
        let ok =
            self.linearise().is_ok() && self.project_curve(|_, kn| (kn.desired.x, kn.desired.u));
        if ok {
            self.accept();
        }
        self.linearised = None;
        self.regulator = None;
        ok
    }

    /// The initial trajectory of model.md §8 into the workspace.
    fn roll_straight(&mut self) {
        let p = self.p;
        let u0 = initial_inputs(&p.model, &p.uav0);
        let knots = &mut *self.knots;
        roll(&p.model, &p.x0, &u0, p.dt, self.n, |k, x, u| {
            if let Some(kn) = knots.get_mut(k) {
                kn.plan = Point { x: *x, u: *u };
            }
        });
    }

    /// Rolls `u` out from the state at knot `from` to the end of the grid.
    fn roll_from(&mut self, from: usize, u: &Input) {
        let (p, n) = (self.p, self.n);
        let Some(start) = self.knots.get(from).map(|kn| kn.plan.x) else {
            return;
        };
        self.linearised = None;
        let tail = self.knots.get_mut(from..=n).unwrap_or(&mut []);
        roll(&p.model, &start, u, p.dt, n - from, |k, x, uk| {
            if let Some(kn) = tail.get_mut(k) {
                kn.plan = Point { x: *x, u: *uk };
            }
        });
    }

    /// The optimisation (phase 2): the continuation from `start` down to
    /// `eps_final` at the solver's tolerances.
    fn optimise(&mut self, sp: &mut StageParams, start: Start) -> Result<Value, Status> {
        let s = self.s;
        self.phase = SolverPhase::Optimisation;
        let value = match start {
            Start::Evaluated => self.revalue(sp),
            Start::Fresh => self.evaluate(sp, Which::Current),
        };
        self.continuation(sp, value, s.eps_final, (s.stage_tolerance, s.tolerance))
    }
}

/// The barrier stage a solve starts at (solver.md §2).
fn first_stage(s: &Settings) -> StageParams {
    StageParams {
        eps: s.eps_initial,
        delta: s.delta_initial,
        kappa: s.kappa,
        rho: s.violation_weight,
        tracking_scale: 1.0,
    }
}

/// An outcome with nothing computed yet, at the first stage's barrier.
fn unsolved(settings: &Settings) -> Outcome {
    Outcome {
        eps: settings.eps_initial,
        delta: settings.delta_initial,
        ..Outcome::nothing(Status::Converged)
    }
}

/// Checks the workspace's size and the settings, and readies the workspace
/// for a solve of `problem`.
fn check_setup(
    problem: &Problem,
    settings: &Settings,
    workspace: &mut Workspace<'_>,
) -> Result<(), Status> {
    let n = problem.steps;
    if workspace.knots.len() < n + 1 {
        return Err(Status::InvalidSetup(
            "workspace has fewer knots than the problem",
        ));
    }
    if let Err(e) = settings.validate() {
        return Err(Status::InvalidSetup(e.field));
    }
    workspace.used = n + 1;
    workspace.log_len = 0;
    Ok(())
}

impl Pronto<'_, '_, '_> {
    /// The outcome of a solve that ended with `result` at the stage `sp`:
    /// its value, or after a failure or a budget the current trajectory's;
    /// and the number of iterations the log kept.
    fn finish(
        mut self,
        mut out: Outcome,
        sp: &StageParams,
        result: Result<Value, Status>,
    ) -> (Outcome, usize) {
        // the continuation ends with the value of the trajectory it leaves
        let value = match result {
            Ok(value) => value,
            Err(status) => {
                out.status = status;
                let value = match self.last_value {
                    Some(value) => value,
                    None => self.evaluate(sp, Which::Current),
                };
                // a budget or a stall promises the best trajectory so far:
                // one that left the finite numbers is a numerical failure
                if let Some(knot) = self.first_non_finite().filter(|_| status.has_trajectory()) {
                    let site = FailureSite::Result;
                    out.status = Status::NumericalFailure { site, knot };
                }
                value
            }
        };
        out.iterations = self.iteration;
        out.stages = self.stage + 1;
        out.cost = value.cost;
        out.barrier = value.barrier;
        out.smallest_margin = value.smallest_margin;
        out.decrement = self.decrement;
        out.eps = sp.eps;
        out.delta = sp.delta;
        out.elapsed = self.elapsed();
        out.timing = self.timing;
        (out, self.log_len)
    }
}

impl Pronto<'_, '_, '_> {
    /// The first knot whose state or input is not finite, if any.
    fn first_non_finite(&self) -> Option<usize> {
        self.knots
            .iter()
            .take(self.n + 1)
            .position(|kn| !(finite(&kn.plan.x) && finite(&kn.plan.u)))
    }

    /// The value a converged continuation returned, if its trajectory is
    /// what `converged` promises: every number finite and no constraint
    /// violated beyond its forced shift (a continuation whose refinements
    /// ran out can end on a violation, its merit dominated by the
    /// barrier's quadratic branch, against which any decrement is small).
    fn verified(&mut self, value: Value) -> Result<Value, Status> {
        self.last_value = Some(value);
        if !(value.cost.is_finite() && value.barrier.is_finite()) {
            let site = FailureSite::Result;
            Err(Status::NumericalFailure { site, knot: 0 })
        } else if value.smallest_margin < 0.0 {
            Err(Status::Infeasible)
        } else {
            Ok(value)
        }
    }
}

/// Solves `problem` with `settings` in `workspace`, reading the clock and
/// reporting progress through `env` (docs/solver.md).
///
/// Starts from the initial trajectory of model.md §8, or with
/// `settings.warm_start` from the trajectory in the workspace (solver.md
/// §7). If the initial state violates a state constraint (turn90 starts
/// above `v_max`), a feasibility phase first finds the least violation the
/// dynamics allow, and the optimisation then keeps those constraints
/// within that violation (solver.md §4). On return the workspace holds the
/// best trajectory found, whatever the status.
pub fn solve(
    problem: &Problem,
    settings: &Settings,
    workspace: &mut Workspace<'_>,
    env: &mut dyn Environment,
) -> Outcome {
    let t0 = env.now();
    let mut out = unsolved(settings);
    if let Err(status) = check_setup(problem, settings, workspace) {
        out.status = status;
        return out;
    }
    let mut solver = Pronto::new(problem, settings, workspace, env, t0);
    solver.set_desired();
    let warm = settings.warm_start && solver.project_stored();
    if warm {
        solver.accept();
    } else {
        solver.cold_start();
    }
    let mut sp = first_stage(settings);
    let start = if feasibility::forced_violation(problem, settings.kappa) {
        solver.feasibility_phase(&mut sp).map(|()| Start::Fresh)
    } else if warm {
        solver.resume(&mut sp)
    } else {
        Ok(Start::Fresh)
    };
    out.feasibility_iterations = solver.iteration;
    let result = start
        .and_then(|start| solver.optimise(&mut sp, start))
        .and_then(|value| solver.verified(value));
    let (out, logged) = solver.finish(out, &sp, result);
    workspace.log_len = logged;
    out
}
