//! Unit tests of the solver's internals (the public behaviour is tested in
//! `tests/solver.rs`).
#![allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::panic)]

extern crate std;
use super::direction::Direction;
use super::duals::BarrierCurvature;
use super::feasibility::FEASIBILITY_WINDOW;
use super::merit::Which;
use super::*;
use crate::initial::initial_inputs;
use crate::rk4::{JacX, State};
use crate::scenario::Scenario;
use std::vec;

/// A barrier stage with the default settings' `kappa` and `rho`.
fn stage(eps: f64, delta: f64, tracking_scale: f64) -> StageParams {
    StageParams {
        eps,
        delta,
        tracking_scale,
        ..first_stage(&Settings::default())
    }
}

/// The straight `k_aggr = 0.5` plan, solved.
fn plan() -> (Problem, vec::Vec<Knot>) {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut plan = vec![Knot::default(); p.knots()];
    let mut ws = Workspace::new(&mut plan, &mut []);
    assert_eq!(
        solve(&p, &Settings::default(), &mut ws, &mut Silent).status,
        Status::Converged
    );
    (p, plan)
}

/// Knots into the plan at which the replans start (one second).
const AHEAD: usize = 10;

/// The plan's problem [`AHEAD`] knots in, from 2 m higher and 1 m/s
/// slower than planned.
fn higher_and_slower(p: &Problem, plan: &[Knot]) -> Problem {
    let mut x = plan[AHEAD].plan.x;
    x[crate::model::state::EZ] -= 2.0;
    x[crate::model::state::EV] -= 1.0;
    p.advance(AHEAD, &x).unwrap()
}

/// Replanning's shift moves each knot whole (state, input, regulator
/// gain, the last direction's linearisation and cost model) `shift`
/// knots earlier and holds the last one.
#[test]
fn shift_moves_states_inputs_gains_and_cost_models() {
    let mut knots = vec![Knot::default(); 5];
    for (k, kn) in knots.iter_mut().enumerate() {
        let f = k as f64 + 1.0;
        kn.plan.x = State::repeat(f);
        kn.plan.u = Input::repeat(-f);
        kn.gain = Gain::repeat(10.0 * f);
        kn.lin.a = JacX::repeat(2.0 * f);
        kn.model.w_xx = JacX::repeat(3.0 * f);
        kn.model.grad_u = Input::repeat(4.0 * f);
    }
    Workspace::new(&mut knots, &mut []).shift(2);
    for (k, kn) in knots.iter().enumerate() {
        let f = (k + 2).min(4) as f64 + 1.0;
        assert_eq!(kn.plan.x, State::repeat(f), "knot {k}");
        assert_eq!(kn.plan.u, Input::repeat(-f), "knot {k}");
        assert_eq!(kn.gain, Gain::repeat(10.0 * f), "knot {k}");
        assert_eq!(kn.lin.a, JacX::repeat(2.0 * f), "knot {k}");
        assert_eq!(kn.model.w_xx, JacX::repeat(3.0 * f), "knot {k}");
        assert_eq!(kn.model.grad_u, Input::repeat(4.0 * f), "knot {k}");
    }
}

/// A repair whose stored cost model is not positive definite (the sweep
/// fails: the window ends in the problem's terminal cost) or is finite
/// but wrong (the horizon's iterations correct the window's end) still
/// reaches the replan's optimum.
#[test]
fn a_repair_survives_a_bad_stored_cost_model() {
    let (p, plan) = plan();
    let p2 = higher_and_slower(&p, &plan);
    let mut log = vec![IterationRecord::default(); 4000];
    let warm = Settings {
        warm_start: true,
        ..Settings::default()
    };
    let mut costs = vec![];
    for scale in [None, Some(-1e6), Some(1e6)] {
        let mut knots = plan.clone();
        let mut ws = Workspace::new(&mut knots, &mut log);
        ws.shift(AHEAD);
        if let Some(scale) = scale {
            for kn in ws.knots_mut() {
                kn.model.w_xx = JacX::identity() * scale;
            }
        }
        let out = solve(&p2, &warm, &mut ws, &mut Silent);
        assert_eq!(out.status, Status::Converged, "{scale:?}: {out:?}");
        assert!(out.feasibility_iterations > 0, "{scale:?}: {out:?}");
        costs.push(out.cost);
    }
    for c in &costs[1..] {
        assert!((c - costs[0]).abs() < 1e-6 * costs[0], "{costs:?}");
    }
}

