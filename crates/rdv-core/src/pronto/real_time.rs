//! Real-time iterations (solver.md §8): a replan that takes a fixed number
//! of Newton steps from the stored plan, at the last barrier stage (at the
//! second if the plan's projection violates a state bound before its
//! touchdown), so that its time is bounded and nearly constant. No repair
//! window and no feasibility phase: the relaxed barrier keeps an
//! infeasible projection's merit finite, and each step moves it back
//! towards the constraints.

use super::continuation::{next_stage, Escalation, Iterated, SecondOrderPolicy, Stage};
use super::merit::Which;
use super::record::SolverPhase;
use super::{check_setup, first_stage, unsolved, Environment, FailureSite};
use super::{Outcome, Pronto, Settings, Status, Workspace};
use crate::constraints::CONSTRAINTS;
use crate::problem::Problem;

/// Solves `problem` by `iterations` Newton steps from the trajectory in
/// `workspace` (a shifted, possibly retrimmed plan, see
/// [`Workspace::shift`]), projected from the new initial state with the
/// stored regulator gains (solver.md §8; the first step computes the
/// regulator along that start, and the new plan stores it): at the last
/// barrier stage, with
/// `delta` inside the projection's smallest margin; with the second
/// stage's `delta` if it violates input bounds alone (or state bounds only
/// after its touchdown); at the second stage (`eps` and `delta` as the
/// continuation's second) if it violates a state bound up to its
/// touchdown. The outcome's `eps` says which stage.
///
/// Returns [`Status::IterationLimit`] after the steps (the expected end:
/// the trajectory is the best one so far, dynamically feasible),
/// [`Status::Converged`] if a step's decrement was already within the
/// tolerance (at the stage the outcome's `eps` names: at the second stage
/// that is not the problem's optimum), [`Status::TimeLimit`] when
/// `settings.max_time` (the replan's deadline, through `env`'s clock) ran
/// out first, or a failure. With no usable stored plan (a projection that
/// leaves the finite numbers) the workspace holds the initial trajectory
/// of model.md §8 and the status is a numerical failure at the start.
/// `settings.warm_start` is ignored.
pub fn solve_real_time(
    problem: &Problem,
    settings: &Settings,
    iterations: usize,
    workspace: &mut Workspace<'_>,
    env: &mut dyn Environment,
) -> Outcome {
    let t0 = env.now();
    let mut out = unsolved(settings);
    if iterations == 0 {
        out.status = Status::InvalidSetup("real-time iterations: at least 1");
        return out;
    }
    if let Err(status) = check_setup(problem, settings, workspace) {
        out.status = status;
        return out;
    }
    let mut solver = Pronto::new(problem, settings, workspace, env, t0);
    solver.set_desired();
    if !solver.project_stored() {
        solver.cold_start();
        let site = FailureSite::Initial;
        let status = Status::NumericalFailure { site, knot: 0 };
        let (out, logged) = solver.finish(out, &first_stage(settings), Err(status));
        workspace.log_len = logged;
        return out;
    }
    solver.accept();
    let mut sp = first_stage(settings);
    // the margins depend on neither eps nor delta: evaluate, choose them,
    // revalue
    let margin = solver.evaluate(&sp, Which::Current).smallest_margin;
    if margin > 0.0 {
        sp.eps = settings.eps_final;
        sp.delta = (0.5 * margin).min(settings.delta_initial);
    } else {
        // a start over a bound: the second stage's barrier, its relaxation
        // finite and not yet stiff. Over a state bound, its eps too: at the
        // last stage's that relaxation prices a violation a thousandth as
        // much, and the steps trade long violations for tracking
        next_stage(&mut sp, settings, settings.eps_final);
        if solver.state_margin_to_touchdown() > 0.0 {
            // input bounds alone (in turbulence, the feedback at the first
            // knots), or a state bound only after the touchdown: the last
            // stage's eps (the second stage's there cost landings, and
            // after the touchdown it holds the plan off the deck;
            // docs/campaign-history.md, docs/campaign.md)
            sp.eps = settings.eps_final;
        }
    }
    // the stored gains projected the start; the first step computes the
    // regulator along it, and the plan stores those: gains kept replan
    // after replan are a linearisation about a trajectory tens of seconds
    // old, which need not stabilise this one (solver.md §8)
    solver.regulator = None;
    let result = solver.steps(&sp, iterations);
    let (out, logged) = solver.finish(out, &sp, result);
    workspace.log_len = logged;
    out
}

impl Pronto<'_, '_, '_> {
    /// The smallest margin of the state constraints (those that involve
    /// no input) the last evaluation of the current trajectory kept, up to
    /// its touchdown (all knots if it has none). After it the UAV rides the
    /// deck, and the ground bound violated by centimetres there is contact:
    /// the second stage's barrier would hold the plan `sqrt(eps / Q_ez)`,
    /// 0.32 m, above the deck, floating instead of landing (solver.md §8).
    fn state_margin_to_touchdown(&self) -> f64 {
        let flown = self.knots.get(..=self.n).unwrap_or(&[]);
        let last = crate::solution::touchdown_knot(self.p, flown).unwrap_or(self.n);
        flown
            .iter()
            .take(last + 1)
            .flat_map(|kn| {
                let margins = kn.barrier.current.margins.iter();
                margins
                    .zip(CONSTRAINTS.iter())
                    .filter(|(_, c)| !c.involves_input)
            })
            .map(|(z, _)| *z)
            .fold(f64::INFINITY, f64::min)
    }

    /// Up to `iterations` Newton iterations at the stage `sp`, ended by its
    /// tolerance as the last stage's would be.
    fn steps(
        &mut self,
        sp: &crate::problem::StageParams,
        iterations: usize,
    ) -> Result<super::merit::Value, Status> {
        self.phase = SolverPhase::Optimisation;
        let mut value = self.revalue(sp);
        if !value.merit.is_finite() {
            let site = FailureSite::Initial;
            return Err(Status::NumericalFailure { site, knot: 0 });
        }
        self.reset_duals(sp);
        let mut policy = SecondOrderPolicy::new(self.s, Escalation::Never);
        let stage = Stage {
            last: true,
            tolerance: self.s.tolerance,
        };
        for _ in 0..iterations {
            if let Iterated::Converged = self.iterate(sp, &mut value, &mut policy, stage)? {
                return Ok(value);
            }
        }
        // the steps are taken: the budget of a real-time iteration
        self.last_value = Some(value);
        Err(Status::IterationLimit)
    }
}
