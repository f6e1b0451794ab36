//! PRONTO solver tests (issue 3): every paper case converges to a feasible,
//! dynamically consistent trajectory; quadratic convergence; the paper's
//! qualitative behaviour; budgets; bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rdv_core::constraints::CONSTRAINTS;
use rdv_core::model::{input, state};
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, Curvature, Environment, IterationRecord, Knot, Outcome, Settings, Silent, Status,
    Workspace,
};
use rdv_core::rk4::State;
use rdv_core::scenario::Scenario;
use rdv_core::solution::{dynamics_gap, rendezvous, ConstraintReport, Rendezvous};

struct Solved {
    problem: Problem,
    outcome: Outcome,
    knots: Vec<Knot>,
    log: Vec<IterationRecord>,
}

fn run(sc: &Scenario, k_aggr: f64, settings: &Settings, env: &mut dyn Environment) -> Solved {
    run_problem(Problem::new(sc, k_aggr).unwrap(), settings, env)
}

fn run_problem(problem: Problem, settings: &Settings, env: &mut dyn Environment) -> Solved {
    let mut knots = vec![Knot::default(); problem.knots()];
    let mut log = vec![IterationRecord::default(); 4000];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let outcome = solve(&problem, settings, &mut ws, env);
    let n_log = ws.log().len();
    let n = ws.knots().len();
    knots.truncate(n);
    log.truncate(n_log);
    Solved {
        problem,
        outcome,
        knots,
        log,
    }
}

fn solved(sc: &Scenario, k_aggr: f64) -> Solved {
    run(sc, k_aggr, &Settings::default(), &mut Silent)
}

/// Status converged, dynamics gaps below 1e-9, every constraint within 1e-6
/// (scaled) except what turn90's initial state forces, which is reported.
fn check_case(sc: &Scenario, k_aggr: f64, forced: bool) -> Solved {
    let s = solved(sc, k_aggr);
    assert_eq!(s.outcome.status, Status::Converged, "{:?}", s.outcome);
    let gap = dynamics_gap(&s.problem, &s.knots);
    assert!(gap < 1e-9, "dynamics gap {gap:e}");
    let report = ConstraintReport::new(&s.problem, &s.knots);
    for (info, st) in CONSTRAINTS.iter().zip(report.stats.iter()) {
        if forced && info.name == "airspeed_max" {
            // the initial airspeed (22.5 m/s) is above v_max: violated for
            // the ~2.1 s it takes to slow down at zero thrust, and reported
            assert!(st.violated_knots > 0 && st.worst_violation > 2.0);
            assert!(
                s.problem.time(st.last_violated) < 2.5,
                "violated until {}",
                s.problem.time(st.last_violated)
            );
            assert!(st.worst_violation < 2.6, "{} m/s", st.worst_violation);
        } else {
            assert!(
                st.worst_scaled < 1e-6,
                "{}: scaled {:e} at knot {}",
                info.name,
                st.worst_scaled,
                st.worst_knot
            );
        }
    }
    s
}

macro_rules! case {
    ($name:ident, $sc:expr, $k:expr, $forced:expr) => {
        #[test]
        fn $name() {
            check_case(&$sc, $k, $forced);
        }
    };
}

case!(straight_k0, Scenario::straight(), 0.0, false);
case!(straight_k025, Scenario::straight(), 0.25, false);
case!(straight_k05, Scenario::straight(), 0.5, false);
case!(straight_k075, Scenario::straight(), 0.75, false);
case!(straight_k1, Scenario::straight(), 1.0, false);
case!(turn90_k0, Scenario::turn90(), 0.0, true);
case!(turn90_k025, Scenario::turn90(), 0.25, true);
case!(turn90_k05, Scenario::turn90(), 0.5, true);
case!(turn90_k075, Scenario::turn90(), 0.75, true);
case!(turn90_k1, Scenario::turn90(), 1.0, true);

