//! What a trajectory achieved: rendezvous time and errors (model.md §7), and the
//! constraint report (which constraints are violated or active, where and by
//! how much, in physical units).
#![deny(clippy::indexing_slicing)]

use crate::constraints::{physical_violation, scaled, CONSTRAINTS, NC};
use crate::model::{state, NU, NX};
use crate::problem::Problem;
use crate::pronto::Knot;

/// Height error above which the UAV counts as landed \[m\] (model.md §7: `e_z >= -0.1 m`).
pub const RENDEZVOUS_HEIGHT: f64 = -0.1;

/// Scaled distance to a bound within which a constraint counts as active.
pub const ACTIVE_THRESHOLD: f64 = 1e-3;

/// The rendezvous (model.md §7): first time after `t_m` with `e_z >= -0.1 m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rendezvous {
    /// Time since `t_m` \[s\].
    pub time: f64,
    /// Longitudinal error `e_x` at that instant \[m\].
    pub e_x: f64,
    /// Lateral error `e_y` \[m\].
    pub e_y: f64,
    /// Course error `e_chi` \[rad\].
    pub e_chi: f64,
    /// Speed error `e_v` \[m/s\].
    pub e_v: f64,
}

/// Component `i` of a state (NaN out of range; the indices used are constants).
fn at(x: &crate::rk4::State, i: usize) -> f64 {
    x.get(i).copied().unwrap_or(f64::NAN)
}

/// Finds the rendezvous on the trajectory `knots` (linear interpolation
/// between the two knots around the crossing).
pub fn rendezvous(problem: &Problem, knots: &[Knot]) -> Option<Rendezvous> {
    let t_m = problem.descent.spec.t_m;
    let k = touchdown_knot(problem, knots)?;
    let kn = knots.get(k)?;
    let t = problem.time(k);
    let prev = k
        .checked_sub(1)
        .and_then(|j| Some((problem.time(j), knots.get(j)?)));
    let (w, a) = match prev {
        Some((tp, pk)) if at(&pk.plan.x, state::EZ) < RENDEZVOUS_HEIGHT && tp >= t_m => {
            let (ep, ez) = (at(&pk.plan.x, state::EZ), at(&kn.plan.x, state::EZ));
            ((RENDEZVOUS_HEIGHT - ep) / (ez - ep), pk)
        }
        _ => (1.0, kn),
    };
    let lerp = |i: usize| at(&a.plan.x, i) + w * (at(&kn.plan.x, i) - at(&a.plan.x, i));
    let ta = t - problem.dt * (1.0 - w);
    Some(Rendezvous {
        time: ta - t_m,
        e_x: lerp(state::EX),
        e_y: lerp(state::EY),
        e_chi: lerp(state::ECHI),
        e_v: lerp(state::EV),
    })
}

/// The plan's touchdown: the first knot after `t_m` at the rendezvous
/// height (`e_z >= -0.1 m`), `None` if the plan never reaches it.
pub fn touchdown_knot(problem: &Problem, knots: &[Knot]) -> Option<usize> {
    let t_m = problem.descent.spec.t_m;
    knots
        .iter()
        .enumerate()
        .position(|(k, kn)| problem.time(k) > t_m && at(&kn.plan.x, state::EZ) >= RENDEZVOUS_HEIGHT)
}

/// How one scalar constraint fared over the trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstraintStats {
    /// Worst violation in the constraint's physical unit (0: satisfied everywhere).
    pub worst_violation: f64,
    /// Knot of the worst violation.
    pub worst_knot: usize,
    /// Knots where it is violated.
    pub violated_knots: usize,
    /// First violated knot.
    pub first_violated: usize,
    /// Last violated knot.
    pub last_violated: usize,
    /// Worst scaled value `max c_j` (> 0: violated).
    pub worst_scaled: f64,
    /// Knots where it is active (within [`ACTIVE_THRESHOLD`] of the bound, or beyond).
    pub active_knots: usize,
    /// Knots where it applies.
    pub applicable_knots: usize,
}

/// The constraint report of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintReport {
    /// Per scalar constraint, in the order of [`CONSTRAINTS`].
    pub stats: [ConstraintStats; NC],
}

impl ConstraintReport {
    /// Evaluates every constraint at every knot where it applies (model.md §5).
    pub fn new(problem: &Problem, knots: &[Knot]) -> Self {
        let mut stats = [ConstraintStats {
            worst_scaled: f64::NEG_INFINITY,
            ..ConstraintStats::default()
        }; NC];
        for (k, kn) in knots.iter().enumerate() {
            let kind = problem.kind(k);
            let x: [f64; NX] = kn.plan.x.into();
            let u: [f64; NU] = kn.plan.u.into();
            let c = scaled(&problem.model, &problem.limits, &x, &u);
            let v = physical_violation(&problem.model, &problem.limits, &x, &u);
            for (j, st) in stats.iter_mut().enumerate() {
                let (Some(info), Some(&cj), Some(&vj)) = (CONSTRAINTS.get(j), c.get(j), v.get(j))
                else {
                    continue;
                };
                if !kind.applies(info.involves_input) {
                    continue;
                }
                st.applicable_knots += 1;
                // a NaN stays: `f64::max` would drop it and pass the check
                st.worst_scaled = nan_max(st.worst_scaled, cj);
                if cj > -ACTIVE_THRESHOLD || cj.is_nan() {
                    st.active_knots += 1;
                }
                if cj > 0.0 || cj.is_nan() {
                    if st.violated_knots == 0 {
                        st.first_violated = k;
                    }
                    st.violated_knots += 1;
                    st.last_violated = k;
                    if vj > st.worst_violation || vj.is_nan() {
                        st.worst_violation = vj;
                        st.worst_knot = k;
                    }
                }
            }
        }
        Self { stats }
    }

    /// Whether every constraint holds to `tol` (scaled) on every knot.
    pub fn satisfied(&self, tol: f64) -> bool {
        self.stats.iter().all(|s| s.worst_scaled <= tol)
    }
}

/// Largest dynamics gap `max_k |x_{k+1} - F(x_k, u_k)|` of a stored
/// trajectory; NaN if any gap is not a number (a trajectory with a
/// non-finite state or input has no gap to report).
pub fn dynamics_gap(problem: &Problem, knots: &[Knot]) -> f64 {
    max_abs(knots.windows(2).flat_map(|w| {
        let gap = match w {
            [a, b] => b.plan.x - crate::rk4::step(&problem.model, &a.plan.x, &a.plan.u, problem.dt),
            _ => crate::rk4::State::zeros(),
        };
        <[f64; NX]>::from(gap)
    }))
}

/// `max |v|` over `values` (0 when empty), NaN as soon as one is NaN.
pub fn max_abs(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().map(f64::abs).fold(0.0, nan_max)
}

/// The larger of `a` and `b`, NaN if either is: `f64::max` drops a NaN,
/// which would report a failed trajectory as a perfect one.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}
