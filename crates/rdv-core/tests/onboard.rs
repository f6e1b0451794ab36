//! The onboard loop's parts (issue 24, solver.md §8): tracking with the
//! regulator and saturation, real-time iterations, the monitor's checks,
//! the go-around's climb-out, the replan schedule.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use rdv_core::constraints::{physical_violation, CONSTRAINTS};
use rdv_core::model::{input, state};
use rdv_core::onboard::go_around::climb_out;
use rdv_core::onboard::monitor::check;
use rdv_core::onboard::tracking::{plan_at, saturate, track};
use rdv_core::onboard::{
    GoAround, LoopMemory, LoopSettings, Miss, Mode, OnboardLoop, Replanning, Touchdown,
};
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, solve_real_time, IterationRecord, Knot, Settings, Silent, Status, Workspace,
};
use rdv_core::rk4::{Input, State};
use rdv_core::scenario::Scenario;
use rdv_core::solution::{dynamics_gap, Rendezvous};

fn plan() -> (Problem, Vec<Knot>) {
    common::solve::straight_plan().clone()
}

/// On the plan the command is the plan's input; off it, the plan's input
/// plus the regulator's feedback; far off it, clamped to the bounds.
#[test]
fn tracking_adds_the_regulators_feedback_and_saturates() {
    let (p, knots) = plan();
    let k = 600;
    let t = p.time(k);
    assert_eq!(
        track(&p, &knots, t, &knots[k].plan.x),
        saturate(&p, &knots[k].plan.x, &knots[k].plan.u)
    );
    assert_eq!(
        saturate(&p, &knots[k].plan.x, &knots[k].plan.u),
        knots[k].plan.u
    );
    // halfway between knots the state is interpolated and the input held
    let (xm, um, _) = plan_at(&p, &knots, t + 0.5 * p.dt).unwrap();
    assert_eq!(um, knots[k].plan.u);
    assert!((xm - 0.5 * (knots[k].plan.x + knots[k + 1].plan.x)).amax() < 1e-12);
    // 0.5 m low: the feedback's command
    let mut x = knots[k].plan.x;
    x[state::EZ] += 0.5;
    let u = track(&p, &knots, t, &x);
    let expected = knots[k].plan.u + knots[k].gain() * (knots[k].plan.x - x);
    assert!((u - saturate(&p, &x, &expected)).amax() < 1e-12);
    assert!(
        u[input::LIFT] > knots[k].plan.u[input::LIFT],
        "pulls up when low"
    );
    // 1 km low: every input at its bound
    x[state::EZ] += 1000.0;
    let u = track(&p, &knots, t, &x);
    let l = p.limits;
    assert!(u[input::THRUST] >= 0.0 && u[input::THRUST] <= l.thrust_max);
    assert!(u[input::LIFT].abs() <= l.lift_coefficient_max + 1e-15);
    assert!(u[input::ROLL_RATE].abs() <= l.roll_rate_max + 1e-15);
    // non-finite inputs become bounded ones
    let bad = saturate(&p, &x, &Input::repeat(f64::NAN));
    assert!(bad.iter().all(|v| v.is_finite()));
    // before the plan's start and after its end: its first and last knots
    assert_eq!(plan_at(&p, &knots, -10.0).unwrap().0, knots[0].plan.x);
    assert_eq!(plan_at(&p, &knots, 1e6).unwrap().0, knots[p.steps].plan.x);
}

