//! The search direction (solver.md §3): the dynamics' Jacobians and each
//! knot's cost model in one pass over the knots (on any threads), the
//! projection's regulator and the direction's Riccati sweep behind it (on
//! the calling thread), then the forward pass; with the fallback to a
//! first-order direction where a second-order one fails.

use super::continuation::SecondOrderPolicy;
use super::duals::BarrierCurvature;
use super::negative_curvature::NegativeCurvature;
use super::riccati::{riccati_step, CostToGo, Regulator};
use super::settings::Curvature;
use super::status::{FailureSite, Status};
use super::workspace::{CostModel, Knot};
use super::{finite, knot_kind, Pronto};
use crate::model::{NU, NX};
use crate::problem::{KnotKind, Problem, StageParams};
use crate::rk4::{step_hessian, step_jacobian, Input, JacX, State};
use core::sync::atomic::{AtomicBool, Ordering};

/// What computing a direction gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Direction {
    /// A direction, with the merit's directional derivative `Dh zeta`.
    Found {
        /// `Dh zeta`: minus the Newton decrement.
        dh: f64,
    },
    /// `R_uu + B^T P B` was not positive definite: where the sweep met it.
    NotPositiveDefinite(NegativeCurvature),
    /// A non-finite cost-to-go at this knot.
    Failed(usize),
    /// The dynamics' Jacobians or the regulator failed at this knot.
    Linearisation(usize),
}

/// The Jacobians `A = dF/dx`, `B = dF/du` of knot `kn`'s step into the knot,
/// setting `bad` if they are not finite: checked where computed, as a scan
/// on the calling thread afterwards would read the worker's Jacobians from
/// its cache (solver.md §6).
fn linearise_at(p: &Problem, kn: &mut Knot, bad: &AtomicBool) {
    let (_, a, b) = step_jacobian(&p.model, &kn.plan.x, &kn.plan.u, p.dt);
    kn.lin.a = a;
    kn.lin.b = b;
    if !(finite(&a) && finite(&b)) {
        bad.store(true, Ordering::Relaxed);
    }
}

/// What each knot's work of a direction computes, and with what.
struct KnotModels<'a> {
    p: &'a Problem,
    n: usize,
    sp: StageParams,
    window_end: Option<CostToGo>,
    barrier: BarrierCurvature,
    first_order: bool,
    jacobians: bool,
}

impl KnotModels<'_> {
    /// Knot `k`'s Jacobians (if stale) and cost model: gradient and Hessian
    /// of its scaled tracking cost (or, at a window's end, of the plan's
    /// model of the merit beyond it) plus the barrier.
    fn work(&self, k: usize, kn: &mut Knot, bad: &AtomicBool) {
        let (p, sp) = (self.p, &self.sp);
        let kind = knot_kind(k, self.n);
        if self.jacobians && kind != KnotKind::Terminal {
            linearise_at(p, kn, bad);
        }
        let u = if kind == KnotKind::Terminal {
            Input::zeros()
        } else {
            kn.plan.u
        };
        let b = &kn.barrier;
        let duals = (self.barrier == BarrierCurvature::PrimalDual).then_some(&b.duals);
        let x = &kn.plan.x;
        let (g, h) = match self.window_end.filter(|_| kind == KnotKind::Terminal) {
            Some(v) => {
                let (mut g, mut h) = v.derivatives(x, sp.tracking_scale);
                let fo = self.first_order;
                p.add_barrier_derivatives(kind, x, &u, sp, &b.rel, duals, fo, &mut g, &mut h);
                (g, h)
            }
            None => {
                let d = &kn.desired;
                p.cost_derivatives(kind, x, &u, &d.x, &d.u, sp, &b.rel, duals, self.first_order)
            }
        };
        kn.model = CostModel {
            grad_x: State::from_fn(|i, _| g.get(i).copied().unwrap_or(0.0)),
            grad_u: Input::from_fn(|i, _| g.get(NX + i).copied().unwrap_or(0.0)),
            w_xx: h.fixed_view::<NX, NX>(0, 0).into_owned(),
            w_ux: h.fixed_view::<NU, NX>(NX, 0).into_owned(),
            w_uu: h.fixed_view::<NU, NU>(NX, NX).into_owned(),
        };
    }
}

/// The backward sweep of a direction: the regulator (at a stage's first
/// linearisation) and the direction's Riccati step at each knot, from the
/// last down, with the closed-loop costate where the RK4 Hessian needs it.
struct Sweep<'a> {
    p: &'a Problem,
    n: usize,
    curvature: Curvature,
    regulate: bool,
    jacobians: bool,
    bad: &'a AtomicBool,
    reg: Regulator,
    pm: JacX,
    pv: State,
    lambda: State,
    failure: Option<Direction>,
    /// The last knot swept: a caller's environment that ends the sweep
    /// early is a failure, not a direction.
    swept: usize,
}