/// Runs `f` on a solver holding the [`higher_and_slower`] replan's warm
/// start: the shifted plan projected from the new initial state and
/// made the current trajectory, as [`solve`] starts one.
fn with_projected_warm_start(f: impl FnOnce(&mut Pronto<'_, '_, '_>, &Problem)) {
    let (p, mut knots) = plan();
    let p2 = higher_and_slower(&p, &knots);
    let settings = Settings {
        warm_start: true,
        ..Settings::default()
    };
    let mut ws = Workspace::new(&mut knots, &mut []);
    ws.shift(AHEAD);
    let mut env = Silent;
    let mut solver = Pronto::new(&p2, &settings, &mut ws, &mut env, None);
    solver.set_desired();
    assert!(solver.project_stored());
    solver.accept();
    f(&mut solver, &p2);
}

/// A repair whose stored tail no longer projects from the repaired
/// window's end (here: its gains blow the projection up) leaves a
/// trajectory all the same, the window's with the initial inputs (model.md §8)
/// rolled out beyond it, and reports the warm start infeasible.
#[test]
fn a_repair_whose_tail_does_not_project_leaves_a_trajectory() {
    with_projected_warm_start(|solver, p2| {
        let sp = first_stage(solver.s);
        assert!(solver.evaluate(&sp, Which::Current).smallest_margin < 0.0);
        let window = solver.repair_window().unwrap();
        let n = solver.n;
        for kn in &mut solver.knots[window + 1..n] {
            kn.gain = Gain::repeat(1e300);
        }
        assert_eq!(solver.repair(window, &sp), Ok(f64::NEG_INFINITY));
        let knots = &solver.knots[..=n];
        assert_eq!(knots[0].plan.x, p2.x0);
        let gap = crate::solution::dynamics_gap(p2, knots);
        assert!(gap < 1e-9, "gap {gap:e}");
        let u0 = initial_inputs(&p2.model, &p2.uav0);
        assert!(knots[window..n].iter().all(|kn| kn.plan.u == u0));
    });
}

/// The value a stage change computes from the kept margins and costs is
/// the full evaluation's to the bit, after the stage parameters and the
/// elastic marks changed and a trial (a rejected step's) was evaluated
/// in between.
#[test]
fn revalue_from_the_kept_margins_is_the_evaluation() {
    with_projected_warm_start(|solver, _| {
        let sp = stage(1e-2, 1e-3, 1e-3);
        let before = solver.evaluate(&sp, Which::Current);
        // this warm start violates constraints near its start
        assert!(before.smallest_margin < 0.0);
        assert!(solver.project(0.5));
        let trial = solver.evaluate(&sp, Which::Trial);
        assert_ne!(trial.cost, before.cost);
        solver.mark_violations();
        assert!(solver.knots.iter().any(|kn| kn.barrier.rel.mask != 0));
        let next = StageParams {
            eps: 1e-4,
            delta: 4e-7,
            tracking_scale: 1.0,
            ..sp
        };
        let kept = solver.revalue(&next);
        let full = solver.evaluate(&next, Which::Current);
        // (the smallest margin and the worst violation stay an input
        // constraint's, which is never elastic)
        assert_ne!(kept.merit, before.merit);
        for (a, b) in [
            (kept.cost, full.cost),
            (kept.barrier, full.barrier),
            (kept.merit, full.merit),
            (kept.worst_violation, full.worst_violation),
            (kept.smallest_margin, full.smallest_margin),
        ] {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    });
}

/// After a feasibility phase on a window, the check for a violation at
/// its end (which grows the window) reads the kept margins and agrees
/// with the state constraints computed afresh there: turn90 starts over
/// `airspeed_max` for about 2 s, so a 0.5 s window ends violated and a
/// 10 s one (the solver's first) does not.
#[test]
fn the_window_end_check_agrees_with_the_constraints() {
    let p = Problem::new(&Scenario::turn90(), 0.5).unwrap();
    let settings = Settings::default();
    for (seconds, violated) in [(0.5, true), (FEASIBILITY_WINDOW, false)] {
        let mut knots = vec![Knot::default(); p.knots()];
        let mut ws = Workspace::new(&mut knots, &mut []);
        let mut env = Silent;
        let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
        solver.set_desired();
        solver.cold_start();
        let sp = first_stage(&settings);
        let window = (seconds / p.dt) as usize;
        solver
            .window_phase(window, &sp, settings.feasibility_tracking_scale)
            .unwrap();
        let kn = &solver.knots[window];
        let fresh = p.margins(
            KnotKind::Terminal,
            &kn.plan.x.into(),
            &kn.plan.u.into(),
            settings.kappa,
            &kn.barrier.rel.shift,
        );
        let fresh = fresh.iter().any(|z| matches!(z, Some(z) if *z < 0.0));
        assert_eq!(solver.violated_at(window), violated, "{seconds} s");
        assert_eq!(fresh, violated, "{seconds} s");
    }
}

/// A direction along a trajectory whose Jacobians are not finite at two
/// knots reports a linearisation failure at the first of them, on one
/// thread or two (where the pass may stop before the first is reached).
#[test]
fn non_finite_jacobians_fail_the_direction_at_the_first_bad_knot() {
    let (p, mut plan) = plan();
    let settings = Settings::default();
    plan[400].plan.x[crate::model::state::EV] = f64::NAN;
    plan[900].plan.u[crate::model::input::LIFT] = f64::INFINITY;
    let sp = stage(1e-4, 1e-6, 1.0);
    let mut silent = Silent;
    let mut pool = crate::parallel::Pool::new(2).unwrap();
    let envs: [&mut dyn Environment; 2] = [&mut silent, &mut pool];
    for env in envs {
        let mut knots = plan.clone();
        let mut ws = Workspace::new(&mut knots, &mut []);
        let mut solver = Pronto::new(&p, &settings, &mut ws, env, None);
        let dir = solver.direction(&sp, Curvature::None, BarrierCurvature::Primal);
        assert!(matches!(dir, Direction::Linearisation(400)));
        assert_eq!(solver.linearised, None);
    }
}

/// At a converged-ish point, the directional derivative and curvature
/// of `g(gamma) = h(P(xi + gamma zeta))` match the LQ model's.
#[test]
fn newton_model_matches_finite_differences() {
    let sc = Scenario::straight();
    let p = Problem::new(&sc, 0.5).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 10];
    let settings = Settings {
        eps_final: 1e-2,
        ..Settings::default()
    };
    let mut ws = Workspace::new(&mut knots, &mut log);
    let _ = solve(&p, &settings, &mut ws, &mut Silent);
    let mut env = Silent;
    let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
    let sp = stage(1e-3, 0.5e-3, 1.0);
    solver.linearise().unwrap();
    // multipliers at their primal values eps / z: the exact Newton model
    solver.evaluate(&sp, Which::Current);
    solver.reset_duals(&sp);
    let Direction::Found { dh } =
        solver.direction(&sp, Curvature::Full, BarrierCurvature::PrimalDual)
    else {
        panic!()
    };
    let g = |s: &mut Pronto, gamma: f64| {
        assert!(s.project(gamma));
        s.evaluate(&sp, Which::Trial).merit
    };
    let h = 1e-4;
    let (gp, g0, gm) = (g(&mut solver, h), g(&mut solver, 0.0), g(&mut solver, -h));
    let d1 = (gp - gm) / (2.0 * h);
    let d2 = (gp - 2.0 * g0 + gm) / (h * h);
    std::eprintln!("dh {dh:e} fd {d1:e}; curvature -dh {:e} fd {d2:e}", -dh);
    assert!((d1 - dh).abs() < 1e-5 * dh.abs(), "{d1} vs {dh}");
    assert!((d2 + dh).abs() < 1e-3 * dh.abs(), "{d2} vs {}", -dh);
}

/// The cold start `initial` on turn90 at `k_aggr = 0.5`: its knots, and the
/// largest horizontal distance \[m\] between the UAV and the UGV on it.
fn cold_start_on_turn90(initial: Initial) -> (Problem, vec::Vec<Knot>, f64) {
    cold_start_spoiled(initial, None)
}

/// A cold start on turn90, with the desired curve's state `x[i]` at knot
/// `k` made NaN first when `spoil` is `Some((k, i))`.
fn cold_start_spoiled(
    initial: Initial,
    spoil: Option<(usize, usize)>,
) -> (Problem, vec::Vec<Knot>, f64) {
    let p = Problem::new(&Scenario::turn90(), 0.5).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let settings = Settings {
        initial,
        ..Settings::default()
    };
    {
        let (mut ws, mut env) = (Workspace::new(&mut knots, &mut []), Silent);
        check_setup(&p, &settings, &mut ws).unwrap();
        let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
        solver.set_desired();
        if let Some((k, i)) = spoil {
            solver.knots[k].desired.x[i] = f64::NAN;
        }
        solver.cold_start();
    }
    let (ex, ey) = (crate::model::state::EX, crate::model::state::EY);
    let apart = knots
        .iter()
        .map(|kn| kn.plan.x[ex].hypot(kn.plan.x[ey]))
        .fold(0.0, f64::max);
    (p, knots, apart)
}

/// The projected cold start (solver.md §1) is a trajectory of the
/// discretised dynamics from the initial state, to the bit, and follows
/// the UGV through its turn, where the straight flight of model.md §8 ends
/// 1.6 km away.
#[test]
fn the_projected_start_is_a_trajectory_that_follows_the_road() {
    let (p, knots, apart) = cold_start_on_turn90(Initial::Projected);
    assert_eq!(knots[0].plan.x, p.x0);
    for w in knots.windows(2) {
        let next = crate::rk4::step(&p.model, &w[0].plan.x, &w[0].plan.u, p.dt);
        assert_eq!(next, w[1].plan.x);
    }
    let (_, _, straight) = cold_start_on_turn90(Initial::Straight);
    assert!(straight > 1500.0, "straight flight: {straight} m apart");
    assert!(apart < 50.0, "projected: {apart} m apart");
}

/// A projection that is not finite (here from a NaN in the desired curve)
/// falls back to model.md §8's straight flight, to the bit.
#[test]
fn a_failed_projection_falls_back_to_the_straight_flight() {
    let (_, straight, _) = cold_start_on_turn90(Initial::Straight);
    for spoil in [(0, 0), (300, 3), (1000, 8)] {
        let (_, knots, _) = cold_start_spoiled(Initial::Projected, Some(spoil));
        assert_eq!(knots.len(), straight.len());
        for (k, (a, b)) in knots.iter().zip(&straight).enumerate() {
            assert_eq!(a.plan, b.plan, "knot {k}, spoiled at {spoil:?}");
        }
    }
}

/// A budget or a stall that ends on a trajectory that left the finite
/// numbers is reported as the numerical failure it is, at the first such
/// knot: those statuses promise a trajectory. On a finite one they stand.
#[test]
fn a_budget_ending_on_a_non_finite_trajectory_is_a_numerical_failure() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let settings = Settings::default();
    for (spoil, end) in [
        (Some(7), Status::IterationLimit),
        (Some(0), Status::Stalled),
        (None, Status::TimeLimit),
    ] {
        let mut knots = vec![Knot::default(); p.knots()];
        let (mut ws, mut env) = (Workspace::new(&mut knots, &mut []), Silent);
        check_setup(&p, &settings, &mut ws).unwrap();
        let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
        solver.set_desired();
        solver.cold_start();
        if let Some(k) = spoil {
            solver.knots[k].plan.u[1] = f64::NAN;
        }
        let (out, _) = solver.finish(unsolved(&settings), &first_stage(&settings), Err(end));
        let expected = match spoil {
            Some(knot) => Status::NumericalFailure {
                site: FailureSite::Result,
                knot,
            },
            None => end,
        };
        assert_eq!(out.status, expected, "{end:?}");
    }
}

