//! The road-limited desired speed (`DesiredSpeed::RoadLimited`,
//! docs/envelope.md): the desired curve of model.md §7, never faster than
//! the road's speed limit, its arc length and descent integrated in time.

#![allow(clippy::unwrap_used)]

use rdv_core::desired::Descent;
use rdv_core::problem::Problem;
use rdv_core::road_speed::{RoadSpeedLimit, LATERAL_FRACTION};
use rdv_core::scenario::{DesiredSpeed, Horizon, Scenario};

fn road_limited(mut sc: Scenario) -> Scenario {
    sc.desired_speed = DesiredSpeed::RoadLimited;
    sc
}

/// Times every 0.1 s over the scenario's horizon for `k_aggr`.
fn times(sc: &Scenario, k_aggr: f64) -> impl Iterator<Item = f64> {
    let n = (sc.horizon_time(k_aggr) / 0.1) as usize;
    (0..=n).map(|i| i as f64 * 0.1)
}

/// Where the limit never binds, the integrated curve is model.md §7's
/// closed form to the midpoint rule's accuracy.
#[test]
fn a_limit_that_never_binds_gives_the_closed_form() {
    let mut paper = Scenario::turn90();
    // a friction circle so wide that 18 m/s is far inside it on the arc
    paper.limits.ugv_accel_max = 1000.0;
    let limited = road_limited(paper);
    for k in [0.0, 0.5, 1.0] {
        let (a, b) = (paper.descent(k), limited.descent(k));
        // (the crossing interpolated linearly within a 0.05 s sub-step)
        assert!(
            (a.rendezvous_time - b.rendezvous_time).abs() < 1e-5,
            "{k}: {} {}",
            a.rendezvous_time,
            b.rendezvous_time
        );
        for t in times(&paper, k) {
            let (va, za, sa) = a.speed_height_arc_length(t);
            let (vb, zb, sb) = b.speed_height_arc_length(t);
            // the midpoint rule's global error, O((a h)^2) relative with
            // a = (v_f - v0) / s_r and h = 0.05 s: under 1e-7 of the distance
            assert!((sa - sb).abs() <= 1e-7 * sa, "{k} {t}: {sa} {sb}");
            assert!(
                (za - zb).abs() < 1e-5 && (va - vb).abs() < 1e-6,
                "{k} {t}: {za} {zb} {va} {vb}"
            );
        }
    }
}

/// turn90's 35 m arc at the paper's 18 m/s asks 9.3 m/s^2 of a 3 m/s^2
/// friction circle; the limited curve keeps to `f_lat a_max` everywhere,
/// its arc length's rate is its speed, its height follows its distance, and
/// it arrives later.
#[test]
fn the_limited_curve_stays_in_the_friction_circle_and_is_consistent() {
    let sc = road_limited(Scenario::turn90());
    let a_max = sc.limits.ugv_accel_max;
    let limit = RoadSpeedLimit::new(&sc.path, a_max);
    for k in [0.0, 0.5, 1.0] {
        let d: Descent = sc.descent(k);
        let paper = Scenario::turn90().descent(k);
        assert!(d.rendezvous_time > paper.rendezvous_time + 1.0, "{k}");
        let mut slowest = f64::INFINITY;
        let mut integral = d.arc_length(0.0);
        for t in times(&sc, k) {
            let (v, z, s) = d.speed_height_arc_length(t);
            let kappa = sc.path.curvature(s).abs();
            assert!(
                v * v * kappa <= LATERAL_FRACTION * a_max * (1.0 + 1e-9),
                "{k} {t}"
            );
            assert!(v <= limit.speed(s) * (1.0 + 1e-12), "{k} {t}");
            slowest = slowest.min(v);
            // the arc length is the integral of the speed (trapezoids of
            // 0.01 s between the 0.1 s samples; both rules' errors, 1e-5 of
            // the distance driven)
            let fine: f64 = (0..10)
                .map(|j| {
                    let (t0, t1) = (t + 0.01 * j as f64, t + 0.01 * (j + 1) as f64);
                    0.005 * (d.speed_height(t0).0 + d.speed_height(t1).0)
                })
                .sum();
            integral += fine;
            let s_next = d.arc_length(t + 0.1);
            assert!(
                (s_next - integral).abs() < 1e-5 * s_next,
                "{k} {t}: {s_next} {integral}"
            );
            let sigma = d.distance_since_start(t);
            let expected = if sigma < d.s_r {
                d.spec.z0 - sigma * d.gamma_d.sin()
            } else {
                0.0
            };
            assert!((z - expected).abs() < 1e-12, "{k} {t}");
        }
        // the arc's own limit, sqrt(0.8 * 3 * 35) = 9.17 m/s, is reached
        assert!((slowest - (LATERAL_FRACTION * a_max * 35.0).sqrt()).abs() < 1e-9);
        // the descent ends where the curve has flown s_r
        let sigma = d.distance_since_start(d.spec.t_m + d.rendezvous_time);
        assert!((sigma - d.s_r).abs() < 1e-4, "{k}: {sigma} {}", d.s_r);
    }
}

/// The integration restarts at each stored point: the curve is continuous
/// across them.
#[test]
fn the_limited_curve_is_continuous_across_its_stored_points() {
    let d = road_limited(Scenario::turn90()).descent(0.5);
    for i in 1..60 {
        let t = i as f64 * rdv_core::desired::ANCHOR_INTERVAL;
        let (before, at) = (d.arc_length(t - 1e-9), d.arc_length(t));
        assert!((at - before).abs() < 1e-6, "{t}: {before} {at}");
    }
}

/// A straight road has no limit: the closed form, to the bit; the
/// presets keep model.md §7's speed; the problem's desired state carries
/// the limited speed and arc length.
#[test]
fn the_presets_keep_the_closed_form_and_the_problem_takes_the_limited_one() {
    assert_eq!(Scenario::straight().desired_speed, DesiredSpeed::Descent);
    assert_eq!(Scenario::turn90().desired_speed, DesiredSpeed::Descent);
    let straight = Scenario::straight();
    assert_eq!(
        road_limited(straight).descent(0.5).rendezvous_time,
        straight.descent(0.5).rendezvous_time
    );
    let sc = road_limited(Scenario::turn90());
    let p = Problem::new(&sc, 0.5).unwrap();
    for k in (0..p.knots()).step_by(37) {
        let t = p.time(k);
        let (x, _) = p.desired(t);
        let (v, z, s) = p.descent.speed_height_arc_length(t);
        assert_eq!([x[7], x[2], x[8]], [v, z, s], "{k}");
    }
    for name in ["descent", "road_limited", "vehicle_limited"] {
        assert_eq!(DesiredSpeed::from_name(name).unwrap().name(), name);
    }
    assert_eq!(DesiredSpeed::from_name("fast"), None);
}

/// The limited curve is integrated over 1024 s: a longer horizon is
/// refused, naming it.
#[test]
fn a_horizon_beyond_the_integrated_curve_is_refused() {
    let mut sc = road_limited(Scenario::turn90());
    sc.horizon = Horizon::Fixed(1100.0);
    let e = rdv_core::validate::scenario(&sc, 0.5).unwrap_err();
    assert_eq!(e.field, "horizon");
    assert_eq!(e.value, 1100.0);
    sc.desired_speed = DesiredSpeed::Descent;
    assert!(rdv_core::validate::scenario(&sc, 0.5).is_ok());
}
