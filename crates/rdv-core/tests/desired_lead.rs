//! The vehicle-limited desired speed (`DesiredSpeed::VehicleLimited`,
//! docs/envelope.md): the road-limited curve for the UGV, and the UAV's
//! desired ground speed held to what it can fly, so that it leads or trails
//! the UGV and closes the gap by the predicted rendezvous.

#![allow(clippy::unwrap_used)]

use rdv_core::desired::Descent;
use rdv_core::lead::{envelope, AIRSPEED_MARGIN, CLOSING_SPEED, ENVELOPE_TIME};
use rdv_core::model::state;
use rdv_core::problem::Problem;
use rdv_core::scenario::{DesiredSpeed, Scenario};
use rdv_core::wind::air_data;

fn with(mut sc: Scenario, d: DesiredSpeed) -> Scenario {
    sc.desired_speed = d;
    sc
}

/// turn90 in a 6 m/s wind from the south-west: the UGV slows to 9.2 m/s
/// on its turn, which the UAV cannot fly in the tailwind after it.
fn windy_turn() -> Scenario {
    let mut sc = Scenario::turn90();
    sc.wind.north = 4.2;
    sc.wind.east = 4.2;
    with(sc, DesiredSpeed::VehicleLimited)
}

/// Times every 0.1 s over the scenario's horizon for `k_aggr`.
fn times(sc: &Scenario, k_aggr: f64) -> impl Iterator<Item = f64> {
    let n = (sc.horizon_time(k_aggr) / 0.1) as usize;
    (0..=n).map(|i| i as f64 * 0.1)
}

/// The lead does not move the UGV: its curve and the rendezvous time are
/// the road-limited ones, to the bit.
#[test]
fn the_ugvs_curve_is_the_road_limited_one() {
    let sc = windy_turn();
    let road = with(sc, DesiredSpeed::RoadLimited);
    for k in [0.0, 0.5, 1.0] {
        let (a, b) = (road.descent(k), sc.descent(k));
        assert_eq!(a.rendezvous_time, b.rendezvous_time, "{k}");
        for t in times(&sc, k) {
            let (pa, pb) = (a.point(t), b.point(t));
            assert_eq!(
                [pa.ugv_speed, pa.height, pa.arc_length],
                [pb.ugv_speed, pb.height, pb.arc_length],
                "{k} {t}"
            );
            assert_eq!((pa.lead, pa.uav_speed), (0.0, pa.ugv_speed));
        }
    }
}

/// Away from its envelope the UAV's desired airspeed is inside the band
/// `[(1 + m) v_min, (1 - m) v_max]`; the lead is the integral of the speed
/// difference; on this road it builds to tens of metres, is held to the
/// envelope and closed by the predicted rendezvous, and decays after it.
#[test]
fn the_uav_flies_its_band_and_closes_the_lead_by_the_rendezvous() {
    let sc = windy_turn();
    let l = &sc.limits;
    let band = [
        (1.0 + AIRSPEED_MARGIN) * l.airspeed_min,
        (1.0 - AIRSPEED_MARGIN) * l.airspeed_max,
    ];
    for k in [0.0, 0.5, 1.0] {
        let d: Descent = sc.descent(k);
        let t_r = d.spec.t_m + d.rendezvous_time;
        let (mut largest, mut integral) = (0.0f64, d.point(0.0).lead);
        for t in times(&sc, k) {
            let p = d.point(t);
            largest = largest.max(p.lead.abs());
            let room = envelope(t_r - t) - p.lead.abs();
            // the UAV flies the road's course where it is, on the road ahead
            let chi = sc.path.heading_at(p.arc_length + p.lead);
            let va = air_data(p.uav_speed, chi, 0.0, &sc.wind).airspeed;
            // farther from the envelope than the band's speeds can close in tau_e
            if room > 20.0 * ENVELOPE_TIME {
                assert!(
                    va >= band[0] - 1e-9 && va <= band[1] + 1e-9
                        || (p.uav_speed - p.ugv_speed).abs() < 1e-12,
                    "{k} {t}: {va}"
                );
            }
            // never beyond the envelope by more than it moves in tau_e
            assert!(room > -2.0 * ENVELOPE_TIME - 1e-9, "{k} {t}: {room}");
            // trapezoids of 0.01 s between the 0.1 s samples, against the
            // curve's midpoint rule in 0.05 s steps: both rules' errors,
            // 1.1e-4 of the largest lead at most here (its rate has kinks
            // where the band or the envelope takes over, and changes with
            // tau_e = 0.5 s near the envelope)
            let fine: f64 = (0..10)
                .map(|j| {
                    let (t0, t1) = (t + 0.01 * j as f64, t + 0.01 * (j + 1) as f64);
                    let (a, b) = (d.point(t0), d.point(t1));
                    0.005 * (a.uav_speed - a.ugv_speed + b.uav_speed - b.ugv_speed)
                })
                .sum();
            integral += fine;
            let next = d.point(t + 0.1).lead;
            let tol = 3e-4 * largest.max(10.0);
            assert!((next - integral).abs() < tol, "{k} {t}: {next} {integral}");
        }
        assert!(largest > 10.0, "{k}: {largest}");
        // closed at the rendezvous to less than the envelope's lag c tau_e
        // (1.5 m), then decaying with tau_e
        let at = d.point(t_r).lead;
        assert!(at.abs() < CLOSING_SPEED * ENVELOPE_TIME, "{k}: {at}");
        let later = d.point(t_r + 10.0).lead;
        assert!((later - at * (-10.0 / ENVELOPE_TIME).exp()).abs() < 1e-3 * at.abs().max(1.0));
    }
}