/// A real-time replan takes the steps asked, each logged, ends with the
/// iteration budget, and leaves a trajectory of the dynamics nearer the
/// replanned optimum than the shifted plan was.
#[test]
fn real_time_iterations_take_the_steps_asked() {
    let (p, knots) = plan();
    let mut x = knots[10].plan.x;
    x[state::EZ] -= 0.3;
    x[state::EV] -= 0.1;
    let p2 = p.advance(10, &x).unwrap();
    let mut log = vec![IterationRecord::default(); 10];
    let mut costs = vec![];
    for steps in [1, 2, 3] {
        let mut shifted = knots.clone();
        let mut ws = Workspace::new(&mut shifted, &mut log);
        ws.shift(10);
        let out = solve_real_time(&p2, &Settings::default(), steps, &mut ws, &mut Silent);
        // the steps asked, or fewer when a step's decrement is already within the tolerance
        let budget = out.status == Status::IterationLimit && out.iterations == steps;
        let early = out.status == Status::Converged && out.iterations < steps;
        assert!(budget || early, "{steps}: {out:?}");
        assert_eq!(ws.log().len(), out.iterations);
        assert_eq!(out.feasibility_iterations, 0);
        assert!(dynamics_gap(&p2, ws.knots()) < 1e-9);
        assert_eq!(ws.knots()[0].plan.x, p2.x0);
        costs.push(out.cost + out.barrier);
    }
    let mut full = knots.clone();
    let mut ws = Workspace::new(&mut full, &mut log);
    ws.shift(10);
    let warm = Settings {
        warm_start: true,
        ..Settings::default()
    };
    let best = solve(&p2, &warm, &mut ws, &mut Silent);
    assert_eq!(best.status, Status::Converged);
    let optimum = best.cost + best.barrier;
    // each step brings the merit closer to the optimum's
    assert!(costs.windows(2).all(|w| w[1] <= w[0]), "{costs:?}");
    assert!(
        (costs[2] - optimum).abs() < 1e-3 * optimum,
        "{costs:?} against {optimum}"
    );
    // no steps asked, no plan stored: statuses, not panics
    let mut ws = Workspace::new(&mut full, &mut log);
    assert!(matches!(
        solve_real_time(&p2, &Settings::default(), 0, &mut ws, &mut Silent).status,
        Status::InvalidSetup(_)
    ));
    let mut empty = vec![Knot::default(); p2.knots()];
    let mut ws = Workspace::new(&mut empty, &mut log);
    let out = solve_real_time(&p2, &Settings::default(), 1, &mut ws, &mut Silent);
    assert_ne!(out.status, Status::Converged);
    assert!(
        dynamics_gap(&p2, ws.knots()) < 1e-9,
        "a trajectory whatever the status"
    );
}

/// Where the real-time test below starts its replan.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Start {
    OnThePlan,
    OverInputBounds,
    OverAStateBound,
}

/// A real-time replan whose projection starts over a state bound takes its
/// steps at the continuation's second barrier stage; one within every
/// bound, or over input bounds alone, at the last (solver.md §8). Beside
/// the last stage's `eps`, the relaxation a violated start needs prices a
/// violation a thousandth as much, and the steps keep a state bound's
/// violation long after the start forced it.
#[test]
fn real_time_steps_from_over_a_state_bound_take_the_second_stage() {
    let (p, knots) = plan();
    let s = Settings::default();
    let j = CONSTRAINTS
        .iter()
        .position(|c| c.name == "airspeed_max")
        .unwrap();
    let over = |x: &State, u: &Input| {
        physical_violation(&p.model, &p.limits, &(*x).into(), &(*u).into())[j]
    };
    let mut fast = knots[10].plan.x;
    while over(&fast, &knots[10].plan.u) < 1.0 {
        fast[state::EV] += 0.05;
    }
    // the projection's feedback pushes the first knots under load_factor_min
    let mut low = knots[10].plan.x;
    low[state::EZ] -= 0.3;
    low[state::EV] -= 0.1;
    let soft = s.delta_initial * s.delta_factor;
    let second = (s.eps_initial * s.eps_factor, soft);
    let mut log = vec![IterationRecord::default(); 10];
    for (x0, case) in [
        (knots[10].plan.x, Start::OnThePlan),
        (low, Start::OverInputBounds),
        (fast, Start::OverAStateBound),
    ] {
        let p2 = p.advance(10, &x0).unwrap();
        let mut shifted = knots.clone();
        let mut ws = Workspace::new(&mut shifted, &mut log);
        ws.shift(10);
        let out = solve_real_time(&p2, &s, 3, &mut ws, &mut Silent);
        assert!(
            matches!(out.status, Status::IterationLimit | Status::Converged),
            "{case:?}: {out:?}"
        );
        // the last time over airspeed_max [s]
        let last_over = ws
            .knots()
            .iter()
            .enumerate()
            .filter(|(_, kn)| over(&kn.plan.x, &kn.plan.u) > 1e-6)
            .map(|(k, _)| p2.time(k))
            .fold(0.0, f64::max);
        eprintln!(
            "{case:?}: eps {} delta {} over until {last_over} s",
            out.eps, out.delta
        );
        match case {
            Start::OverAStateBound => {
                assert_eq!((out.eps, out.delta), second, "{out:?}");
                assert!(
                    last_over > 0.0 && last_over < 3.0,
                    "over until {last_over} s"
                );
            }
            Start::OverInputBounds => {
                assert_eq!((out.eps, out.delta), (s.eps_final, soft), "{out:?}")
            }
            Start::OnThePlan => {
                assert_eq!(out.eps, s.eps_final, "{out:?}");
                assert!(out.delta < soft, "{out:?}");
            }
        }
        if case != Start::OverAStateBound {
            assert_eq!(last_over, 0.0, "{case:?}");
        }
    }
}