impl Sweep<'_> {
    /// One step at knot `k`; `false` ends the sweep.
    fn step(&mut self, k: usize, kn: &mut Knot) -> bool {
        self.swept = k;
        if k >= self.n {
            self.pm = kn.model.w_xx;
            self.pv = kn.model.grad_x;
            self.lambda = kn.model.grad_x;
            return true;
        }
        if self.bad.load(Ordering::Relaxed) {
            return false;
        }
        if self.regulate && !self.reg.step(kn) {
            self.failure = Some(Direction::Linearisation(k));
            return false;
        }
        if self.failure.is_some() {
            // the linearisation and regulator are still completed, for
            // the first-order direction that follows a failed one
            return true;
        }
        // W_k: Hessian of l plus the projection's second-order term (solver.md §3)
        let mut w = kn.model;
        if self.curvature == Curvature::Full {
            let (p, plan) = (self.p, &kn.plan);
            let (_, _, _, hf) = step_hessian(&p.model, &plan.x, &plan.u, p.dt, &self.lambda);
            w.w_xx += hf.fixed_view::<NX, NX>(0, 0);
            w.w_ux += hf.fixed_view::<NU, NX>(NX, 0);
            w.w_uu += hf.fixed_view::<NU, NU>(NX, NX);
        }
        let (k_lq, k_ff) = match riccati_step(&kn.lin, &w, &mut self.pm, &mut self.pv) {
            Ok(gains) => gains,
            Err((quu, qu)) => {
                let nc = NegativeCurvature { knot: k, quu, qu };
                self.failure = Some(Direction::NotPositiveDefinite(nc));
                return self.jacobians;
            }
        };
        // closed-loop costate of the projection (solver.md §3), which only
        // the RK4 Hessian term weights: (A - B K)^T lambda + gx - K^T gu
        // without forming A - B K
        if self.curvature == Curvature::Full {
            let (a, b, l) = (&kn.lin.a, &kn.lin.b, self.lambda);
            self.lambda = a.transpose() * l + kn.model.grad_x
                - kn.gain.transpose() * (b.transpose() * l + kn.model.grad_u);
        }
        if !(finite(&self.lambda) && finite(&self.pv) && finite(&self.pm)) {
            self.failure = Some(Direction::Failed(k));
            return self.jacobians;
        }
        kn.step.k_lq = k_lq;
        kn.step.k_ff = k_ff;
        true
    }
}