#[test]
fn newton_decrement_converges_quadratically() {
    let newton = Settings {
        second_order: Curvature::Full,
        second_order_switch: 0,
        ..Settings::default()
    };
    let s = run(&Scenario::straight(), 0.5, &newton, &mut Silent);
    assert_eq!(s.outcome.status, Status::Converged);
    // the Newton decrements of the last stage, down to the final one
    let last = s.log.last().unwrap();
    let merit = (last.cost + last.barrier).abs();
    let mut d: Vec<f64> = s
        .log
        .iter()
        .filter(|r| r.stage == last.stage)
        .map(|r| r.decrement)
        .collect();
    d.push(s.outcome.decrement);
    eprintln!("decrements of the last stage: {d:?} (merit {merit})");
    let n = d.len();
    assert!(n >= 3, "{d:?}");
    assert!(
        d[n - 1] / merit < 1e-10,
        "final relative decrement {:e}",
        d[n - 1] / merit
    );
    // the last two steps: d_{i+1} <= C d_i^2 with a modest C
    for i in n - 3..n - 1 {
        let c = d[i + 1] / (d[i] * d[i]);
        assert!(
            c < 1e3,
            "d[{}] = {:e} -> {:e}: C = {c:e}",
            i,
            d[i],
            d[i + 1]
        );
    }
}

#[test]
fn first_and_second_order_directions_reach_the_same_optimum() {
    // the default directions (first-order, then the cost's exact Hessian)
    // and Newton's share the problem, the merit and the stopping rule; they
    // must agree on the solution
    let gauss_newton = solved(&Scenario::straight(), 0.5);
    let newton = run(
        &Scenario::straight(),
        0.5,
        &Settings {
            second_order: Curvature::Full,
            second_order_switch: 0,
            ..Settings::default()
        },
        &mut Silent,
    );
    assert_eq!(gauss_newton.outcome.status, Status::Converged);
    assert_eq!(newton.outcome.status, Status::Converged);
    let (a, b) = (gauss_newton.outcome.cost, newton.outcome.cost);
    assert!((a - b).abs() < 1e-7 * b, "cost {a} vs {b}");
    let worst = gauss_newton
        .knots
        .iter()
        .zip(newton.knots.iter())
        .map(|(p, q)| (p.x - q.x).amax())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "largest state difference {worst:e}");
}

fn straight_rendezvous(k: f64) -> (Solved, Rendezvous) {
    let s = solved(&Scenario::straight(), k);
    assert_eq!(s.outcome.status, Status::Converged);
    let r = rendezvous(&s.problem, &s.knots).expect("a rendezvous");
    (s, r)
}

#[test]
fn paper_behaviour_on_the_straight_line() {
    let ks = [0.0, 0.25, 0.5, 0.75, 1.0];
    let runs: Vec<(Solved, Rendezvous)> = ks.iter().map(|&k| straight_rendezvous(k)).collect();
    // rendezvous time decreases strictly with k_aggr
    for w in runs.windows(2) {
        assert!(
            w[1].1.time < w[0].1.time,
            "{} then {}",
            w[0].1.time,
            w[1].1.time
        );
    }
    // k_aggr = 0: smooth, close to the prediction, no constraint within 1 % of its range before rendezvous
    let (s0, r0) = &runs[0];
    assert!(
        (r0.time - s0.problem.descent.rendezvous_time).abs() < 2.0,
        "{} vs {}",
        r0.time,
        s0.problem.descent.rendezvous_time
    );
    let t_r = s0.problem.descent.spec.t_m + r0.time;
    let before: Vec<Knot> = s0
        .knots
        .iter()
        .enumerate()
        .filter(|(k, _)| s0.problem.time(*k) < t_r)
        .map(|(_, kn)| *kn)
        .collect();
    let report = ConstraintReport::new(&s0.problem, &before);
    for (info, st) in CONSTRAINTS.iter().zip(report.stats.iter()) {
        assert!(
            st.worst_scaled < -0.01,
            "{} comes within {:e} of its bound",
            info.name,
            -st.worst_scaled
        );
    }
    // k_aggr = 1: thrust at its lower bound for most of the descent; no overshoot below the UGV
    let (s1, r1) = &runs[4];
    let t_m = s1.problem.descent.spec.t_m;
    let descent: Vec<&Knot> = s1
        .knots
        .iter()
        .enumerate()
        .filter(|(k, _)| (t_m..t_m + r1.time).contains(&s1.problem.time(*k)))
        .map(|(_, kn)| kn)
        .collect();
    let at_bound = descent
        .iter()
        .filter(|kn| kn.u[input::THRUST] < 1e-3 * s1.problem.limits.thrust_max)
        .count();
    let fraction = at_bound as f64 / descent.len() as f64;
    eprintln!(
        "k_aggr = 1: thrust at its lower bound on {:.0} % of the descent",
        100.0 * fraction
    );
    assert!(fraction > 0.5, "{fraction}");
    let highest = s1
        .knots
        .iter()
        .map(|kn| kn.x[state::EZ])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(highest <= 1e-6, "e_z reaches {highest:e}");
}

