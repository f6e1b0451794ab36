//! Multiplier estimates for the barrier's primal-dual curvature
//! (solver.md §3): in a stage whose steps are cut, the search direction
//! takes a log-branch margin's curvature as `lambda / z` with these
//! multipliers instead of the primal `eps / z^2`. The gradient, the merit
//! and so the fixed points stay the primal barrier's.

use super::Pronto;
use crate::constraints::CONSTRAINTS;
use crate::problem::StageParams;

/// How far (factor) a multiplier estimate may stray from its primal value `eps / z`.
const DUAL_BAND: f64 = 1e3;

/// Which curvature the search direction gives the barrier's log branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum BarrierCurvature {
    /// `eps / z^2`, the barrier's own.
    Primal,
    /// `lambda / z` with the knots' multiplier estimates.
    PrimalDual,
}

impl Pronto<'_, '_, '_> {
    /// Multiplier estimates at their primal values `-eps beta'(z)` (`eps / z`
    /// in the log branch) on the current trajectory. After `eps` shrinks,
    /// the primal curvature is `eps' / eps` times too soft on the active
    /// constraints and Newton's step overshoots them, to be cut back by the
    /// line search for many iterations; the multipliers remember the
    /// curvature. Reads the margins the last
    /// [`evaluate`](Pronto::evaluate) of the current trajectory kept.
    pub(super) fn reset_duals(&mut self, sp: &StageParams) {
        let n = self.n;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let kind = super::knot_kind(k, n);
            let b = &mut kn.barrier;
            let items = b
                .current
                .margins
                .iter()
                .zip(b.duals.iter_mut())
                .zip(CONSTRAINTS.iter());
            for (j, ((z, l), info)) in items.enumerate() {
                *l = if kind.applies(info.involves_input) {
                    -sp.slopes(j, b.rel.mask, *z).0
                } else {
                    0.0
                };
            }
        }
    }

    /// Primal-dual update of the multipliers for the step `gamma` from the
    /// current to the trial trajectory (before [`accept`](Pronto::accept)):
    /// Newton on `lambda z = eps` along the margins' actual change, kept
    /// within a factor [`DUAL_BAND`] of `eps / z`; primal in the relaxed
    /// branch and for elastic constraints. Reads the margins the
    /// evaluations of the current and the trial trajectory kept.
    pub(super) fn update_duals(&mut self, sp: &StageParams, gamma: f64) {
        let n = self.n;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let kind = super::knot_kind(k, n);
            let b = &mut kn.barrier;
            let items = b
                .current
                .margins
                .iter()
                .zip(b.trial.margins.iter())
                .zip(b.duals.iter_mut())
                .zip(CONSTRAINTS.iter());
            for (j, (((z0, z1), l), info)) in items.enumerate() {
                if !kind.applies(info.involves_input) {
                    *l = 0.0;
                    continue;
                }
                let elastic = b.rel.mask & (1 << j) != 0;
                if elastic || *z0 <= sp.delta || *z1 <= sp.delta {
                    *l = -sp.slopes(j, b.rel.mask, *z1).0;
                } else {
                    let lam = *l + gamma * (sp.eps / z0 - *l) - *l * (z1 - z0) / z0;
                    *l = lam.clamp(sp.eps / (DUAL_BAND * z1), DUAL_BAND * sp.eps / z1);
                }
            }
        }
    }
}