/// A real-time replan whose projection breaks the ground bound only after
/// its own touchdown takes its steps at the last barrier stage, and its
/// plan lands. After the touchdown the UAV rides the deck, a few
/// centimetres under the bound is contact, and at the second stage's `eps`
/// the ground barrier would hold the plan `sqrt(eps / Q_ez)`, 0.32 m, above
/// the deck until the horizon's end (solver.md §8). Built here by lowering
/// the stored plan 3 cm under the deck from a second after its touchdown.
#[test]
fn real_time_steps_over_the_ground_after_the_touchdown_stay_at_the_last_stage() {
    use rdv_core::solution::touchdown_knot;
    let (p, knots) = plan();
    let s = Settings::default();
    let mut low = knots.clone();
    let touchdown = touchdown_knot(&p, &low).unwrap();
    for kn in low.iter_mut().skip(touchdown + 10) {
        kn.plan.x[state::EZ] = 0.03;
    }
    let p2 = p.advance(10, &low[10].plan.x).unwrap();
    let mut log = vec![IterationRecord::default(); 10];
    let mut ws = Workspace::new(&mut low, &mut log);
    ws.shift(10);
    let out = solve_real_time(&p2, &s, 3, &mut ws, &mut Silent);
    assert!(
        matches!(out.status, Status::IterationLimit | Status::Converged),
        "{out:?}"
    );
    assert_eq!(out.eps, s.eps_final, "{out:?}");
    let k = touchdown_knot(&p2, ws.knots()).unwrap();
    assert!(p2.time(k) < p.time(touchdown) + 1.0, "touchdown late");
    let highest = ws.knots()[k..]
        .iter()
        .map(|kn| -kn.plan.x[state::EZ])
        .fold(f64::MIN, f64::max);
    assert!(highest < 0.1, "floats {highest} m above the deck");
}

/// The monitor names the first tolerance a touchdown misses.
#[test]
fn the_monitor_names_the_tolerance_missed() {
    let tol = Touchdown::default();
    let ok = Rendezvous {
        time: 60.0,
        e_x: 0.1,
        e_y: -0.2,
        e_chi: 0.01,
        e_v: 0.05,
    };
    assert_eq!(check(Some(&ok), 0.5, &tol), None);
    assert_eq!(check(None, 0.5, &tol), Some(Miss::NoTouchdown));
    assert_eq!(
        check(Some(&Rendezvous { e_x: -0.6, ..ok }), 0.5, &tol),
        Some(Miss::Longitudinal(-0.6))
    );
    assert_eq!(
        check(Some(&Rendezvous { e_y: 0.7, ..ok }), 0.5, &tol),
        Some(Miss::Lateral(0.7))
    );
    assert_eq!(
        check(Some(&Rendezvous { e_v: 0.8, ..ok }), 0.5, &tol),
        Some(Miss::Speed(0.8))
    );
    assert_eq!(
        check(Some(&Rendezvous { e_chi: 0.1, ..ok }), 0.5, &tol),
        Some(Miss::Course(0.1))
    );
    assert_eq!(check(Some(&ok), 1.5, &tol), Some(Miss::SinkRate(1.5)));
    assert!(matches!(
        check(
            Some(&Rendezvous {
                e_x: f64::NAN,
                ..ok
            }),
            0.5,
            &tol
        ),
        Some(Miss::Longitudinal(_))
    ));
    assert!(check(Some(&ok), f64::NAN, &tol).is_some(), "NaN is a miss");
}

