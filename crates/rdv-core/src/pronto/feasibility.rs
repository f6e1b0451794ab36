//! The feasibility phase (solver.md §4): when the initial state forces a
//! state constraint into violation, find the least violation the dynamics
//! allow on a window from the start (tracking weighted down, the violated
//! constraints on an elastic barrier), then move those bounds out by that
//! much for the optimisation.

use super::continuation::next_stage;
use super::merit::Value;
use super::merit::Which;
use super::record::SolverPhase;
use super::status::Status;
use super::Pronto;
use crate::constraints::{scaled, CONSTRAINTS, NC};
use crate::initial::initial_inputs;
use crate::model::{NU, NX};
use crate::problem::{KnotKind, Problem, Relaxation, StageParams};

/// Initial length of the feasibility phase's window \[s\].
pub(super) const FEASIBILITY_WINDOW: f64 = 10.0;

/// Relative extra room given to a bound the initial state forces into
/// violation, beyond the least violation the feasibility phase found.
const SHIFT_MARGIN: f64 = 0.01;

const _: () = assert!(NC <= 32, "violation masks are u32");

/// Whether the initial state violates a state constraint (which then cannot
/// be met at the first knots).
pub(super) fn forced_violation(problem: &Problem, kappa: f64) -> bool {
    let x: [f64; NX] = problem.x0.into();
    let margins = problem.margins(KnotKind::Interior, &x, &[0.0; NU], kappa, &[0.0; NC]);
    margins
        .iter()
        .zip(CONSTRAINTS.iter())
        .any(|(z, info)| !info.involves_input && matches!(z, Some(z) if *z < 0.0))
}

impl Pronto<'_, '_, '_> {
    /// The feasibility phase of a start that forces a violation: on a window
    /// from the start that grows until the trajectory has recovered at its
    /// end (the violation is a transient, and a short window is cheap and
    /// well conditioned), then the bounds moved and the rest of the horizon
    /// rolled out as the initial trajectory flies. The optimisation then
    /// resumes the continuation at its second stage: at `eps_initial` the
    /// barrier is so soft against tracking that the trajectory this phase
    /// left against the constraints flies out of them again (solver.md §4).
    pub(super) fn feasibility_phase(&mut self, sp: &mut StageParams) -> Result<(), Status> {
        let (p, s, n) = (self.p, self.s, self.n);
        let mut window = ((FEASIBILITY_WINDOW / p.dt) as usize).clamp(1, n);
        let mut result = Ok(());
        loop {
            if let Err(st) = self.window_phase(window, sp, s.feasibility_tracking_scale) {
                result = Err(st);
                break;
            }
            if window >= n || !self.violated_at(window) {
                break;
            }
            window = (2 * window).min(n);
        }
        if result.is_ok() {
            self.shift_bounds(window);
        }
        // also when a budget ended the phase: the result must be a trajectory
        self.continue_beyond(window);
        next_stage(sp, s, s.eps_final);
        result
    }

    /// The horizon beyond a feasibility window: the initial inputs of
    /// model.md §8 rolled out from the window's end, as a cold start's
    /// trajectory flies. An open-loop roll-out over a long horizon can leave
    /// the finite numbers; the desired curve is then projected from the
    /// window's end instead, with the regulator gains the knots hold there
    /// (the projected cold start's, solver.md §1). The projection is the
    /// fallback because it is the worse start on turn90 (solver.md §4, §10).
    fn continue_beyond(&mut self, window: usize) {
        let u0 = initial_inputs(&self.p.model, &self.p.uav0);
        self.roll_from(window, &u0);
        if self.first_non_finite().is_some()
            && self.project_curve(|k, kn| {
                if k < window {
                    (kn.plan.x, kn.plan.u)
                } else {
                    (kn.desired.x, kn.desired.u)
                }
            })
        {
            self.accept();
        }
    }

    /// Feasibility phase on the first `window` steps: one continuation with
    /// the violated constraints elastic (marked again after each stage) and
    /// the tracking cost weighted by `tracking_scale`, down to
    /// `feasibility_eps_final` and `feasibility_tolerance`. Leaves the
    /// horizon and the knots beyond the window as they were.
    pub(super) fn window_phase(
        &mut self,
        window: usize,
        sp: &StageParams,
        tracking_scale: f64,
    ) -> Result<Value, Status> {
        let (s, n) = (self.s, self.n);
        self.phase = SolverPhase::Feasibility;
        self.n = window;
        for kn in self.knots.iter_mut().take(n + 1) {
            kn.barrier.rel = Relaxation::default();
        }
        let mut fp = StageParams {
            tracking_scale,
            ..*sp
        };
        // the margins without the bounds' shifts, then the marks they call for
        self.evaluate(&fp, Which::Current);
        self.mark_violations();
        let value = self.revalue(&fp);
        let tolerances = (s.feasibility_tolerance, s.feasibility_tolerance);
        let eps_final = s.feasibility_eps_final.max(s.eps_final);
        let r = self.continuation(&mut fp, value, eps_final, tolerances);
        self.stage += 1;
        self.n = n;
        r
    }

    /// Marks the violated state constraints as elastic (feasibility
    /// phase); marks stay for the rest of the phase so the barrier does not
    /// flip. Reads the margins the last [`evaluate`](Pronto::evaluate) of
    /// the current trajectory kept (a constraint that does not apply is kept
    /// as not applicable, never violated).
    ///
    /// A constraint on the inputs is never elastic: it can always be met,
    /// and an elastic one lets the least violation found lean on an input
    /// beyond its limit, so that the state bounds then moved to that
    /// violation cannot be met with lawful inputs (solver.md §4).
    pub(super) fn mark_violations(&mut self) {
        for kn in self.knots.iter_mut().take(self.n + 1) {
            let b = &mut kn.barrier;
            let constraints = b.current.margins.iter().zip(CONSTRAINTS.iter());
            for (j, (z, info)) in constraints.enumerate() {
                if *z < 0.0 && !info.involves_input {
                    b.rel.mask |= 1 << j;
                }
            }
        }
    }

    /// Whether a state constraint is violated at knot `k`, the end of the
    /// window the last feasibility phase solved on: reads the margins its
    /// last evaluation kept, which took that knot as the terminal one (state
    /// constraints only).
    pub(super) fn violated_at(&self, k: usize) -> bool {
        self.knots
            .get(k)
            .is_some_and(|kn| kn.barrier.current.margins.iter().any(|z| *z < 0.0))
    }

    /// Ends the feasibility phase: each state constraint still violated (the
    /// dynamics cannot avoid it from this initial state) gets its bound moved
    /// out to just beyond its violation; input constraints are never moved
    /// (they can always be met). Elastic mode ends.
    fn shift_bounds(&mut self, window: usize) {
        let p = self.p;
        for kn in self.knots.iter_mut().take(window + 1) {
            let xa: [f64; NX] = kn.plan.x.into();
            let ua: [f64; NU] = kn.plan.u.into();
            let c = scaled(&p.model, &p.limits, &xa, &ua);
            let rel = &mut kn.barrier.rel;
            let items = c.iter().zip(rel.shift.iter_mut()).zip(CONSTRAINTS.iter());
            for (j, ((cj, shift), info)) in items.enumerate() {
                if rel.mask & (1 << j) != 0 && *cj > 0.0 && !info.involves_input {
                    // a margin the next phase's barrier can start from
                    *shift = cj * (1.0 + SHIFT_MARGIN) + 1e-6;
                }
            }
        }
        for kn in self.knots.iter_mut() {
            kn.barrier.rel.mask = 0;
        }
    }
}
