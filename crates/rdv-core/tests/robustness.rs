//! Property-based robustness of the solver (issue 3): random winds, heights,
//! aggressiveness and steps on the straight path never panic, always give a
//! status, and any returned trajectory satisfies the dynamics; so do warm
//! replans after random disturbances and wind changes; non-finite inputs are
//! rejected with the field named, and the input retrim leaves the inputs as
//! they were under a non-finite wind.

#![allow(clippy::unwrap_used)]

mod common;
use proptest::prelude::*;
use rdv_core::model::state;
use rdv_core::problem::Problem;
use rdv_core::pronto::{solve, IterationRecord, Knot, Settings, Silent, Status, Workspace};
use rdv_core::scenario::Scenario;
use rdv_core::solution::dynamics_gap;
use rdv_core::wind::Wind;

/// The straight k_aggr 0.5 plan the replanning properties start from.
fn plan() -> &'static (Problem, Vec<Knot>) {
    common::solve::straight_plan()
}

/// Solves `p` from `knots` (warm-started with `warm`) on a budget that keeps
/// the property tests short: any status is acceptable, and a returned
/// trajectory meets the dynamics at a finite cost.
fn solve_on_a_budget(p: &Problem, knots: &mut [Knot], warm: bool) -> Result<(), TestCaseError> {
    let mut log = vec![IterationRecord::default(); 64];
    let mut ws = Workspace::new(knots, &mut log);
    let settings = Settings {
        max_iterations: 25,
        warm_start: warm,
        ..Settings::default()
    };
    let out = solve(p, &settings, &mut ws, &mut Silent);
    if out.status.has_trajectory() {
        let gap = dynamics_gap(p, ws.knots());
        prop_assert!(gap < 1e-9, "gap {gap:e} with status {:?}", out.status);
        prop_assert!(out.cost.is_finite());
    }
    Ok(())
}

/// The straight scenario in a wind of `wind_speed` \[m/s\] from the
/// direction `wind_dir` \[rad\] (north-east-down), starting `height` \[m\]
/// up, on a grid of `dt` \[s\].
fn straight_in(wind_speed: f64, wind_dir: f64, height: f64, k_aggr: f64, dt: f64) -> Problem {
    let mut sc = Scenario::straight();
    sc.wind = Wind {
        north: wind_speed * wind_dir.cos(),
        east: wind_speed * wind_dir.sin(),
        down: 0.0,
    };
    sc.uav0.position[2] = -height;
    sc.dt = dt;
    Problem::new(&sc, k_aggr).unwrap()
}

/// A case the property below found in CI (2026-12-24): the 25-iteration
/// budget ends the feasibility phase on its 10 s window, and the initial
/// inputs rolled out open-loop beyond it left the finite numbers 54 s into
/// the 172 s horizon, yet the status was `iteration_limit` (a promise of a
/// trajectory). The horizon beyond the window is now projected when the
/// roll-out diverges, and a trajectory that is not finite is a numerical
/// failure.
#[test]
fn a_feasibility_phase_cut_short_by_the_budget_leaves_a_trajectory() {
    let p = straight_in(
        7.856745110765626,
        0.39017294866500773,
        99.52346599523536,
        0.4104985648667336,
        0.06418725181776268,
    );
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 64];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let settings = Settings {
        max_iterations: 25,
        ..Settings::default()
    };
    let out = solve(&p, &settings, &mut ws, &mut Silent);
    assert_eq!(out.status, Status::IterationLimit);
    assert_eq!(
        out.feasibility_iterations, 25,
        "the budget ends the feasibility phase"
    );
    assert_eq!(dynamics_gap(&p, ws.knots()), 0.0);
    assert!(out.cost.is_finite());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_straight_cases_always_return_a_status(
        wind_speed in 0.0f64..8.0,
        wind_dir in -3.2f64..3.2,
        height in 20.0f64..120.0,
        k_aggr in 0.0f64..=1.0,
        dt in 0.05f64..0.2,
    ) {
        let p = straight_in(wind_speed, wind_dir, height, k_aggr, dt);
        let mut knots = vec![Knot::default(); p.knots()];
        solve_on_a_budget(&p, &mut knots, false)?;
    }

    #[test]
    fn warm_replans_after_random_disturbances_always_return_a_status(
        ahead in 1usize..200,
        higher in -3.0f64..3.0,
        slower in -2.0f64..2.0,
        north in -2.0f64..2.0,
        east in -2.0f64..2.0,
    ) {
        let (p, planned) = plan();
        let mut x = planned[ahead].plan.x;
        x[state::EZ] -= higher;
        x[state::EV] -= slower;
        let mut p2 = p.advance(ahead, &x).unwrap();
        p2.model.wind.north += north;
        p2.model.wind.east += east;
        let mut knots = planned.clone();
        let mut ws = Workspace::new(&mut knots, &mut []);
        ws.shift(ahead);
        ws.retrim(&p.model, &p2.model.wind);
        solve_on_a_budget(&p2, &mut knots, true)?;
    }

    #[test]
    fn a_non_finite_wind_leaves_the_inputs_as_they_were(
        k in 0usize..1000,
        which in 0usize..3,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let (p, planned) = plan();
        let mut w = p.model.wind;
        match which {
            0 => w.north = bad,
            1 => w.east = bad,
            _ => w.down = bad,
        }
        let (x, u) = (planned[k].plan.x.into(), planned[k].plan.u.into());
        prop_assert_eq!(p.model.retrim(&w, &x, &u), u);
    }
}

/// Every kind of non-finite number, in every kind of field, is refused by name
/// (exhaustive: 8 fields x 3 values, not a random sample).
#[test]
fn non_finite_numbers_are_rejected() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for which in 0..8 {
            let mut sc = Scenario::straight();
            let field = match which {
                0 => {
                    sc.wind.north = bad;
                    ("wind.north", None)
                }
                1 => {
                    sc.uav.mass = bad;
                    ("uav.mass", None)
                }
                2 => {
                    sc.uav0.position[2] = bad;
                    ("uav0.down", None)
                }
                3 => {
                    sc.dt = bad;
                    ("dt", None)
                }
                4 => {
                    sc.limits.roll_max = bad;
                    ("limits.roll_max", None)
                }
                5 => {
                    sc.weights.q[3] = bad;
                    ("weights.q", Some(3))
                }
                6 => {
                    sc.v_f = bad;
                    ("v_f", None)
                }
                _ => {
                    sc.s_f = bad;
                    ("s_f", None)
                }
            };
            let e = Problem::new(&sc, 0.5).unwrap_err();
            assert_eq!((e.field, e.index), field, "{bad} in field {which}");
        }
    }
}
