//! The envelope family's property test (issue 22): on a small family of
//! generated scenarios (fixed seed, `dt = 0.2`), no solve ever reports
//! `converged` with a constraint violated beyond what its start forces,
//! with a non-finite number in its trajectory, with a decrement above the
//! tolerance or with a barrier that is a penalty rather than a sum of
//! `eps`-weighted logarithms; `certify` never finds a converged
//! trajectory infeasible; and a status that is not `converged` is not
//! `infeasible` without naming a violated constraint. The full family and
//! its table: `cargo run --release -p rdv-cli --example family`
//! (docs/envelope.md).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rdv_cli::certify::{CertifyOptions, Verdict};
use rdv_cli::family::{case, run, Case, DesiredCurve, Finding};
use rdv_cli::scenario_file::InitialTrajectory;
use rdv_core::assessment::{assess, CheckKind, Verdict as AssessVerdict};
use rdv_core::pronto::Status;
use rdv_core::scenario::{DesiredSpeed, Scenario};

const SEED: u64 = 22;
const CASES: u64 = 10;
const MAX_ITERATIONS: usize = 80;

#[test]
fn no_generated_case_is_reported_converged_untruthfully() {
    let (mut solved, mut converged) = (0, 0);
    for i in 0..CASES {
        // an iteration budget, not a time budget: the same stops on any machine
        let mut c = case(SEED, i, 0.2, DesiredCurve::default()).unwrap();
        c.file.solver.max_time_s = None;
        c.file.solver.max_iterations = MAX_ITERATIONS;
        let mut o = run(c).unwrap();
        let forced = o.finding.forced();
        let Finding::Solved { status, .. } = o.finding.clone() else {
            continue;
        };
        solved += 1;
        let sol = o.solution.as_mut().unwrap();
        let violated = sol
            .report
            .stats
            .iter()
            .filter(|s| s.violated_knots > 0)
            .count();
        let what = format!("case {i} ({:?}): {:?}", o.case.road, sol.outcome);
        match status {
            Status::Converged => {
                converged += 1;
                assert!(sol.first_non_finite().is_none(), "{what}");
                assert!(forced || violated == 0, "{what}: {violated} violated");
                let o2 = sol.outcome;
                let merit = (o2.cost + o2.barrier).abs().max(1.0);
                assert!(o2.decrement <= sol.settings.tolerance * merit, "{what}");
                assert!(o2.barrier.abs() < 1e3, "{what}");
                let cert = sol.certify(&CertifyOptions::default()).verdict;
                let relaxed = sol.certificate_relaxed.as_ref().map(|c| c.verdict);
                assert!(
                    cert != Verdict::Infeasible
                        || relaxed.is_some_and(|v| v != Verdict::Infeasible),
                    "{what}: certify says {cert:?}, relaxed {relaxed:?}"
                );
            }
            Status::Infeasible => assert!(violated > 0, "{what}"),
            _ => {}
        }
    }
    // the family is mostly inside the envelope: the test tests solves, and
    // converged ones
    assert!(solved >= CASES as usize / 2, "{solved} of {CASES} solved");
    assert!(converged >= 2, "{converged} of {solved} converged");
}

#[test]
fn a_case_is_the_same_whenever_it_is_drawn() {
    let a = case(SEED, 7, 0.1, DesiredCurve::Flyable).unwrap();
    let b = case(SEED, 7, 0.1, DesiredCurve::Flyable).unwrap();
    assert_eq!(a.file, b.file);
    assert_eq!(a.k_aggr.to_bits(), b.k_aggr.to_bits());
    assert_ne!(
        case(SEED, 8, 0.1, DesiredCurve::Flyable).unwrap().file,
        a.file
    );
}

/// Solves case 53 of seed 22 (the paper's desired curve; four arcs, 6.2
/// m/s of wind, from 25 m) at `dt = 0.1` from the initial trajectory
/// `initial`, with an iteration budget: its status and iterations.
fn case_53(initial: InitialTrajectory) -> (Status, usize) {
    let mut c = case(SEED, 53, 0.1, DesiredCurve::Paper).unwrap();
    c.file.solver.max_time_s = None;
    c.file.solver.max_iterations = 100;
    c.file.solver.initial = initial;
    let o = run(c).unwrap();
    let sol = o.solution.unwrap();
    (sol.outcome.status, sol.outcome.iterations)
}

