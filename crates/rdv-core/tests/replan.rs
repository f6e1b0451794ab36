//! Receding-horizon replanning tests (issue 6): warm starts from the shifted
//! plan after disturbances of the state and of the wind reach the replanned
//! problem's optimum, repaired or resumed as solver.md §7 says.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rdv_core::model::state;
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, IterationRecord, Knot, Outcome, Settings, Silent, SolverPhase, Status, Workspace,
};
use rdv_core::rk4::State;
use rdv_core::scenario::Scenario;
use rdv_core::solution::{dynamics_gap, ConstraintReport};

mod common;
use common::solve::{run_problem, Solved};

/// The solver's work in knot iterations: the knots each iteration worked on,
/// summed (a feasibility phase on a window iterates on fewer).
fn knot_iterations(log: &[IterationRecord]) -> usize {
    log.iter().map(|r| r.knots).sum()
}

/// A receding-horizon replan and what it gave.
struct Replan {
    /// The cold solve of the planned problem.
    cold: Outcome,
    /// The warm-started solve of the replanned problem.
    warm: Outcome,
    /// The replanned problem.
    problem: Problem,
    /// Its trajectory.
    knots: Vec<Knot>,
    /// The warm solve's iteration log.
    log: Vec<IterationRecord>,
}

/// A receding-horizon replan: solve, fly 10 knots of the plan, meet a
/// disturbance of the state (`disturb`) and of the problem (`change`, e.g.
/// the wind), re-solve the advanced problem from the measured state with
/// `settings` (`warm_start` set), warm-started from the shifted plan, which
/// `prepare(workspace, planned, replanned)` may then adapt (e.g. retrim to
/// the new wind).
fn replan_with(
    settings: Settings,
    disturb: impl Fn(&mut State),
    change: impl Fn(&mut Problem),
    prepare: impl Fn(&mut Workspace<'_>, &Problem, &Problem),
) -> Replan {
    let ahead = 10;
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 4000];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let cold = solve(&p, &Settings::default(), &mut ws, &mut Silent);
    let mut x = ws.knots()[ahead].plan.x;
    disturb(&mut x);
    let mut p2 = p.advance(ahead, &x).unwrap();
    change(&mut p2);
    ws.shift(ahead);
    prepare(&mut ws, &p, &p2);
    let warm_settings = Settings {
        warm_start: true,
        ..settings
    };
    let warm = solve(&p2, &warm_settings, &mut ws, &mut Silent);
    Replan {
        cold,
        warm,
        problem: p2,
        knots: ws.knots().to_vec(),
        log: ws.log().to_vec(),
    }
}

/// The large disturbance of the replanning tests: 2 m higher and 1 m/s
/// slower than planned.
fn higher_and_slower(x: &mut State) {
    x[state::EZ] -= 2.0;
    x[state::EV] -= 1.0;
}

/// [`replan_with`] the default settings and the state disturbed only.
fn replan(disturb: impl Fn(&mut State)) -> Replan {
    replan_with(Settings::default(), disturb, |_| {}, |_, _, _| {})
}

/// [`replan_with`] the default settings and the wind's north component
/// changed by `north` \[m/s\] only, the plan retrimmed to it with `retrim`.
fn replan_in_wind(north: f64, retrim: bool) -> Replan {
    replan_with(
        Settings::default(),
        |_| {},
        |p| p.model.wind.north += north,
        |ws, planned, replanned| {
            if retrim {
                ws.retrim(&planned.model, &replanned.model.wind);
            }
        },
    )
}

/// The replan converged to the optimum of the advanced problem: feasible,
/// consistent, and the cost a cold solve of it finds. Returns that cold
/// solve.
fn check_replan(warm: &Outcome, p2: &Problem, knots: &[Knot]) -> Solved {
    assert_eq!(warm.status, Status::Converged, "{warm:?}");
    assert!((p2.time(0) - 1.0).abs() < 1e-12);
    assert_eq!(knots.len(), p2.knots());
    assert!((knots[0].plan.x - p2.x0).amax() == 0.0);
    assert!(dynamics_gap(p2, knots) < 1e-9);
    let report = ConstraintReport::new(p2, knots);
    assert!(report.stats.iter().all(|st| st.violated_knots == 0));
    let again = run_problem(*p2, &Settings::default(), &mut Silent);
    assert_eq!(again.outcome.status, Status::Converged);
    assert!(
        (again.outcome.cost - warm.cost).abs() < 1e-6 * again.outcome.cost,
        "cold {} warm {}",
        again.outcome.cost,
        warm.cost
    );
    again
}

