//! The merit a barrier stage minimises (solver.md §2): the tracking cost,
//! scaled, plus the barrier terms, evaluated over a trajectory with the
//! margins kept in the knots for the multipliers and the stage's end.

use super::workspace::Evaluation;
use super::Pronto;
use crate::constraints::NC;
use crate::model::{NU, NX};
use crate::problem::{KnotKind, StageParams};

/// How a knot stores a margin that does not apply to it (it changes
/// neither the worst violation nor the smallest margin).
pub(super) const NOT_APPLICABLE: f64 = f64::INFINITY;

/// Which of the knots' trajectories an evaluation reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Which {
    /// The current trajectory (`plan`).
    Current,
    /// The line search's trial.
    Trial,
}

/// Objective and merit of a continuation stage.
#[derive(Clone, Copy, Debug)]
pub(super) struct Value {
    /// Objective of model.md §6 (unscaled tracking).
    pub(super) cost: f64,
    /// Barrier terms.
    pub(super) barrier: f64,
    /// What the stage minimises: scaled tracking plus barrier.
    pub(super) merit: f64,
    /// Worst scaled constraint value (largest `-z`) over the applicable knots.
    pub(super) worst_violation: f64,
    /// Smallest margin over the constraints not in elastic mode.
    pub(super) smallest_margin: f64,
}

/// The sums over the knots that make a [`Value`].
struct Totals {
    cost: f64,
    barrier: f64,
    worst: f64,
    least: f64,
}

impl Default for Totals {
    fn default() -> Self {
        Self {
            cost: 0.0,
            barrier: 0.0,
            worst: f64::NEG_INFINITY,
            least: f64::INFINITY,
        }
    }
}

impl Totals {
    /// Adds a knot's tracking cost, barrier and stored margins (elastic
    /// where `mask` has the constraint's bit).
    fn add(&mut self, cost: f64, barrier: f64, margins: &[f64; NC], mask: u32) {
        self.cost += cost;
        self.barrier += barrier;
        for (j, z) in margins.iter().enumerate() {
            self.worst = self.worst.max(-z);
            if mask & (1 << j) == 0 {
                self.least = self.least.min(*z);
            }
        }
    }

    /// The totals as the value of a stage with parameters `sp`.
    fn value(&self, sp: &StageParams) -> Value {
        Value {
            cost: self.cost,
            barrier: self.barrier,
            merit: sp.tracking_scale * self.cost + self.barrier,
            worst_violation: self.worst,
            smallest_margin: self.least,
        }
    }
}

impl Pronto<'_, '_, '_> {
    /// Objective, barrier and merit of the trial or the current trajectory,
    /// whose tracking costs and margins it keeps in the knots (for the
    /// multipliers and the stage's end).
    pub(super) fn evaluate(&mut self, sp: &StageParams, which: Which) -> Value {
        let (p, n, kappa) = (self.p, self.n, self.s.kappa);
        let window_end = self.window_end;
        // on the calling thread, summed as it goes: a knot's evaluation is
        // cheaper than handing it to a worker (solver.md §6)
        let mut totals = Totals::default();
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let point = match which {
                Which::Current => kn.plan,
                Which::Trial => kn.trial,
            };
            let kind = super::knot_kind(k, n);
            let xa: [f64; NX] = point.x.into();
            let ua: [f64; NU] = point.u.into();
            let cost = match window_end.filter(|_| kind == KnotKind::Terminal) {
                Some(v) => v.value(&point.x),
                None => p.tracking(kind, &xa, &ua, &kn.desired.x, &kn.desired.u),
            };
            let m = p.margins(kind, &xa, &ua, kappa, &kn.barrier.rel.shift);
            let barrier = p.barrier_of(&m, sp, &kn.barrier.rel);
            let kept: &mut Evaluation = match which {
                Which::Current => &mut kn.barrier.current,
                Which::Trial => &mut kn.barrier.trial,
            };
            kept.cost = cost;
            for (z, slot) in m.iter().zip(kept.margins.iter_mut()) {
                *slot = z.unwrap_or(NOT_APPLICABLE);
            }
            totals.add(cost, barrier, &kept.margins, kn.barrier.rel.mask);
        }
        totals.value(sp)
    }

    /// [`Self::evaluate`] of the current trajectory from the margins and
    /// costs its last evaluation kept, for stage parameters or elastic
    /// marks that changed since (the margins depend on neither, only on the
    /// trajectory and the bounds' shifts): the same value to the bit,
    /// without the constraints and the tracking cost.
    pub(super) fn revalue(&self, sp: &StageParams) -> Value {
        let (p, n) = (self.p, self.n);
        let mut totals = Totals::default();
        for kn in self.knots.iter().take(n + 1) {
            let kept = &kn.barrier.current;
            let m = kept.margins.map(|z| (z != NOT_APPLICABLE).then_some(z));
            let barrier = p.barrier_of(&m, sp, &kn.barrier.rel);
            totals.add(kept.cost, barrier, &kept.margins, kn.barrier.rel.mask);
        }
        totals.value(sp)
    }
}
