//! A step along negative curvature (solver.md §5): where the last stage's
//! line search finds no decrease, the full-curvature sweep is tried; if it
//! loses positive definiteness at a knot, the trajectory is a saddle of
//! the stage's model (the family's weaving descents, docs/envelope.md),
//! and an input change along the lowest eigenvector of `Q_uu` there, the
//! later knots following with the sweep's gains, lowers the merit where
//! Gauss-Newton's convex model sees no way down.

use super::continuation::Iterated;
use super::direction::Direction;
use super::duals::BarrierCurvature;
use super::merit::{Value, Which};
use super::settings::Curvature;
use super::Pronto;
use crate::model::NU;
use crate::problem::StageParams;
use crate::rk4::{Input, State};
use nalgebra::{SMatrix, SymmetricEigen};

/// Steps along negative curvature a solve may take.
pub(super) const MAX_STEPS: usize = 5;

/// Step lengths tried: the first, the growth factor and the largest.
const FIRST_LENGTH: f64 = 1e-3;
const LENGTH_FACTOR: f64 = 4.0;
const LARGEST_LENGTH: f64 = 1e3;

/// Where a full-curvature sweep lost positive definiteness: the knot, its
/// `Q_uu = R_uu + B^T P B` and `q_u = r_u + B^T p` (solver.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct NegativeCurvature {
    pub(super) knot: usize,
    pub(super) quu: SMatrix<f64, NU, NU>,
    pub(super) qu: Input,
}

/// The unit eigenvector of the symmetric `quu`'s lowest eigenvalue, if that
/// eigenvalue is negative, turned so that `qu` does not point up it;
/// `None` for a non-finite matrix or an eigen-solve that does not converge
/// in a bounded number of iterations.
pub(super) fn descent_eigenvector(nc: &NegativeCurvature) -> Option<Input> {
    if !nc.quu.iter().chain(nc.qu.iter()).all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::try_new(nc.quu, f64::EPSILON, 1000)?;
    let (i, lowest) = eig
        .eigenvalues
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if lowest >= 0.0 {
        return None;
    }
    let v: Input = eig.eigenvectors.column(i).into_owned();
    Some(if nc.qu.dot(&v) > 0.0 { -v } else { v })
}

impl Pronto<'_, '_, '_> {
    /// After the last stage's line search found no decrease: a step along
    /// negative curvature if the full-curvature sweep shows one and it
    /// lowers the merit (at most [`MAX_STEPS`] a solve), recorded as an
    /// iteration; `None` if there is none, and the stage has stalled.
    pub(super) fn negative_curvature_step(
        &mut self,
        sp: &StageParams,
        value: &mut Value,
    ) -> Option<Iterated> {
        if self.negative_steps >= MAX_STEPS {
            return None;
        }
        let decrement = self.decrement;
        let Direction::NotPositiveDefinite(nc) =
            self.direction(sp, Curvature::Full, BarrierCurvature::Primal)
        else {
            return None;
        };
        let v = descent_eigenvector(&nc)?;
        self.set_negative_direction(nc.knot, &v);
        let length = self.best_length(sp, value.merit)?;
        if !self.project(length) {
            return None;
        }
        *value = self.evaluate(sp, Which::Trial);
        self.accept();
        self.reset_duals(sp);
        self.negative_steps += 1;
        self.record(sp, value, decrement, length, Curvature::Full);
        Some(Iterated::Continue)
    }

    /// The knots' direction: no change before knot `k0`, the input change
    /// `v` at it, and after it the state change it causes with the inputs
    /// following through the sweep's gains `-K dx`.
    fn set_negative_direction(&mut self, k0: usize, v: &Input) {
        let n = self.n;
        let mut z = State::zeros();
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let du = if k < k0 || k == n {
                Input::zeros()
            } else if k == k0 {
                *v
            } else {
                -(kn.step.k_lq * z)
            };
            kn.step.dx = z;
            kn.step.du = du;
            if k >= k0 && k < n {
                z = kn.lin.a * z + kn.lin.b * du;
            }
        }
    }

    /// The step length, of `FIRST_LENGTH * LENGTH_FACTOR^m` up to
    /// `LARGEST_LENGTH`, whose projected trial has the lowest merit below
    /// `merit`, growing until the merit stops falling.
    fn best_length(&mut self, sp: &StageParams, merit: f64) -> Option<f64> {
        let (mut best, mut lowest) = (None, merit);
        let mut length = FIRST_LENGTH;
        while length <= LARGEST_LENGTH {
            let trial = self
                .project(length)
                .then(|| self.evaluate(sp, Which::Trial).merit);
            match trial {
                Some(m) if m.is_finite() && m < lowest => {
                    best = Some(length);
                    lowest = m;
                }
                _ if best.is_some() => break,
                _ => {}
            }
            length *= LENGTH_FACTOR;
        }
        best
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::expect_used)]
mod tests {
    use super::{descent_eigenvector, NegativeCurvature};
    use crate::rk4::Input;
    use nalgebra::SMatrix;

    fn case(diag: [f64; 4], qu: [f64; 4]) -> NegativeCurvature {
        NegativeCurvature {
            knot: 0,
            quu: SMatrix::from_diagonal(&Input::from(diag)),
            qu: Input::from(qu),
        }
    }

    #[test]
    fn the_descent_eigenvector_is_the_lowest_and_never_points_up_the_gradient() {
        let v = descent_eigenvector(&case([2.0, -3.0, 1.0, -1.0], [0.0, 0.5, 0.0, 0.0]));
        let v = v.expect("a negative eigenvalue");
        assert!((v[1].abs() - 1.0).abs() < 1e-12, "{v:?}");
        assert!(v[1] < 0.0, "turned against q_u: {v:?}");
        // positive definite, or not finite: none
        assert!(descent_eigenvector(&case([1.0, 2.0, 3.0, 4.0], [1.0; 4])).is_none());
        assert!(descent_eigenvector(&case([f64::NAN, -1.0, 1.0, 1.0], [0.0; 4])).is_none());
    }
}