/// From a banked descent 3 m above the ground, the climb-out levels the
/// wings and climbs to the safe height without touching the ground.
#[test]
fn the_go_around_climbs_out() {
    let (p, knots) = plan();
    let k = knots
        .iter()
        .position(|kn| kn.plan.x[state::EZ] > -3.0)
        .unwrap();
    let mut x = knots[k].plan.x;
    x[state::EPHI] = 0.2;
    let g = GoAround::default();
    let dt = 0.02;
    let mut lowest = f64::INFINITY;
    for _ in 0..(60.0 / dt) as usize {
        let u = climb_out(&p.model, &p.limits, &g, &x, &p.model.wind);
        x = rdv_core::rk4::step(&p.model, &x, &u, dt);
        lowest = lowest.min(-x[state::EZ]);
    }
    assert!(lowest > 1.0, "lowest {lowest} m");
    assert!(
        (-x[state::EZ] - g.safe_height).abs() < 2.0,
        "{} m",
        -x[state::EZ]
    );
    assert!(x[state::EPHI].abs() < 0.01);
    let air = p.model.air_data_at(&x.into(), &p.model.wind).airspeed;
    assert!((air - g.airspeed).abs() < 0.5, "{air} m/s");
}

/// From a shallow descent at 20 m, at and well above the target airspeed
/// (seed 17 of moderate turbulence, where the climb-out once held zero
/// thrust because the estimated airspeed was 19.4 m/s and sank into the
/// ground), the climb-out climbs at once, at a climb angle the thrust can
/// hold: the airspeed settles near its target, never far below it.
#[test]
fn the_go_around_climbs_from_a_fast_descent() {
    let (p, knots) = plan();
    let k = knots
        .iter()
        .position(|kn| kn.plan.x[state::EZ] > -20.0)
        .unwrap();
    let g = GoAround::default();
    for airspeed in [16.6, 19.4] {
        let mut x = knots[k].plan.x;
        x[state::EGAMMA] = -0.08;
        // the airspeed asked (the ground speed moved along the course)
        for _ in 0..5 {
            let air = p.model.air_data_at(&x.into(), &p.model.wind).airspeed;
            x[state::EV] += airspeed - air;
        }
        let dt = 0.02;
        let start = -x[state::EZ];
        let (mut lowest, mut slowest) = (f64::INFINITY, f64::INFINITY);
        let mut reached = None;
        for i in 0..(60.0 / dt) as usize {
            let u = climb_out(&p.model, &p.limits, &g, &x, &p.model.wind);
            assert!(
                i > 0 || u[0] > 0.5,
                "{airspeed} m/s: thrust {} N at the start",
                u[0]
            );
            x = rdv_core::rk4::step(&p.model, &x, &u, dt);
            lowest = lowest.min(-x[state::EZ]);
            let air = p.model.air_data_at(&x.into(), &p.model.wind).airspeed;
            if i as f64 * dt > 5.0 {
                slowest = slowest.min(air);
            }
            if reached.is_none() && -x[state::EZ] >= g.safe_height {
                reached = Some(i as f64 * dt);
            }
        }
        assert!(
            lowest > start - 1.0,
            "{airspeed} m/s: sank from {start} m to {lowest} m"
        );
        assert!(
            slowest > g.airspeed - 1.0,
            "{airspeed} m/s: airspeed fell to {slowest} m/s"
        );
        let t = reached.expect("never reached the safe height");
        assert!(t < 30.0, "{airspeed} m/s: {t} s to the safe height");
        let air = p.model.air_data_at(&x.into(), &p.model.wind).airspeed;
        assert!(
            (air - g.airspeed).abs() < 0.5,
            "{airspeed} m/s: ends at {air} m/s"
        );
    }
}