#[test]
fn a_curved_road_converges_from_the_projected_desired_curve() {
    // the projection of the desired curve follows the road; the straight
    // flight of model.md §8 leaves the UAV far off it after the first arc,
    // and the continuation spends its budget pulling it back
    // (docs/envelope.md: 36 against 187 iterations on 2026-12-18; since
    // the docking constraint is scaled by its bound, 2026-12-24, the
    // straight start converges within the budget too, in 52)
    let (status, projected) = case_53(InitialTrajectory::Projected);
    assert_eq!(status, Status::Converged, "{projected} iterations");
    assert!(projected <= 50, "{projected} iterations");
    let (_, straight) = case_53(InitialTrajectory::Straight);
    assert!(straight > projected, "{straight} against {projected}");
}

#[test]
fn a_last_stage_stall_at_a_saddle_steps_off_it_and_converges() {
    // case 15 (the paper's desired curve; a 66 s zero-thrust glide): its
    // last stage's Gauss-Newton direction finds no decrease after 17
    // iterations, where the full-curvature sweep is not positive definite;
    // a step along the negative curvature there takes it on to the optimum
    // (docs/envelope.md "What the stalls are": 42 iterations at 117.584645
    // on 2026-12-25, against a stall at 117.830130)
    let mut c = case(SEED, 15, 0.1, DesiredCurve::Paper).unwrap();
    c.file.solver.max_time_s = None;
    c.file.solver.max_iterations = 100;
    let o = run(c).unwrap();
    let sol = o.solution.unwrap();
    let out = &sol.outcome;
    assert_eq!(out.status, Status::Converged, "{out:?}");
    assert!(out.iterations <= 50, "{} iterations", out.iterations);
    assert!(
        (out.cost - 117.584645).abs() < 1e-6 * 117.6,
        "cost {}",
        out.cost
    );
}

/// Case `i` of the family (`dt = 0.2`) drawn for two desired curves, each
/// with its core scenario, checked to be the same draws: the same
/// `k_aggr`, wind and road.
fn twin_cases(i: u64, a: DesiredCurve, b: DesiredCurve) -> [(Case, Scenario); 2] {
    let [ca, cb] = [a, b].map(|d| case(SEED, i, 0.2, d).unwrap());
    assert_eq!(ca.k_aggr.to_bits(), cb.k_aggr.to_bits(), "case {i}");
    let same_draws = (&ca.file.wind, &ca.file.ugv) == (&cb.file.wind, &cb.file.ugv);
    assert!(same_draws, "case {i}");
    [ca, cb].map(|c| {
        let (sc, _) = c.file.to_core().unwrap();
        (c, sc)
    })
}

/// Whether the pre-check's `kind` warns or refuses on `sc` at `k_aggr`.
fn warns(sc: &Scenario, k_aggr: f64, kind: CheckKind) -> bool {
    assess(sc, k_aggr)
        .checks
        .iter()
        .any(|c| c.kind == kind && c.verdict != AssessVerdict::Pass)
}

#[test]
fn the_flyable_desired_curve_draws_the_same_cases_and_cruises_within_the_limits() {
    let (mut steep_paper, mut steep_flyable) = (0, 0);
    for i in 0..100 {
        let [(f, fc), (p, pc)] = twin_cases(i, DesiredCurve::Flyable, DesiredCurve::Paper);
        // the same draws: only v0 and gamma_1's airspeed differ
        assert_eq!(f.file.uav_initial, p.file.uav_initial);
        assert_eq!(fc.v0, fc.uav0.speed, "case {i}");
        assert_eq!(fc.glide_airspeed, 1.15 * fc.limits.airspeed_min);
        assert_eq!(pc.glide_airspeed, pc.limits.airspeed_max);
        let k = f.k_aggr;
        // the cruise is the start's pace: it warns only where the start does
        assert_eq!(
            warns(&fc, k, CheckKind::CruiseAirspeed),
            warns(&fc, k, CheckKind::StartAirspeed),
            "case {i}"
        );
        steep_paper += usize::from(warns(&pc, k, CheckKind::DescentInWind));
        steep_flyable += usize::from(warns(&fc, k, CheckKind::DescentInWind));
    }
    // gamma_1 at the approach airspeed: far fewer descents steeper than the glide
    assert!(
        steep_flyable * 4 < steep_paper,
        "{steep_flyable} against {steep_paper}"
    );
}