#[test]
fn iteration_budget_returns_best_so_far() {
    let settings = Settings {
        max_iterations: 3,
        ..Settings::default()
    };
    let s = run(&Scenario::straight(), 0.5, &settings, &mut Silent);
    assert_eq!(s.outcome.status, Status::IterationLimit);
    assert!(s.outcome.iterations <= 3);
    assert!(dynamics_gap(&s.problem, &s.knots) < 1e-9);
    assert!(s.outcome.cost.is_finite());
}

/// A clock that advances by a fixed amount on every reading.
struct TickingClock {
    now: f64,
    tick: f64,
}
impl Environment for TickingClock {
    fn now(&mut self) -> Option<f64> {
        self.now += self.tick;
        Some(self.now)
    }
}

#[test]
fn time_budget_with_injected_clock() {
    let settings = Settings {
        max_time: 0.010,
        ..Settings::default()
    };
    let mut clock = TickingClock {
        now: 0.0,
        tick: 0.001,
    };
    let s = run(&Scenario::straight(), 0.5, &settings, &mut clock);
    assert_eq!(s.outcome.status, Status::TimeLimit);
    // within budget plus one iteration (each iteration reads the clock a few times)
    assert!(s.outcome.iterations <= 10, "{}", s.outcome.iterations);
    assert!(dynamics_gap(&s.problem, &s.knots) < 1e-9);
}

#[test]
fn time_budget_with_real_clock() {
    struct Wall(std::time::Instant);
    impl Environment for Wall {
        fn now(&mut self) -> Option<f64> {
            Some(self.0.elapsed().as_secs_f64())
        }
    }
    let settings = Settings {
        max_time: 0.010,
        ..Settings::default()
    };
    let start = std::time::Instant::now();
    let s = run(
        &Scenario::straight(),
        0.5,
        &settings,
        &mut Wall(std::time::Instant::now()),
    );
    assert_eq!(s.outcome.status, Status::TimeLimit);
    // one iteration is well under a second on any machine this runs on
    assert!(start.elapsed().as_secs_f64() < 0.010 + 1.0);
    assert!(s
        .log
        .iter()
        .all(|r| r.elapsed <= s.log.last().unwrap().elapsed));
}

#[test]
fn workspace_too_small_is_a_status() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut knots = vec![Knot::default(); 10];
    let mut log = vec![];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let out = solve(&p, &Settings::default(), &mut ws, &mut Silent);
    assert!(matches!(out.status, Status::InvalidSetup(_)));
}

#[test]
fn non_finite_input_is_rejected_with_the_field_named() {
    let mut sc = Scenario::straight();
    sc.wind.east = f64::NAN;
    let e = Problem::new(&sc, 0.5).unwrap_err();
    assert_eq!(e.field, "wind.east");
    let mut sc = Scenario::straight();
    sc.uav.mass = f64::INFINITY;
    assert_eq!(Problem::new(&sc, 0.5).unwrap_err().field, "uav.mass");
    assert_eq!(
        Problem::new(&Scenario::straight(), 1.5).unwrap_err().field,
        "k_aggr"
    );
    assert_eq!(
        Problem::new(&Scenario::straight(), f64::NAN)
            .unwrap_err()
            .field,
        "k_aggr"
    );
    let mut sc = Scenario::straight();
    sc.dt = 0.0;
    assert_eq!(Problem::new(&sc, 0.5).unwrap_err().field, "dt");
    let mut sc = Scenario::straight();
    sc.limits.airspeed_max = sc.limits.airspeed_min;
    let e = Problem::new(&sc, 0.5).unwrap_err();
    assert_eq!(e.field, "limits.airspeed_max");
    assert!(e.to_string().contains("limits.airspeed_max"));
}

