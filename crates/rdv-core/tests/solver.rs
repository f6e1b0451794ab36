//! PRONTO solver tests (issue 3): every paper case converges to a feasible,
//! dynamically consistent trajectory; quadratic convergence; the paper's
//! qualitative behaviour; budgets; bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rdv_core::constraints::CONSTRAINTS;
use rdv_core::model::{input, state};
use rdv_core::problem::Problem;
use rdv_core::pronto::{solve, Curvature, Environment, Knot, Settings, Silent, Status, Workspace};
use rdv_core::scenario::Scenario;
use rdv_core::solution::{dynamics_gap, rendezvous, ConstraintReport, Rendezvous};

mod common;
use common::solve::{run, solved, Solved};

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

/// Each paper case with its iteration count today, and 10 % more (one
/// iteration at least), as an upper bound: a regression guard on the
/// solver's path (issue 27), not a timing. The counts were measured with
/// the default settings (`rdv solve --scenario scenarios/NAME.toml
/// --kaggr K`), on 2026-12-24: straight's after an intermediate stage could
/// end on violations within its delta (they were 8, 8, 7, 16, 18),
/// turn90's after slow full steps took the full curvature (they were 315,
/// 321, 249, 304, 289; 337, 356, 293, 327, 307 before the feasibility
/// phase stopped making input constraints elastic and the docking
/// constraint was scaled by its bound).
macro_rules! case {
    ($name:ident, $sc:ident, $i:expr, $forced:expr, $today:ident) => {
        #[test]
        fn $name() {
            let s = check_case(&Scenario::$sc(), KS[$i], $forced);
            let (n, today) = (s.outcome.iterations, $today[$i]);
            assert!(n <= today * 11 / 10 + 1, "{n} iterations, today {today}");
        }
    };
}

case!(straight_k0, straight, 0, false, STRAIGHT);
case!(straight_k025, straight, 1, false, STRAIGHT);
case!(straight_k05, straight, 2, false, STRAIGHT);
case!(straight_k075, straight, 3, false, STRAIGHT);
case!(straight_k1, straight, 4, false, STRAIGHT);
case!(turn90_k0, turn90, 0, true, TURN90);
case!(turn90_k025, turn90, 1, true, TURN90);
case!(turn90_k05, turn90, 2, true, TURN90);
case!(turn90_k075, turn90, 3, true, TURN90);
case!(turn90_k1, turn90, 4, true, TURN90);

/// The cases' `k_aggr`, and their iterations today.
const KS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
const STRAIGHT: [usize; 5] = [7, 8, 7, 11, 14];
const TURN90: [usize; 5] = [335, 249, 210, 258, 232];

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
        .map(|(p, q)| (p.plan.x - q.plan.x).amax())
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
        .filter(|kn| kn.plan.u[input::THRUST] < 1e-3 * s1.problem.limits.thrust_max)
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
        .map(|kn| kn.plan.x[state::EZ])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(highest <= 1e-6, "e_z reaches {highest:e}");
}

/// A start course a whole turn from the scenario's is the same start: the
/// solve from 45 deg + 360 deg ends where the one from 45 deg does. Before
/// the course error was taken in `[-pi, pi]` it stalled before its first
/// Newton step with a docking misalignment of 360 deg (turn90 campaign
/// episodes drawing a course just under 360 deg).
#[test]
fn a_start_course_a_whole_turn_away_is_the_same_start() {
    let sc = Scenario::straight();
    let mut spun = sc;
    spun.uav0.course += std::f64::consts::TAU;
    let (a, b) = (solved(&sc, 0.5), solved(&spun, 0.5));
    assert_eq!(b.outcome.status, Status::Converged, "{:?}", b.outcome);
    assert_eq!(a.outcome.iterations, b.outcome.iterations);
    let rel = (a.outcome.cost - b.outcome.cost).abs() / a.outcome.cost;
    assert!(
        rel < 1e-9,
        "costs {} and {}",
        a.outcome.cost,
        b.outcome.cost
    );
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
            site: rdv_core::pronto::FailureSite::Direction,
            knot
        },
        "{out:?}"
    );
    assert_eq!(out.iterations, 0);
    assert!(dynamics_gap(&p, ws.knots()) < 1e-9);
}

/// One non-finite number anywhere in a trajectory makes its dynamics gap
/// NaN and its constraint check fail: `f64::max` drops a NaN, and before,
/// a trajectory that diverged part-way reported a gap of 0.
#[test]
fn a_non_finite_number_anywhere_fails_the_gap_and_the_constraints() {
    use rdv_core::solution::max_abs;
    assert_eq!(max_abs([1.0, -3.0, 2.0]), 3.0);
    assert_eq!(max_abs([]), 0.0);
    for at in 0..4 {
        let mut v = [1.0, -3.0, 2.0, 0.5];
        v[at] = f64::NAN;
        assert!(max_abs(v).is_nan(), "NaN at {at}");
    }
    let (p, plan) = common::solve::straight_plan();
    assert!(dynamics_gap(p, plan) < 1e-9);
    assert!(ConstraintReport::new(p, plan).satisfied(1e-6));
    for k in [1, plan.len() / 2, plan.len() - 2] {
        let mut knots = plan.clone();
        knots[k].plan.x[state::EV] = f64::NAN;
        assert!(dynamics_gap(p, &knots).is_nan(), "NaN at knot {k}");
        assert!(
            !ConstraintReport::new(p, &knots).satisfied(1e-6),
            "NaN at knot {k}"
        );
    }
}