/// Where the UGV's speed is flyable everywhere (the straight scenario
/// without wind), the lead stays zero and the curve is the closed form
/// of model.md §7 to the midpoint rule's accuracy.
#[test]
fn a_flyable_ugv_speed_needs_no_lead() {
    let mut paper = Scenario::straight();
    paper.wind.north = 0.0;
    paper.wind.east = 0.0;
    let sc = with(paper, DesiredSpeed::VehicleLimited);
    for k in [0.0, 0.5, 1.0] {
        let (a, b) = (paper.descent(k), sc.descent(k));
        for t in times(&sc, k) {
            let (pa, pb) = (a.point(t), b.point(t));
            assert_eq!((pb.lead, pb.uav_speed), (0.0, pb.ugv_speed), "{k} {t}");
            assert!((pa.arc_length - pb.arc_length).abs() <= 1e-7 * pa.arc_length);
        }
    }
}

/// The problem's desired state puts the UAV on the road `lead` ahead of
/// the UGV: mapped back to inertial coordinates it is at the road's point
/// and course there, its speed difference is `e_v`, and on a straight
/// stretch `e_x` is the lead itself.
#[test]
fn the_problem_puts_the_uav_on_the_road_ahead() {
    let sc = windy_turn();
    let p = Problem::new(&sc, 0.5).unwrap();
    let (mut led, mut turning) = (0, 0);
    for k in 0..p.knots() {
        let t = p.time(k);
        let (x, _) = p.desired(t);
        let d = p.descent.point(t);
        assert_eq!(
            [x[state::EV], x[state::VG], x[state::SG]],
            [d.uav_speed - d.ugv_speed, d.ugv_speed, d.arc_length]
        );
        let (uav, _) = p.model.to_inertial(&x.into());
        let ahead = sc.path.position(d.arc_length + d.lead);
        let chi = sc.path.heading_at(d.arc_length + d.lead);
        let miss = (uav.position[0] - ahead[0]).hypot(uav.position[1] - ahead[1]);
        assert!(miss < 1e-6, "{k}: {miss}");
        let course = rdv_core::model::principal_angle(uav.course - chi);
        assert!(course.abs() < 1e-12, "{k}: {course}");
        if (sc.path.heading_at(d.arc_length) - chi).abs() < 1e-12 {
            assert!((x[state::EX] - d.lead).abs() < 1e-6 && x[state::EY].abs() < 1e-6);
        } else {
            turning += 1;
        }
        led += usize::from(d.lead.abs() > 1.0);
    }
    assert!(led > 100 && turning > 10, "{led} {turning}");
    assert_eq!(
        DesiredSpeed::from_name("vehicle_limited"),
        Some(DesiredSpeed::VehicleLimited)
    );
}

/// A cursor gives the bits of a fresh query, at increasing knot times (as
/// the solver asks) and at times out of order.
#[test]
fn a_cursor_gives_the_bits_of_a_fresh_query() {
    use rdv_core::desired::CurveCursor;
    let sc = windy_turn();
    for k in [0.0, 1.0] {
        let d = sc.descent(k);
        let mut c = CurveCursor::default();
        for i in 0..2500 {
            let t = i as f64 * 0.1;
            assert_eq!(d.point_from(&mut c, t), d.point(t), "{k} {t}");
        }
        for t in [
            50.0, 10.0, 10.05, 10.0, 190.0, 3.999_999, 4.0, -1.0, 0.0, 1e5, 7.3,
        ] {
            assert_eq!(d.point_from(&mut c, t), d.point(t), "{k} {t}");
        }
    }
}