/// A real-time replan from the plan shifted [`AHEAD`] knots, 0.3 m low,
/// after `spoil` changed its stored gains: the replan's knots and status.
fn real_time_replan(spoil: impl Fn(usize, &mut Gain)) -> (vec::Vec<Knot>, Status) {
    let (p, mut knots) = plan();
    let mut x = knots[AHEAD].plan.x;
    x[crate::model::state::EZ] += 0.3;
    let p2 = p.advance(AHEAD, &x).unwrap();
    for (k, kn) in knots.iter_mut().enumerate() {
        spoil(k, &mut kn.gain);
    }
    let mut ws = Workspace::new(&mut knots, &mut []);
    ws.shift(AHEAD);
    let out = solve_real_time(&p2, &Settings::default(), 1, &mut ws, &mut Silent);
    (knots, out.status)
}

/// A real-time replan computes the projection's regulator along its own
/// start and stores it with the new plan: the gains it is handed only
/// project that start. Kept instead, a plan's gains were those of the
/// first plan's linearisation for the whole flight, and in moderate
/// turbulence they no longer stabilised the replanned landing: the
/// projections left the finite numbers and three replans in a row failed
/// (docs/campaign.md, "Replans compute their own gains").
#[test]
fn a_real_time_replan_stores_the_regulator_of_its_own_start() {
    let (own, status) = real_time_replan(|_, _| {});
    assert_eq!(status, Status::IterationLimit);
    let (handed, status) = real_time_replan(|_, g| *g *= 0.8);
    assert_eq!(status, Status::IterationLimit);
    let n = own.len() - 1 - AHEAD;
    let worst = (0..n)
        .map(|k| (own[k].gain - handed[k].gain).amax() / own[k].gain.amax())
        .fold(0.0, f64::max);
    // the two starts differ by the projections' gains alone
    assert!(worst < 0.02, "gains differ by {worst:e} relative");
}

/// Stored gains that blow the projection of the start up (a plan's gains
/// that no longer stabilise it) give way to a regulator along the stored
/// plan: the replan takes its step instead of failing at the start.
#[test]
fn a_stored_plan_whose_gains_blow_up_is_projected_with_fresh_ones() {
    let (knots, status) = real_time_replan(|k, g| {
        if k > 400 {
            *g = Gain::repeat(1e300);
        }
    });
    assert_eq!(status, Status::IterationLimit);
    let steps = knots.len() - 1 - AHEAD;
    assert!(knots[..steps].iter().all(|kn| kn.gain.amax() < 1e3));
}