#[test]
fn settings_out_of_range_are_named_and_nothing_is_computed() {
    let bad = Settings {
        armijo_c: 0.7,
        ..Settings::default()
    };
    assert_eq!(bad.validate().unwrap_err().field, "solver.armijo_c");
    let s = run(&Scenario::straight(), 0.5, &bad, &mut Silent);
    assert_eq!(s.outcome.status, Status::InvalidSetup("solver.armijo_c"));
    assert_eq!(s.outcome.iterations, 0);
    let nan_time = Settings {
        max_time: f64::NAN,
        ..Settings::default()
    };
    assert_eq!(nan_time.validate().unwrap_err().field, "solver.max_time_s");
    assert!(Settings::default().validate().is_ok());
}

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
    let mut x = ws.knots()[ahead].x;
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
    assert!((knots[0].x - p2.x0).amax() == 0.0);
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
    let horizon = r.log.iter().find(|rec| rec.phase == 2).unwrap();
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
                let (x, u) = (kn.x, kn.u);
                *kn = Knot::default();
                kn.x = x;
                kn.u = u;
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
        .all(|rec| rec.phase == 1 && rec.knots < p2.knots() / 4));
    assert!((r.knots[0].x - p2.x0).amax() == 0.0);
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
        kn.x[0] = k as f64;
    }
    let mut log = vec![];
    let mut ws = Workspace::new(&mut knots, &mut log);
    ws.shift(2);
    let got: Vec<f64> = ws.knots_mut().iter().map(|kn| kn.x[0]).collect();
    assert_eq!(got, vec![2.0, 3.0, 4.0, 4.0, 4.0]);
}

#[test]
fn worker_threads_give_the_same_solution_to_the_last_bit() {
    // straight to convergence; turn90 through its feasibility phase (elastic
    // constraints, bound shifts) and into the optimisation
    let turn90 = Settings {
        max_iterations: 80,
        ..Settings::default()
    };
    let cases = [
        (Scenario::straight(), 0.5, Settings::default()),
        (Scenario::turn90(), 0.5, turn90),
    ];
    for (sc, k, settings) in cases {
        let one = run(&sc, k, &settings, &mut Silent);
        assert!(one.outcome.iterations > 5, "{:?}", one.outcome);
        for threads in [2, 3, 7] {
            // the per-knot work on worker threads (feature `parallel`)
            let mut pool = rdv_core::parallel::Pool::new(threads).unwrap();
            assert_eq!(pool.threads(), threads);
            let many = run(&sc, k, &settings, &mut pool);
            assert_eq!(many.outcome, one.outcome, "{threads} threads");
            assert!(
                many.knots == one.knots,
                "{threads} threads: trajectories differ"
            );
            assert!(many.log == one.log, "{threads} threads: logs differ");
        }
    }
}

/// An environment whose sweep stops short of the first knot (a caller's
/// broken [`Environment::for_each_knot`]).
struct ShortSweep;
impl Environment for ShortSweep {
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &rdv_core::pronto::KnotWork<'_>,
        sweep: &mut rdv_core::pronto::KnotSweep<'_>,
    ) {
        for (k, kn) in knots.iter_mut().enumerate() {
            work(k, kn);
        }
        for (k, kn) in knots.iter_mut().enumerate().rev().take(10) {
            sweep(k, kn);
        }
    }
}

#[test]
fn an_environment_that_ends_the_sweep_early_is_a_numerical_failure() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let mut ws = Workspace::new(&mut knots, &mut []);
    let out = solve(&p, &Settings::default(), &mut ws, &mut ShortSweep);
    // ten knots swept from the end: the direction fails at the last of them
    let knot = p.knots() - 10;
    assert_eq!(
        out.status,
        Status::NumericalFailure {
            phase: rdv_core::pronto::Phase::Direction,
            knot
        },
        "{out:?}"
    );
    assert_eq!(out.iterations, 0);
    assert!(dynamics_gap(&p, ws.knots()) < 1e-9);
}