#[test]
fn the_road_limited_desired_curve_plans_every_arc_inside_the_friction_circle() {
    use rdv_cli::family::Road;
    let (mut planned_flyable, mut planned_limited) = (0, 0);
    for i in 0..100 {
        // the same case but for the desired speed's rule
        let [(r, rc), (f, fc)] = twin_cases(i, DesiredCurve::RoadLimited, DesiredCurve::Flyable);
        assert_eq!(rc.desired_speed, DesiredSpeed::RoadLimited);
        assert_eq!(fc.glide_airspeed, rc.glide_airspeed);
        let planned = |sc| {
            *assess(sc, r.k_aggr)
                .checks
                .iter()
                .find(|c| c.kind == CheckKind::UgvPlannedSpeed)
                .unwrap()
        };
        let (pr, pf) = (planned(&rc), planned(&fc));
        // at most f_lat a_max on every arc the UGV is planned to reach
        assert_eq!(pr.verdict, AssessVerdict::Pass, "case {i}: {pr:?}");
        assert!(
            pr.value <= 0.8 * rc.limits.ugv_accel_max * (1.0 + 1e-9),
            "case {i}"
        );
        planned_flyable += usize::from(pf.verdict != AssessVerdict::Pass);
        planned_limited += usize::from(pr.verdict != AssessVerdict::Pass);
        // on a straight road the desired curve is the closed form, to the bit
        if r.road == Road::Straight {
            assert_eq!(
                rc.descent(r.k_aggr).rendezvous_time,
                fc.descent(f.k_aggr).rendezvous_time
            );
        }
    }
    assert_eq!(planned_limited, 0);
    assert!(planned_flyable > 20, "{planned_flyable}");
}

#[test]
fn the_vehicle_limited_desired_curve_keeps_the_ugvs_and_closes_the_uavs_lead() {
    use rdv_core::lead::{CLOSING_SPEED, ENVELOPE_TIME};
    let (mut warned_road, mut warned_vehicle, mut led) = (0, 0, 0);
    for i in 0..100 {
        // the same case but for the desired speed's rule
        let [(v, vc), (r, rc)] =
            twin_cases(i, DesiredCurve::VehicleLimited, DesiredCurve::RoadLimited);
        assert_eq!(vc.desired_speed, DesiredSpeed::VehicleLimited);
        let (dv, dr) = (vc.descent(v.k_aggr), rc.descent(r.k_aggr));
        // the UGV's curve is the road-limited one: to the bit where both
        // are integrated, and to the midpoint rule's accuracy on a straight
        // road (where the road-limited curve keeps the closed form)
        if v.road == rdv_cli::family::Road::Straight {
            let (a, b) = (dv.rendezvous_time, dr.rendezvous_time);
            assert!((a - b).abs() < 1e-5 * b, "case {i}: {a} {b}");
        } else {
            assert_eq!(dv.rendezvous_time, dr.rendezvous_time, "case {i}");
        }
        // the lead is closed by the rendezvous, to within the envelope's
        // lag, and is under a centimetre at the horizon's end
        let t_r = vc.t_m + dv.rendezvous_time;
        let at = dv.point(t_r).lead;
        assert!(at.abs() <= CLOSING_SPEED * ENVELOPE_TIME, "case {i}: {at}");
        let end = dv.point(vc.horizon_time(v.k_aggr)).lead;
        assert!(end.abs() < 0.01, "case {i}: {end}");
        let largest = (0..200)
            .map(|j| dv.point(t_r * j as f64 / 200.0).lead.abs())
            .fold(0.0, f64::max);
        led += usize::from(largest > 1.0);
        warned_road += usize::from(warns(&rc, r.k_aggr, CheckKind::DesiredAirspeed));
        warned_vehicle += usize::from(warns(&vc, v.k_aggr, CheckKind::DesiredAirspeed));
    }
    // most cases lead somewhere (79 of 100), and the UAV's own desired
    // speed warns on far fewer (17 against 45 road-limited)
    assert!(led > 50, "{led}");
    assert!(
        2 * warned_vehicle < warned_road,
        "{warned_vehicle} {warned_road}"
    );
}
