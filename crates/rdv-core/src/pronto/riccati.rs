//! The backward Riccati recursions: the projection's regulator
//! (solver.md §1) and the search direction's sweep (solver.md §3), and the
//! quadratic model of the merit beyond a window that a sweep leaves
//! ([`CostToGo`], solver.md §7).

use super::finite;
use super::workspace::{CostModel, Gain, Knot, Linearisation};
use crate::model::{NU, NX, NXU};
use crate::problem::Problem;
use crate::rk4::{HessXU, Input, JacX, State};
use nalgebra::{SMatrix, SVector};

/// The projection regulator's backward Riccati recursion (solver.md §1):
/// its weights `Q_r dt`, `R_r dt` and the cost-to-go `pm` of the knot after
/// the one it steps through next (the terminal `P_r` at first).
pub(super) struct Regulator {
    q: JacX,
    r: SMatrix<f64, NU, NU>,
    pm: JacX,
}

impl Regulator {
    pub(super) fn new(p: &Problem) -> Self {
        let w = &p.weights;
        Self {
            q: JacX::from_diagonal(&SVector::from(w.q_reg.map(|v| v * p.dt))),
            r: SMatrix::from_diagonal(&SVector::from(w.r_reg.map(|v| v * p.dt))),
            pm: JacX::from_diagonal(&SVector::from(w.p_reg)),
        }
    }

    /// One backward step through knot `kn`'s dynamics: its gain into
    /// `kn.gain`, and its cost-to-go for the next step; `false` (the gain
    /// left as it was) if the step fails.
    #[inline(always)]
    pub(super) fn step(&mut self, kn: &mut Knot) -> bool {
        let (a, b) = (&kn.lin.a, &kn.lin.b);
        let bt_p = b.transpose() * self.pm;
        let Some(chol) = (self.r + bt_p * b).cholesky() else {
            return false;
        };
        let gain = chol.inverse() * (bt_p * a);
        let acl = a - b * gain;
        let next = self.q + a.transpose() * self.pm * acl;
        self.pm = 0.5 * (next + next.transpose());
        if !finite(&self.pm) {
            return false;
        }
        kn.gain = gain;
        true
    }
}

/// One step of the backward Riccati sweep of the search direction
/// (solver.md §3) through a knot with dynamics `lin` and cost model `w`: the
/// cost-to-go `(pm, pv)` (Hessian, gradient) of the next knot becomes this
/// knot's; returns the feedback and feedforward gains, or, where `Q_uu =
/// R_uu + B^T P B` is not positive definite, `Q_uu` and `q_u` (the
/// cost-to-go left as it was).
// the core has no heap to box into, and the gains returned are larger still
#[allow(clippy::result_large_err)]
#[inline(always)]
pub(super) fn riccati_step(
    lin: &Linearisation,
    w: &CostModel,
    pm: &mut JacX,
    pv: &mut State,
) -> Result<(Gain, Input), (SMatrix<f64, NU, NU>, Input)> {
    let (a, b) = (&lin.a, &lin.b);
    let bt_p = b.transpose() * *pm;
    let quu = w.w_uu + bt_p * b;
    let qux = w.w_ux + bt_p * a;
    let qxx = w.w_xx + a.transpose() * *pm * a;
    let qx = w.grad_x + a.transpose() * *pv;
    let qu = w.grad_u + b.transpose() * *pv;
    // the inverse from the Cholesky factor: one inverse serves both gains
    let Some(chol) = quu.cholesky() else {
        return Err((quu, qu));
    };
    let inv = chol.inverse();
    let k_lq = inv * qux;
    let k_ff = inv * qu;
    let p_next = qxx - qux.transpose() * k_lq;
    *pm = 0.5 * (p_next + p_next.transpose());
    *pv = qx - qux.transpose() * k_ff;
    Ok((k_lq, k_ff))
}

/// The merit beyond a window's end as the stored plan's last search
/// direction modelled it (its Riccati sweep's cost-to-go, expanded about the
/// plan's state there): `V(x) = g^T (x - at) + 1/2 (x - at)^T H (x - at)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct CostToGo {
    pub(super) at: State,
    pub(super) gradient: State,
    pub(super) hessian: JacX,
}

impl CostToGo {
    pub(super) fn value(&self, x: &State) -> f64 {
        let d = x - self.at;
        self.gradient.dot(&d) + 0.5 * d.dot(&(self.hessian * d))
    }

    /// Gradient and Hessian over the stacked `(x, u)`, times `scale`.
    pub(super) fn derivatives(&self, x: &State, scale: f64) -> ([f64; NXU], HessXU) {
        let grad = (self.gradient + self.hessian * (x - self.at)) * scale;
        let mut g = [0.0; NXU];
        for (gi, v) in g.iter_mut().zip(grad.iter()) {
            *gi = *v;
        }
        let mut h = HessXU::zeros();
        h.fixed_view_mut::<NX, NX>(0, 0)
            .copy_from(&(self.hessian * scale));
        (g, h)
    }
}