impl Pronto<'_, '_, '_> {
    /// Linearises the dynamics along the current trajectory and computes the
    /// regulator `K` of the projection operator along it (solver.md §1),
    /// apart from a search direction (which does both itself, see
    /// [`Self::direction`]): a warm start without stored gains projects
    /// with these. `Err(k)`: they failed at knot `k`.
    pub(super) fn linearise(&mut self) -> Result<(), usize> {
        let (p, n) = (self.p, self.n);
        let bad_jacobian = AtomicBool::new(false);
        let mut reg = Regulator::new(p);
        let mut failed = None;
        let mut swept = n + 1;
        let knots = self.knots.get_mut(..=n).unwrap_or(&mut []);
        self.env.for_each_knot(
            knots,
            &|k, kn| {
                if k < n {
                    linearise_at(p, kn, &bad_jacobian);
                }
            },
            &mut |k, kn| {
                swept = k;
                if k >= n {
                    return true;
                }
                if bad_jacobian.load(Ordering::Relaxed) || !reg.step(kn) {
                    failed = Some(k);
                    return false;
                }
                true
            },
        );
        if bad_jacobian.load(Ordering::Relaxed) {
            return Err(self.first_bad_jacobian());
        }
        if let Some(k) = failed.or((swept != 0).then_some(swept)) {
            return Err(k);
        }
        self.linearised = Some(n);
        self.regulator = Some((self.stage, n));
        Ok(())
    }

    /// The first knot whose Jacobians are not finite (a pass that found
    /// one may have stopped before computing every knot's).
    fn first_bad_jacobian(&self) -> usize {
        let (p, n) = (self.p, self.n);
        let bad = self.knots.iter().take(n).position(|kn| {
            let (_, a, b) = step_jacobian(&p.model, &kn.plan.x, &kn.plan.u, p.dt);
            !(finite(&a) && finite(&b))
        });
        bad.unwrap_or(0)
    }

    /// A search direction with the policy's curvature, falling back to a
    /// first-order one where a second-order direction is not positive
    /// definite or points uphill (solver.md §3). Returns `Dh zeta` and the
    /// curvature the direction has.
    pub(super) fn search_direction(
        &mut self,
        sp: &StageParams,
        policy: &mut SecondOrderPolicy,
    ) -> Result<(f64, Curvature), Status> {
        let mut curvature = policy.curvature(self.iteration);
        let barrier = policy.barrier();
        let mut dir = self.direction(sp, curvature, barrier);
        let uphill = matches!(dir, Direction::Found { dh } if dh >= 0.0);
        if curvature != Curvature::None
            && (uphill || matches!(dir, Direction::NotPositiveDefinite(_)))
        {
            curvature = Curvature::None;
            policy.fell_back();
            dir = self.direction(sp, curvature, barrier);
        }
        let failure = |site, knot| Status::NumericalFailure { site, knot };
        match dir {
            Direction::Found { dh } => Ok((dh, curvature)),
            Direction::NotPositiveDefinite(_) => Err(failure(FailureSite::Direction, 0)),
            Direction::Failed(k) => Err(failure(FailureSite::Direction, k)),
            Direction::Linearisation(k) => Err(failure(FailureSite::Linearisation, k)),
        }
    }

    /// Search direction by the backward Riccati sweep and forward pass
    /// (solver.md §3) with the second derivatives `curvature` names.
    /// Linearises the dynamics along the current trajectory first unless
    /// that is done, and at the first linearisation of a stage computes the
    /// projection's regulator `K` along it (solver.md §1): any stabilising
    /// `K` defines a valid projection with the same fixed points, and
    /// recomputing it once per stage halves the linearisation. The knots'
    /// Jacobians and cost derivatives are computed in one pass and the
    /// sweeps run behind it ([`Environment::for_each_knot`](super::Environment::for_each_knot)).
    pub(super) fn direction(
        &mut self,
        sp: &StageParams,
        curvature: Curvature,
        barrier: BarrierCurvature,
    ) -> Direction {
        let (p, n) = (self.p, self.n);
        let jacobians = self.linearised != Some(n);
        let regulate = jacobians && self.regulator != Some((self.stage, n));
        let bad = AtomicBool::new(false);
        let models = KnotModels {
            p,
            n,
            sp: *sp,
            window_end: self.window_end,
            barrier,
            first_order: curvature == Curvature::None,
            jacobians,
        };
        let mut sweep = Sweep {
            p,
            n,
            curvature,
            regulate,
            jacobians,
            bad: &bad,
            reg: Regulator::new(p),
            pm: JacX::zeros(),
            pv: State::zeros(),
            lambda: State::zeros(),
            failure: None,
            swept: n + 1,
        };
        let knots = self.knots.get_mut(..=n).unwrap_or(&mut []);
        self.env
            .for_each_knot(knots, &|k, kn| models.work(k, kn, &bad), &mut |k, kn| {
                sweep.step(k, kn)
            });
        if bad.load(Ordering::Relaxed) {
            return Direction::Linearisation(self.first_bad_jacobian());
        }
        if let Some(Direction::Linearisation(k)) = sweep.failure {
            return Direction::Linearisation(k);
        }
        if sweep.swept == 0 {
            if jacobians {
                self.linearised = Some(n);
            }
            if regulate {
                self.regulator = Some((self.stage, n));
            }
        }
        match sweep.failure {
            Some(f) => f,
            None if sweep.swept != 0 => Direction::Failed(sweep.swept),
            None => self.forward_pass(),
        }
    }

    /// The direction's forward pass from `dx_0 = 0` through the sweep's
    /// gains, and the merit's directional derivative `Dh zeta` along it.
    fn forward_pass(&mut self) -> Direction {
        let n = self.n;
        let mut z = State::zeros();
        let mut dh = 0.0;
        for kn in self.knots.iter_mut().take(n) {
            let v = -(kn.step.k_lq * z) - kn.step.k_ff;
            kn.step.dx = z;
            kn.step.du = v;
            dh += kn.model.grad_x.dot(&z) + kn.model.grad_u.dot(&v);
            z = kn.lin.a * z + kn.lin.b * v;
        }
        if let Some(kn) = self.knots.get_mut(n) {
            kn.step.dx = z;
            kn.step.du = Input::zeros();
            dh += kn.model.grad_x.dot(&z);
        }
        if dh.is_finite() {
            Direction::Found { dh }
        } else {
            Direction::Failed(0)
        }
    }
}