#[test]
fn warm_started_replan_after_a_small_disturbance_takes_one_or_two_iterations() {
    // one second later, 0.2 m higher and 0.05 m/s slower than planned: the
    // shifted plan stays feasible, and the replan resumes at the last stage
    let r = replan(|x| {
        x[state::EZ] -= 0.2;
        x[state::EV] -= 0.05;
    });
    assert_eq!(r.cold.status, Status::Converged);
    eprintln!(
        "cold {} iterations, warm {}",
        r.cold.iterations, r.warm.iterations
    );
    assert!(r.warm.iterations <= 2, "{:?}", r.warm);
    check_replan(&r.warm, &r.problem, &r.knots);
}

#[test]
fn warm_started_replan_after_a_large_disturbance_repairs_the_first_seconds() {
    // 2 m higher and 1 m/s slower: the regulator's correction pushes the load
    // factor out of its narrow band in the first seconds. The disturbed
    // problem is harder than the planned one (measured: 16 iterations cold
    // against 9). The warm start is repaired on a window from the start
    // (feasibility iterations on a few dozen knots) and resumes at the last
    // stage. The window ends in the plan's model of the merit beyond it, so
    // the horizon starts nearly converged: measured first decrement 7.1e-6
    // (7.5e-3 with the problem's terminal cost at the window's end), 2
    // horizon iterations (3), 3854 knot iterations against 20848 for a cold
    // solve of the same problem, 18.5 % (5313, 25 %)
    let r = replan(higher_and_slower);
    let (warm, work) = (r.warm, knot_iterations(&r.log));
    let cold_same = check_replan(&warm, &r.problem, &r.knots);
    let cold_work = knot_iterations(&cold_same.log);
    eprintln!(
        "planned problem cold {} iterations; disturbed problem cold {} ({} knot iterations), \
         warm {} of which {} on the window ({} knot iterations)",
        r.cold.iterations,
        cold_same.outcome.iterations,
        cold_work,
        warm.iterations,
        warm.feasibility_iterations,
        work
    );
    assert!(warm.feasibility_iterations > 0, "{warm:?}");
    let horizon = r
        .log
        .iter()
        .find(|rec| rec.phase == SolverPhase::Optimisation)
        .unwrap();
    assert!(horizon.decrement < 1e-4, "{horizon:?}");
    assert!(
        warm.iterations - warm.feasibility_iterations <= 2,
        "{warm:?}"
    );
    assert!(5 * work < cold_work, "warm {work} cold {cold_work}");
}

#[test]
fn a_warm_start_from_states_and_inputs_alone_repairs_with_the_terminal_cost() {
    // a plan known by its states and inputs only (as read from a file): no
    // stored linearisation or cost model, so the repair window ends in the
    // problem's terminal cost, and the replan still reaches the optimum
    let r = replan_with(
        Settings::default(),
        higher_and_slower,
        |_| {},
        |ws, _, _| {
            for kn in ws.knots_mut() {
                let plan = kn.plan;
                *kn = Knot::default();
                kn.plan = plan;
            }
        },
    );
    assert!(r.warm.feasibility_iterations > 0, "{:?}", r.warm);
    check_replan(&r.warm, &r.problem, &r.knots);
}

#[test]
fn a_budget_that_ends_the_warm_start_repair_still_returns_a_trajectory() {
    // the large disturbance's repair takes 24 iterations: stop it after 5
    let budget = Settings {
        max_iterations: 5,
        ..Settings::default()
    };
    let r = replan_with(budget, higher_and_slower, |_| {}, |_, _, _| {});
    let (out, p2) = (r.warm, r.problem);
    assert_eq!(out.status, Status::IterationLimit, "{out:?}");
    assert_eq!(out.feasibility_iterations, 5, "{out:?}");
    assert!(r
        .log
        .iter()
        .all(|rec| rec.phase == SolverPhase::Feasibility && rec.knots < p2.knots() / 4));
    assert!((r.knots[0].plan.x - p2.x0).amax() == 0.0);
    assert!(dynamics_gap(&p2, &r.knots) < 1e-9);
}

