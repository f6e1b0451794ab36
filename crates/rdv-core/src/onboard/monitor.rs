//! The safety monitor (solver.md §8): the touchdown a plan predicts, and
//! whether it lands within the tolerances.

use super::settings::Touchdown;
use crate::model::state;
use crate::problem::Problem;
use crate::pronto::Knot;
use crate::solution::{rendezvous, Rendezvous};

/// The touchdown a plan predicts: its rendezvous (model.md §7) and the sink
/// rate `-dz/dt = V sin(-gamma)` there \[m/s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The rendezvous, if the plan lands within its horizon.
    pub rendezvous: Option<Rendezvous>,
    /// Sink rate at the rendezvous \[m/s\] (NaN without one).
    pub sink_rate: f64,
}

/// Which tolerance a touchdown misses, and by what value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Miss {
    /// No touchdown at all.
    NoTouchdown,
    /// `|e_x|` \[m\] over its tolerance.
    Longitudinal(f64),
    /// `|e_y|` \[m\].
    Lateral(f64),
    /// `|e_v|` \[m/s\].
    Speed(f64),
    /// `|e_chi|` \[rad\].
    Course(f64),
    /// The sink rate \[m/s\].
    SinkRate(f64),
}

impl Miss {
    /// Short lowercase name (`no_touchdown`, `longitudinal`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Miss::NoTouchdown => "no_touchdown",
            Miss::Longitudinal(_) => "longitudinal",
            Miss::Lateral(_) => "lateral",
            Miss::Speed(_) => "speed",
            Miss::Course(_) => "course",
            Miss::SinkRate(_) => "sink_rate",
        }
    }
}

/// The sink rate \[m/s\] of error state `x`.
pub fn sink_rate(x: &crate::rk4::State) -> f64 {
    let at = |i: usize| x.get(i).copied().unwrap_or(f64::NAN);
    (at(state::EV) + at(state::VG)) * libm::sin(-at(state::EGAMMA))
}

/// The touchdown `knots` (a plan of `problem`) predicts.
pub fn predict(problem: &Problem, knots: &[Knot]) -> Prediction {
    let r = rendezvous(problem, knots);
    let sink = r.map_or(f64::NAN, |r| {
        // the knot at or just after the rendezvous
        let k = libm::ceil((problem.descent.spec.t_m + r.time - problem.start_time) / problem.dt);
        let k = if k.is_finite() && k >= 0.0 {
            k as usize
        } else {
            0
        };
        knots
            .get(k.min(knots.len().saturating_sub(1)))
            .map_or(f64::NAN, |kn| sink_rate(&kn.plan.x))
    });
    Prediction {
        rendezvous: r,
        sink_rate: sink,
    }
}

/// The first tolerance a touchdown with these errors misses, if any.
pub fn check(r: Option<&Rendezvous>, sink: f64, tol: &Touchdown) -> Option<Miss> {
    let Some(r) = r else {
        return Some(Miss::NoTouchdown);
    };
    // a NaN is within no tolerance: it counts as a miss
    let over = |v: f64, t: f64| libm::fabs(v) > t || v.is_nan();
    if over(r.e_x, tol.e_x) {
        Some(Miss::Longitudinal(r.e_x))
    } else if over(r.e_y, tol.e_y) {
        Some(Miss::Lateral(r.e_y))
    } else if over(r.e_v, tol.e_v) {
        Some(Miss::Speed(r.e_v))
    } else if over(r.e_chi, tol.e_chi) {
        Some(Miss::Course(r.e_chi))
    } else if sink > tol.sink_rate || sink.is_nan() {
        Some(Miss::SinkRate(sink))
    } else {
        None
    }
}
