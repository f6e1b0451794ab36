//! The solver's memory: one [`Knot`] per knot of the grid and room for the
//! iteration log, all provided by the caller ([`Workspace`]).
//!
//! A knot is a set of `Copy` parts (the trajectory, the trial of the line
//! search, the linearisation, the cost model, the direction, the barrier's
//! bookkeeping), so that replanning's [`Workspace::shift`] moves whole knots.

use super::record::IterationRecord;
use crate::constraints::NC;
use crate::model::{Model, NU, NX};
use crate::problem::Relaxation;
use crate::rk4::{Input, JacU, JacX, State};
use crate::wind::Wind;
use nalgebra::SMatrix;

/// A `4 x 9` gain (inputs from states).
pub type Gain = SMatrix<f64, NU, NX>;

/// A state and an input at one knot (solver.md §1: a point of a curve).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    /// State, in the order of model.md §4.
    pub x: State,
    /// Input, in the order of model.md §4 (unused at the last knot).
    pub u: Input,
}

/// The dynamics' linearisation `A = dF/dx`, `B = dF/du` at a knot (solver.md §1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Linearisation {
    pub(crate) a: JacX,
    pub(crate) b: JacU,
}

/// A knot's quadratic model of its cost for the search direction
/// (solver.md §3): the gradient and the Hessian blocks of `W`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct CostModel {
    pub(crate) grad_x: State,
    pub(crate) grad_u: Input,
    pub(crate) w_xx: JacX,
    pub(crate) w_ux: Gain,
    pub(crate) w_uu: SMatrix<f64, NU, NU>,
}

/// The search direction at a knot, `(dx, du)`, and the gains of the
/// direction's Riccati sweep that produced it (solver.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Step {
    pub(crate) dx: State,
    pub(crate) du: Input,
    pub(crate) k_lq: Gain,
    pub(crate) k_ff: Input,
}

/// What an evaluation of a trajectory kept at a knot: its tracking cost
/// and margins (infinite where a constraint does not apply).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Evaluation {
    pub(crate) cost: f64,
    pub(crate) margins: [f64; NC],
}

impl Default for Evaluation {
    fn default() -> Self {
        Self {
            cost: 0.0,
            margins: [f64::INFINITY; NC],
        }
    }
}

/// The barrier's bookkeeping at a knot: how its constraints are relaxed,
/// their multiplier estimates, and the evaluations of the current and the
/// trial trajectory (solver.md §2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Barrier {
    pub(crate) rel: Relaxation,
    pub(crate) duals: [f64; NC],
    pub(crate) current: Evaluation,
    pub(crate) trial: Evaluation,
}

/// Per-knot solver memory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Knot {
    /// The current trajectory at this knot: after a solve, the plan.
    pub plan: Point,
    /// The line search's trial trajectory.
    pub(crate) trial: Point,
    /// The desired curve (model.md §7).
    pub(crate) desired: Point,
    /// The projection's regulator gain `K` (solver.md §1).
    pub(crate) gain: Gain,
    pub(crate) lin: Linearisation,
    pub(crate) model: CostModel,
    pub(crate) step: Step,
    pub(crate) barrier: Barrier,
}

impl Knot {
    /// The projection's regulator gain `K` at this knot (solver.md §1): the
    /// onboard loop's feedback `u = u_plan + K (x_plan - x)` (solver.md §8).
    pub fn gain(&self) -> &Gain {
        &self.gain
    }
}

/// All memory the solver uses, provided by the caller: one [`Knot`] per
/// knot (`N + 1`) and room for the iteration log.
#[derive(Debug)]
pub struct Workspace<'a> {
    pub(super) knots: &'a mut [Knot],
    pub(super) log: &'a mut [IterationRecord],
    pub(super) log_len: usize,
    pub(super) used: usize,
}

impl<'a> Workspace<'a> {
    /// A workspace over caller memory: `knots` needs at least
    /// `problem.knots()` entries; the log keeps the first `log.len()` iterations.
    pub fn new(knots: &'a mut [Knot], log: &'a mut [IterationRecord]) -> Self {
        Self {
            knots,
            log,
            log_len: 0,
            used: 0,
        }
    }

    /// Bytes of solver memory per knot.
    pub const fn bytes_per_knot() -> usize {
        core::mem::size_of::<Knot>()
    }

    /// The knots of the last solve (`N + 1` of them).
    pub fn knots(&self) -> &[Knot] {
        self.knots.get(..self.used).unwrap_or(&[])
    }

    /// Mutable knots (all of the caller's memory), e.g. to seed a warm start.
    pub fn knots_mut(&mut self) -> &mut [Knot] {
        self.knots
    }

    /// The logged iterations of the last solve.
    pub fn log(&self) -> &[IterationRecord] {
        self.log.get(..self.log_len).unwrap_or(&[])
    }

    /// Shifts the stored plan `shift` knots earlier in time (for
    /// receding-horizon replanning), holding the last knot: each knot moves
    /// whole, its trajectory, regulator gains, and the linearisation and
    /// cost derivatives of the plan's last search direction (a warm start's
    /// repair models the merit beyond its window with them).
    pub fn shift(&mut self, shift: usize) {
        let n = self.knots.len();
        if shift == 0 || n == 0 {
            return;
        }
        for k in 0..n {
            let src = (k + shift).min(n - 1);
            if let Some(&kn) = self.knots.get(src) {
                if let Some(dst) = self.knots.get_mut(k) {
                    *dst = kn;
                }
            }
        }
    }

    /// Adapts the stored inputs, planned under `planned`'s wind, to `wind`
    /// (replanning after the wind estimate changed): each knot's inputs are
    /// [`Model::retrim`]med at its state, so the stored trajectory needs the
    /// same lift and thrust less drag as planned. Without it the warm
    /// start's projection under the new wind follows the plan with the old
    /// inputs, and the changed lift and drag carry it over constraints,
    /// which costs the whole barrier continuation (solver.md §7).
    pub fn retrim(&mut self, planned: &Model, wind: &Wind) {
        for kn in self.knots.iter_mut() {
            kn.plan.u = Input::from(planned.retrim(wind, &kn.plan.x.into(), &kn.plan.u.into()));
        }
    }
}
