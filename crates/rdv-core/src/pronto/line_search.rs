//! The projection operator (solver.md §1) and the Armijo line search on
//! the projected merit (solver.md §2).

use super::merit::{Value, Which};
use super::workspace::Knot;
use super::{finite, Pronto};
use crate::problem::StageParams;
use crate::rk4::{step, Input, State};

impl Pronto<'_, '_, '_> {
    /// Armijo backtracking on `g(gamma) = h(P(xi + gamma zeta))` from the
    /// current merit `merit` along a direction with `Dh zeta = dh`
    /// (solver.md §2): the accepted step length and the trial's value, with
    /// the trial in the knots' trial arrays; `None` if no step decreases
    /// the merit enough.
    pub(super) fn line_search(
        &mut self,
        sp: &StageParams,
        merit: f64,
        dh: f64,
    ) -> Option<(f64, Value)> {
        let s = self.s;
        let mut gamma = 1.0;
        for _ in 0..=s.max_backtracks {
            if self.project(gamma) {
                let trial = self.evaluate(sp, Which::Trial);
                if trial.merit.is_finite() && trial.merit <= merit + s.armijo_c * gamma * dh {
                    return Some((gamma, trial));
                }
            }
            gamma *= s.armijo_beta;
        }
        None
    }

    /// The projection `P(x + gamma dx, u + gamma du)` into the trial arrays
    /// (solver.md §1); `false` if it leaves the finite numbers.
    pub(super) fn project(&mut self, gamma: f64) -> bool {
        self.project_curve(|_, kn| {
            let (plan, d) = (&kn.plan, &kn.step);
            (plan.x + d.dx * gamma, plan.u + d.du * gamma)
        })
    }

    /// The projection `P(alpha, mu)` (solver.md §1) of the curve
    /// `curve(k, knot) = (alpha_k, mu_k)` into the trial arrays, with the
    /// regulator gains the knots hold; `false` if it leaves the finite
    /// numbers.
    pub(super) fn project_curve(&mut self, curve: impl Fn(usize, &Knot) -> (State, Input)) -> bool {
        let (p, n) = (self.p, self.n);
        let mut x = p.x0;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            kn.trial.x = x;
            if k == n {
                kn.trial.u = kn.plan.u;
                break;
            }
            let (alpha, mu) = curve(k, kn);
            let u = mu - kn.gain * (x - alpha);
            kn.trial.u = u;
            x = step(&p.model, &x, &u, p.dt);
            if !finite(&x) {
                return false;
            }
        }
        true
    }

    /// Makes the trial trajectory (last evaluated) the current one.
    pub(super) fn accept(&mut self) {
        self.linearised = None;
        for kn in self.knots.iter_mut().take(self.n + 1) {
            kn.plan = kn.trial;
            kn.barrier.current = kn.barrier.trial;
        }
    }
}
