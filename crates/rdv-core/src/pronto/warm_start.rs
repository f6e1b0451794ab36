//! Warm starts for replanning (solver.md §7): the stored plan projected from
//! the new initial state, resumed at the last barrier stage if feasible,
//! repaired on a window from the start if a disturbance of the initial
//! state made its first seconds infeasible.

use super::merit::Which;
use super::riccati::{riccati_step, CostToGo};
use super::status::Status;
use super::{finite, Pronto, Start};
use crate::initial::initial_inputs;
use crate::problem::{Relaxation, StageParams};
use crate::rk4::Input;

/// Shortest window \[s\] on which a warm start's violations are repaired
/// (see [`Pronto::repair_window`]).
const REPAIR_WINDOW: f64 = 3.0;

impl Pronto<'_, '_, '_> {
    /// A warm start's first trajectory: the stored curve projected onto the
    /// dynamics from the new initial state into the trial arrays, with the
    /// stored regulator where the knots hold one (a shifted plan's: any
    /// finite `K` defines a valid projection, and the plan's saves a
    /// linearisation and a regulator sweep), else, or where that
    /// projection leaves the finite numbers (gains that no longer
    /// stabilise the curve), one along the curve. `false` if that fails.
    pub(super) fn project_stored(&mut self) -> bool {
        let n = self.n;
        // dx keeps the plan's states until the first search direction: a
        // repair expands the cost beyond its window about them
        for kn in self.knots.iter_mut().take(n + 1) {
            kn.step.dx = kn.plan.x;
            kn.step.du = Input::zeros();
        }
        let stored = self.knots.iter().take(n).all(|kn| finite(&kn.gain))
            && self.knots.iter().take(n).any(|kn| kn.gain.amax() > 0.0);
        if stored {
            self.regulator = Some((0, n));
            if self.project_curve(|_, kn| (kn.plan.x, kn.plan.u)) {
                return true;
            }
        }
        self.linearise().is_ok() && self.project_curve(|_, kn| (kn.plan.x, kn.plan.u))
    }

    /// Where a feasible warm start resumes: at the last barrier stage, with
    /// `delta` inside the smallest margin so the barrier starts in its log
    /// branch, and the knots' regulator gains. One that violates
    /// constraints only in its first seconds is repaired first. Otherwise
    /// (or if that fails) the whole continuation runs: resuming at the last
    /// stage from an infeasible start costs more than a cold start, as at
    /// the last stage's small `eps` a violation is cheap until `delta`
    /// shrinks, and then stiff (solver.md §7).
    pub(super) fn resume(&mut self, sp: &mut StageParams) -> Result<Start, Status> {
        let (s, n) = (self.s, self.n);
        let mut margin = self.evaluate(sp, Which::Current).smallest_margin;
        if let Some(window) = self.repair_window().filter(|_| margin <= 0.0) {
            match self.repair(window, sp) {
                Ok(m) => margin = m,
                Err(st @ (Status::IterationLimit | Status::TimeLimit)) => return Err(st),
                Err(_) => {}
            }
        }
        if margin <= 0.0 {
            return Ok(Start::Fresh);
        }
        sp.eps = s.eps_final;
        sp.delta = (0.5 * margin).min(s.delta_initial);
        // the knots' gains projected the warm start (after a repair: the
        // window's last regulator, the plan's beyond it); the last stage
        // keeps them
        self.regulator = Some((self.stage, n));
        Ok(Start::Evaluated)
    }

    /// The window a warm start's violations lie in, if they are local to
    /// its start: one and a half times the steps to the last violated knot,
    /// at least [`REPAIR_WINDOW`], at most a quarter of the horizon (a
    /// violation further on, as a wind change leaves at the end, is not a
    /// transient of the new initial state). Reads the margins the last
    /// [`evaluate`](Pronto::evaluate) of the current trajectory kept.
    pub(super) fn repair_window(&self) -> Option<usize> {
        let n = self.n;
        let last = self
            .knots
            .iter()
            .take(n + 1)
            .rposition(|kn| kn.barrier.current.margins.iter().any(|z| *z <= 0.0))?;
        let shortest = (REPAIR_WINDOW / self.p.dt) as usize;
        let window = (3 * (last + 1) / 2).max(shortest).min(n);
        (window <= n / 4).then_some(window)
    }

    /// Repairs a warm start whose projection violates constraints near its
    /// start: the feasibility phase on `window` at full tracking (the
    /// problem itself there, the violated constraints elastic), then the
    /// rest of the stored curve projected again from the window's new end
    /// (with the stored gains). Returns the smallest margin of the result,
    /// or `-inf` if that projection left the finite numbers: the initial
    /// inputs of model.md §8 are then rolled out from the window's end
    /// instead, so the knots stay a trajectory (a budget may end the solve
    /// there).
    ///
    /// The window ends in the plan's own model of the merit beyond it
    /// ([`Self::plan_cost_to_go`]) where the knots hold one, else in the
    /// problem's terminal cost.
    pub(super) fn repair(&mut self, window: usize, sp: &StageParams) -> Result<f64, Status> {
        let Some(old) = self.knots.get(window).map(|kn| kn.plan.x) else {
            return Ok(f64::NEG_INFINITY);
        };
        self.window_end = self.plan_cost_to_go(window);
        let r = self.window_phase(window, sp, 1.0);
        self.window_end = None;
        for kn in self.knots.iter_mut() {
            kn.barrier.rel = Relaxation::default();
        }
        // also after a budget ended the phase: the result must be a
        // trajectory. The window's trajectory projects onto itself; beyond
        // it the stored curve is the reference (at the window's end, the
        // state it had there)
        let projected = self.project_curve(|k, kn| {
            let x = if k == window { old } else { kn.plan.x };
            (x, kn.plan.u)
        });
        if projected {
            self.accept();
        } else {
            let u0 = initial_inputs(&self.p.model, &self.p.uav0);
            self.roll_from(window, &u0);
        }
        r.map(|_| {
            if projected {
                self.evaluate(sp, Which::Current).smallest_margin
            } else {
                f64::NEG_INFINITY
            }
        })
    }

    /// The merit from knot `from` to the grid's end as the stored plan's
    /// last search direction modelled it: its Riccati sweep (solver.md §3)
    /// run again over the knots' stored linearisation and cost models
    /// (moved with the knots by [`Workspace::shift`](super::Workspace::shift)),
    /// about the plan's states (kept in `dx` by the warm start). `None` if
    /// the knots hold no such model (a cold workspace's zeros) or it is not
    /// finite.
    fn plan_cost_to_go(&self, from: usize) -> Option<CostToGo> {
        let n = self.n;
        let last = self.knots.get(n)?;
        let mut pm = last.model.w_xx;
        let mut pv = last.model.grad_x;
        for kn in self.knots.get(from..n)?.iter().rev() {
            riccati_step(&kn.lin, &kn.model, &mut pm, &mut pv).ok()?;
        }
        let at = self.knots.get(from)?.step.dx;
        (finite(&pm) && finite(&pv) && finite(&at)).then_some(CostToGo {
            at,
            gradient: pv,
            hessian: pm,
        })
    }
}
