//! Tracking a plan (solver.md §8): the plan's inputs plus the projection's
//! regulator feedback, `u = sat(u_plan(t) + K(t) (x_plan(t) - x))`, with
//! the inputs clamped to their physical bounds.

use crate::model::{input, state};
use crate::problem::Problem;
use crate::pronto::Knot;
use crate::rk4::{Input, State};

/// Where time `t` \[s, the scenario's clock\] falls on `problem`'s grid:
/// the knot interval `k` that holds it and the fraction `w` in `[0, 1]` of
/// the interval, clamped to the grid (before its start: knot 0; after its
/// end: the last interval's end).
fn interval(problem: &Problem, knots: usize, t: f64) -> (usize, f64) {
    let steps = knots.saturating_sub(1).min(problem.steps);
    if steps == 0 {
        return (0, 0.0);
    }
    let s = (t - problem.start_time) / problem.dt;
    // before the start (or NaN): the first knot
    if s.is_nan() || s <= 0.0 {
        return (0, 0.0);
    }
    let k = libm::floor(s);
    if k >= steps as f64 {
        return (steps - 1, 1.0);
    }
    (k as usize, s - k)
}

/// The plan at time `t`: its state, linear between the knots, and its
/// input and regulator gain, held over each step (the plan's zero-order
/// hold). `None` for an empty plan.
pub fn plan_at<'k>(
    problem: &Problem,
    knots: &'k [Knot],
    t: f64,
) -> Option<(State, Input, &'k crate::pronto::Gain)> {
    let (k, w) = interval(problem, knots.len(), t);
    let a = knots.get(k)?;
    let b = knots.get(k + 1).unwrap_or(a);
    let x = a.plan.x + (b.plan.x - a.plan.x) * w;
    Some((x, a.plan.u, a.gain()))
}

/// The tracking command at time `t` \[s\] for the estimated error state
/// `x` (model.md §4): the plan's input plus its regulator's feedback on the
/// deviation, clamped by [`saturate`]. An empty plan gives the estimate's
/// own saturation of zero inputs.
pub fn track(problem: &Problem, knots: &[Knot], t: f64, x: &State) -> Input {
    let u = match plan_at(problem, knots, t) {
        Some((xp, up, gain)) => up + gain * (xp - x),
        None => Input::zeros(),
    };
    saturate(problem, x, &u)
}

/// `u` clamped to the inputs' physical bounds at the state `x`: thrust in
/// `[0, u1_max]`, roll rate and lift coefficient within their limits, and
/// the UGV's acceleration within what its friction circle leaves beside
/// the lateral acceleration `v_G^2 sigma(s_G)` (model.md §3, §5). A
/// non-finite input becomes 0 (thrust: 0; the others: none).
pub fn saturate(problem: &Problem, x: &State, u: &Input) -> Input {
    let l = &problem.limits;
    let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
    let clamp = |v: f64, lo: f64, hi: f64| finite_or_zero(v).clamp(lo, hi);
    let vg = x.get(state::VG).copied().unwrap_or(0.0);
    let sg = x.get(state::SG).copied().unwrap_or(0.0);
    let lateral = vg * vg * problem.model.path.curvature(sg);
    let room = libm::sqrt((l.ugv_accel_max * l.ugv_accel_max - lateral * lateral).max(0.0));
    let get = |i: usize| u.get(i).copied().unwrap_or(0.0);
    let mut out = Input::zeros();
    let set = |o: &mut Input, i: usize, v: f64| {
        if let Some(slot) = o.get_mut(i) {
            *slot = v;
        }
    };
    set(
        &mut out,
        input::THRUST,
        clamp(get(input::THRUST), 0.0, l.thrust_max),
    );
    let rr = l.roll_rate_max;
    set(
        &mut out,
        input::ROLL_RATE,
        clamp(get(input::ROLL_RATE), -rr, rr),
    );
    let cl = l.lift_coefficient_max;
    set(&mut out, input::LIFT, clamp(get(input::LIFT), -cl, cl));
    set(
        &mut out,
        input::ACCEL,
        clamp(get(input::ACCEL), -room, room),
    );
    out
}