/// Replans fall due at whole periods into the plan in force, not at its
/// start nor its end, not below the commit height, and never with
/// replanning off.
#[test]
fn replans_fall_due_at_whole_periods() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let (mut a, mut b) = (
        vec![Knot::default(); p.knots()],
        vec![Knot::default(); p.knots()],
    );
    for (replanning, due) in [
        (Replanning::RealTime { iterations: 1 }, true),
        (Replanning::Off, false),
    ] {
        let memory = LoopMemory {
            plan: &mut a,
            spare: &mut b,
            log: &mut [],
        };
        let settings = LoopSettings {
            replanning,
            ..LoopSettings::default()
        };
        let (onboard, _) =
            OnboardLoop::new(p, Settings::default(), settings, memory, &mut Silent).unwrap();
        let x = p.x0;
        assert!(!onboard.replan_due(0.0, &x));
        assert_eq!(onboard.replan_due(1.0, &x), due);
        assert_eq!(onboard.replan_due(7.0, &x), due);
        assert!(!onboard.replan_due(1.02, &x));
        assert!(!onboard.replan_due(p.time(p.steps), &x));
        // below the commit height the plan in force is flown to touchdown;
        // a non-finite height is not below it (that replan fails, counted)
        let floor = settings.commit_height;
        let at_height = |h: f64| {
            let mut x = p.x0;
            x[state::EZ] = -h;
            x
        };
        assert_eq!(onboard.replan_due(7.0, &at_height(floor)), due);
        assert!(!onboard.replan_due(7.0, &at_height(0.9 * floor)));
        assert!(!onboard.replan_due(7.0, &at_height(0.0)));
        assert_eq!(onboard.replan_due(7.0, &at_height(f64::NAN)), due);
    }
    // a period that is not a whole number of steps is refused, named
    let memory = LoopMemory {
        plan: &mut a,
        spare: &mut b,
        log: &mut [],
    };
    let settings = LoopSettings {
        replan_period: 0.15,
        ..LoopSettings::default()
    };
    let err = OnboardLoop::new(p, Settings::default(), settings, memory, &mut Silent)
        .err()
        .unwrap();
    assert!(
        format!("{err:?}").contains("onboard.replan_period_s"),
        "{err:?}"
    );
    let _ = State::zeros();
}

/// Three failed replans in a row abort the landing above the commit
/// height, and not below it, where a climb-out is more dangerous than the
/// touchdown (solver.md §8).
#[test]
fn failed_replans_abort_only_above_the_commit_height() {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let (mut a, mut b) = (
        vec![Knot::default(); p.knots()],
        vec![Knot::default(); p.knots()],
    );
    let settings = LoopSettings::default();
    let at_height = |h: f64| {
        let mut x = State::zeros();
        x[state::EZ] = -h;
        x
    };
    for (height, aborts) in [(0.3, false), (settings.commit_height, true), (20.0, true)] {
        let memory = LoopMemory {
            plan: &mut a,
            spare: &mut b,
            log: &mut [],
        };
        let (mut onboard, _) =
            OnboardLoop::new(p, Settings::default(), settings, memory, &mut Silent).unwrap();
        // a non-finite estimate: each replan fails
        let bad = State::from_element(f64::NAN);
        for k in 1..=settings.max_failed_replans {
            let r = onboard.replan(k as f64, &bad, &p.model.wind, &mut Silent);
            assert!(!r.used);
        }
        assert_eq!(
            onboard.stats().consecutive_failures,
            settings.max_failed_replans
        );
        let mode = onboard.monitor(4.0, &at_height(height));
        assert_eq!(mode != Mode::Tracking, aborts, "{height} m: {mode:?}");
    }
}