#[test]
fn warm_started_replan_after_a_wind_change_runs_the_continuation() {
    // the wind's north component 1 m/s up (1 m/s less wind from the north,
    // the UAV flying north-east): the shifted plan ends below the
    // ground (e_z > 0 from 110 s, 21 s before the horizon ends), not a
    // transient of the initial state, so no window repair; the warm start
    // converges to the cold solution in no more iterations
    let r = replan_in_wind(1.0, false);
    let warm = r.warm;
    let cold_same = check_replan(&warm, &r.problem, &r.knots);
    eprintln!(
        "wind change: cold {} iterations, warm {}",
        cold_same.outcome.iterations, warm.iterations
    );
    assert_eq!(warm.feasibility_iterations, 0, "{warm:?}");
    assert!(warm.iterations <= cold_same.outcome.iterations, "{warm:?}");
}

#[test]
fn warm_started_replan_after_a_wind_change_with_retrimmed_inputs_resumes_at_the_last_stage() {
    // the same wind change with the plan's inputs retrimmed to the new wind
    // (same lift, same thrust less drag): the projection stays feasible, and
    // the warm start resumes at the last stage. Measured: 3 iterations
    // against 10 cold, 3909 knot iterations against 13030 (30 %)
    let r = replan_in_wind(1.0, true);
    let warm = r.warm;
    let cold_same = check_replan(&warm, &r.problem, &r.knots);
    let (work, cold_work) = (knot_iterations(&r.log), knot_iterations(&cold_same.log));
    eprintln!(
        "wind change, retrimmed: cold {} iterations ({cold_work} knot iterations), warm {} \
         ({work})",
        cold_same.outcome.iterations, warm.iterations
    );
    assert_eq!(warm.feasibility_iterations, 0, "{warm:?}");
    assert!(r
        .log
        .iter()
        .all(|rec| rec.eps == Settings::default().eps_final));
    assert!(warm.iterations <= 4, "{warm:?}");
    assert!(100 * work < 35 * cold_work, "warm {work} cold {cold_work}");
}

#[test]
fn warm_started_replan_whose_new_wind_forces_a_violation_runs_the_feasibility_phase() {
    // 1 m/s more wind from the north: the initial state's airspeed is now
    // above airspeed_max, as in turn90. The warm start runs the feasibility
    // phase as a cold start does and reaches the cold solve's cost (measured:
    // 71 iterations against 69, 31 of them on windows: the warm start saves
    // nothing here)
    let r = replan_in_wind(-1.0, true);
    let warm = r.warm;
    let cold = run_problem(r.problem, &Settings::default(), &mut Silent);
    eprintln!(
        "forced by the wind: cold {} iterations ({} feasibility), warm {} ({})",
        cold.outcome.iterations,
        cold.outcome.feasibility_iterations,
        warm.iterations,
        warm.feasibility_iterations
    );
    assert_eq!(warm.status, Status::Converged, "{warm:?}");
    assert!(warm.feasibility_iterations > 0 && cold.outcome.feasibility_iterations > 0);
    assert!(dynamics_gap(&r.problem, &r.knots) < 1e-9);
    let c = cold.outcome.cost;
    assert!(
        (warm.cost - c).abs() < 1e-6 * c,
        "cold {c} warm {}",
        warm.cost
    );
}

#[test]
fn advance_rejects_bad_replans() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    assert_eq!(
        p.advance(p.steps, &p.x0).unwrap_err().field,
        "advance steps"
    );
    let mut x = p.x0;
    x[state::EV] = f64::NAN;
    assert_eq!(p.advance(1, &x).unwrap_err().field, "e_v");
}

#[test]
fn shift_moves_the_trajectory_earlier() {
    let mut knots = vec![Knot::default(); 5];
    for (k, kn) in knots.iter_mut().enumerate() {
        kn.plan.x[0] = k as f64;
    }
    let mut log = vec![];
    let mut ws = Workspace::new(&mut knots, &mut log);
    ws.shift(2);
    let got: Vec<f64> = ws.knots_mut().iter().map(|kn| kn.plan.x[0]).collect();
    assert_eq!(got, vec![2.0, 3.0, 4.0, 4.0, 4.0]);
}
