use super::*;
use crate::path::{Path, Segment};
use crate::wind::Wind;
use core::f64::consts::FRAC_PI_4;

fn check(a: &Assessment, kind: CheckKind) -> Check {
    *a.checks.iter().find(|c| c.kind == kind).unwrap()
}

fn verdicts(a: &Assessment) -> [Verdict; CHECKS] {
    a.checks.map(|c| c.verdict)
}

/// A tailwind of `speed` along the straight scenario's 45-degree course.
fn tailwind(speed: f64) -> Scenario {
    let mut sc = Scenario::straight();
    let c = speed * libm::cos(FRAC_PI_4);
    sc.wind = Wind {
        north: c,
        east: c,
        down: 0.0,
    };
    sc
}

#[test]
fn the_checks_are_in_kind_order() {
    let a = assess(&Scenario::straight(), 0.5);
    let kinds = [
        CheckKind::StartAirspeed,
        CheckKind::CruiseAirspeed,
        CheckKind::DesiredAirspeed,
        CheckKind::FinalAirspeed,
        CheckKind::Descent,
        CheckKind::DescentInWind,
        CheckKind::HeightLoss,
        CheckKind::Horizon,
        CheckKind::UgvStart,
        CheckKind::UgvCurves,
        CheckKind::UgvPlannedSpeed,
        CheckKind::PathLength,
    ];
    assert_eq!(a.checks.map(|c| c.kind), kinds);
}

#[test]
fn the_paper_straight_scenario_passes_every_check() {
    for k in [0.0, 0.5] {
        let a = assess(&Scenario::straight(), k);
        assert_eq!(verdicts(&a), [Verdict::Pass; CHECKS], "k = {k}: {a:?}");
    }
    // k = 1 asks the zero-thrust glide of v_max (model.md §7): at the slower
    // airspeeds of the descent's second half that is steeper than their glide
    let a = assess(&Scenario::straight(), 1.0);
    assert!(a.passed());
    let w = check(&a, CheckKind::DescentInWind);
    assert_eq!(w.verdict, Verdict::Warning, "{w:?}");
    assert!(w.value < w.allowed[0] && w.fix[0] > Scenario::straight().descent(1.0).gamma_d);
}

#[test]
fn a_tailwind_flattens_the_glide_and_the_descent_asked_warns() {
    // the envelope family's case 217: 5.7 m/s of tailwind, 183 m, k = 0.9
    let mut sc = tailwind(5.7);
    sc.uav0.position[2] = -183.0;
    sc.s_f = 2101.0;
    let a = assess(&sc, 0.9);
    let w = check(&a, CheckKind::DescentInWind);
    assert_eq!(w.verdict, Verdict::Warning, "{w:?}");
    // about 4.5 deg asked over the ground where the slow air over the wing
    // (about 12 m/s at the descent's middle) glides at about 3.1 deg
    assert_eq!(w.value, sc.descent(0.9).gamma_d);
    assert!(w.value < -0.078 && w.allowed[0] > -0.056, "{w:?}");
    assert!((w.fix[0] - 12.1).abs() < 0.3, "{w:?}");
    // into the same wind the air over the wing is faster and its glide
    // steeper: the descent is a glide
    sc.wind = tailwind(-5.7).wind;
    let into = check(&assess(&sc, 0.9), CheckKind::DescentInWind);
    assert_eq!(into.verdict, Verdict::Pass, "{into:?}");
}

/// The steady zero-thrust flight path \[rad\] of model.md §2 at ground speed
/// `v` along `chi` in `wind`, wings level: `dv/dt = 0` with the lift of
/// `d gamma / dt = 0`, by bisection.
fn steady_glide(sc: &Scenario, v: f64, chi: f64) -> f64 {
    let u = &sc.uav;
    let dv = |gamma: f64| {
        let va = air_data(v, chi, gamma, &sc.wind).airspeed;
        let q = 0.5 * u.air_density * va * va * u.wing_area;
        let cl = u.mass * u.gravity * libm::cos(gamma) / q;
        let (dv, dgamma, _) = crate::model::uav_rates(u, &sc.wind, v, gamma, chi, 0.0, 0.0, cl);
        assert!(dgamma.abs() < 1e-12, "{dgamma}");
        dv
    };
    let (mut lo, mut hi) = (-0.3, 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        // steeper than the glide, gravity outruns the drag: dv > 0
        if dv(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_glide_is_the_models_steady_zero_thrust_flight_and_ignores_vertical_wind() {
    let chi = FRAC_PI_4;
    for (along, down) in [
        (0.0, 0.0),
        (5.7, -1.0),
        (5.7, 1.0),
        (-5.7, 0.6),
        (-5.7, -0.6),
    ] {
        let mut sc = tailwind(along);
        sc.wind.down = down;
        for v in [14.0, 18.0, 22.0] {
            let exact = steady_glide(&sc, v, chi);
            let (airspeed, glide) = in_wind(&sc, v, chi, exact);
            // the small-angle form, level-flight lift: within 0.03 deg
            assert!(
                (glide - exact).abs() < 5e-4,
                "{along} {down} {v}: {glide} {exact}"
            );
            assert!(airspeed > 8.0);
            // the vertical wind moves the glide only through the airspeed:
            // under 0.2 deg for 1 m/s, where carrying the UAV with the air
            // would move it by 4 deg at 14 m/s
            sc.wind.down = 0.0;
            let still = steady_glide(&sc, v, chi);
            sc.wind.down = down;
            assert!(
                (exact - still).abs() < 3e-3,
                "{along} {down} {v}: {exact} {still}"
            );
        }
    }
}

#[test]
fn a_height_no_glide_can_lose_within_the_horizon_fails() {
    let mut sc = Scenario::straight();
    sc.horizon = Horizon::Fixed(120.0);
    let ok = check(&assess(&sc, 0.5), CheckKind::HeightLoss);
    assert_eq!(ok.verdict, Verdict::Pass, "{ok:?}");
    // the steepest sink is about 1.6 m/s: 2000 m take over 20 minutes
    sc.uav0.position[2] = -2000.0;
    sc.s_f = 40_000.0;
    let h = check(&assess(&sc, 0.5), CheckKind::HeightLoss);
    assert_eq!(h.verdict, Verdict::Fail, "{h:?}");
    let sink = steepest_sink(&sc);
    assert!(sink > 1.0 && sink < 2.5, "{sink}");
    assert!((h.fix[0] - h.value / sink).abs() < 1e-9);
}

#[test]
fn a_vertical_wind_neither_helps_nor_hinders_the_height_loss() {
    // model.md §2 keeps no air-mass sink: only the ground speed's energy
    // changes by drag. The envelope family's 43 starts that this check
    // refused in rising air were refused by a sink it counted wrongly.
    let mut sc = Scenario::straight();
    sc.uav0.position[2] = -300.0;
    sc.s_f = 3442.0;
    let still = check(&assess(&sc, 0.5), CheckKind::HeightLoss);
    assert_eq!(still.verdict, Verdict::Pass, "{still:?}");
    let mut bounds = [0.0; 2];
    for (bound, down) in bounds.iter_mut().zip([-1.0, 1.0]) {
        sc.wind.down = down;
        let h = check(&assess(&sc, 0.5), CheckKind::HeightLoss);
        assert_eq!(h.verdict, Verdict::Pass, "{down}: {h:?}");
        // the bound grows with |w| (the fastest ground speed), not with w_z
        assert!(h.allowed[1] >= still.allowed[1], "{down}: {h:?} {still:?}");
        *bound = h.allowed[1];
    }
    assert_eq!(bounds[0], bounds[1]);
}

#[test]
fn turn90_passes_with_its_forced_start_and_its_lagging_turn_as_warnings() {
    let a = assess(&Scenario::turn90(), 0.5);
    assert!(a.passed());
    // 18 m/s into a 4.33 m/s headwind: 22.5 m/s of airspeed (model.md §5)
    let start = check(&a, CheckKind::StartAirspeed);
    assert_eq!(start.verdict, Verdict::Warning);
    assert!((start.value - 22.5).abs() < 0.05, "{start:?}");
    assert_eq!(
        check(&a, CheckKind::CruiseAirspeed).verdict,
        Verdict::Warning
    );
    // the 35 m turn at the planned 18 m/s asks 9.3 m/s^2; braking first, 10.2 m/s fits
    let planned = check(&a, CheckKind::UgvPlannedSpeed);
    assert_eq!(planned.verdict, Verdict::Warning);
    assert_eq!(planned.segment, Some(1));
    assert!((planned.fix[1] - libm::sqrt(3.0 * 35.0)).abs() < 1e-9);
    assert_eq!(check(&a, CheckKind::UgvCurves).verdict, Verdict::Pass);
}

/// The desired curve's airspeed: turn90's start is its worst knot (the
/// cruise into the headwind); with the road-limited desired speed the
/// 35 m turn, at 9.17 m/s of ground speed, is worse: below `v_min`.
#[test]
fn the_desired_airspeed_finds_the_knot_the_uav_cannot_fly_over_the_ugv() {
    let sc = Scenario::turn90();
    let a = assess(&sc, 0.5);
    let (desired, cruise) = (
        check(&a, CheckKind::DesiredAirspeed),
        check(&a, CheckKind::CruiseAirspeed),
    );
    assert_eq!(desired.verdict, Verdict::Warning);
    assert!(
        (desired.value - cruise.value).abs() < 1e-9,
        "{desired:?} {cruise:?}"
    );
    assert_eq!(desired.segment, Some(0));
    let mut limited = sc;
    limited.desired_speed = crate::scenario::DesiredSpeed::RoadLimited;
    let d = check(&assess(&limited, 0.5), CheckKind::DesiredAirspeed);
    // the worst knot is at the turn's exit: the limit holds for half the
    // transition beyond the arc, and the course is now east, downwind
    assert_eq!((d.verdict, d.segment), (Verdict::Warning, Some(2)), "{d:?}");
    assert!(d.value < sc.limits.airspeed_min, "{d:?}");
    // the slowest knot flies the arc's limit, sqrt(0.8 a_max r); its fix
    // is the ground speed of v_min there, in the wind, and more
    let v_arc = libm::sqrt(0.8 * 3.0 * 35.0);
    assert!(d.fix[0] > v_arc && d.fix[1] > d.fix[0], "{d:?}");
    let (dm, _, s) = limited.descent(0.5).speed_height_arc_length(0.0);
    assert!(dm > v_arc && s == 0.0);
    // a wind that makes every knot fly: the straight scenario passes
    for k in [0.0, 0.5, 1.0] {
        let c = check(
            &assess(&Scenario::straight(), k),
            CheckKind::DesiredAirspeed,
        );
        assert_eq!(c.verdict, Verdict::Pass, "{k}: {c:?}");
        assert!(c.value >= 12.0 && c.value <= 20.0);
    }
}

#[test]
fn an_eleven_metre_tailwind_fails_at_the_start_and_at_the_touchdown() {
    let a = assess(&tailwind(11.0), 0.5);
    assert!(!a.passed());
    // 18 m/s ground speed with 11 m/s behind: 7 m/s of air, under the 11.4 m/s stall
    let start = check(&a, CheckKind::StartAirspeed);
    assert_eq!(start.verdict, Verdict::Fail);
    assert!((start.value - 7.0).abs() < 1e-6, "{start:?}");
    assert!(stall_speed(&tailwind(11.0)) > 11.0);
    // v_f = 13.8 leaves 2.8 m/s of air; 23 to 31 m/s of ground speed would do
    let fin = check(&a, CheckKind::FinalAirspeed);
    assert_eq!(fin.verdict, Verdict::Fail);
    assert!((fin.value - 2.8).abs() < 1e-6, "{fin:?}");
    assert!((fin.fix[0] - 23.0).abs() < 1e-6 && (fin.fix[1] - 31.0).abs() < 1e-6);
}

#[test]
fn a_start_between_the_stall_speed_and_the_minimum_airspeed_is_a_forced_violation() {
    // 18 m/s ground speed, 6.3 m/s of tailwind: 11.7 m/s of air
    let sc = tailwind(6.3);
    let start = check(&assess(&sc, 0.5), CheckKind::StartAirspeed);
    assert!(start.value > stall_speed(&sc) && start.value < sc.limits.airspeed_min);
    assert_eq!(start.verdict, Verdict::Warning);
}

#[test]
fn a_start_below_the_stall_speed_fails() {
    let mut sc = Scenario::straight();
    sc.uav0.speed = 5.0;
    let start = check(&assess(&sc, 0.5), CheckKind::StartAirspeed);
    assert_eq!(start.verdict, Verdict::Fail);
    assert!(start.value < stall_speed(&sc));
}

#[test]
fn the_ground_speed_fixes_give_the_airspeed_limits_in_any_wind() {
    for (i, (speed, dir)) in [
        (0.0, 0.0),
        (4.0, 1.0),
        (8.0, 2.5),
        (10.0, -2.0),
        (11.9, 0.7),
    ]
    .into_iter()
    .enumerate()
    {
        let mut sc = Scenario::straight();
        sc.wind = Wind {
            north: speed * libm::cos(dir),
            east: speed * libm::sin(dir),
            down: 0.0,
        };
        let chi = 0.3 * i as f64;
        let (_, [lo, hi]) = airspeed_along(&sc, 15.0, chi);
        let at = |v: f64| air_data(v, chi, 0.0, &sc.wind).airspeed;
        assert!((at(hi) - sc.limits.airspeed_max).abs() < 1e-9, "{i}");
        if lo > 0.0 {
            assert!((at(lo) - sc.limits.airspeed_min).abs() < 1e-9, "{i}");
        }
    }
}

#[test]
fn a_horizon_short_of_the_rendezvous_fails_and_names_the_horizon_it_needs() {
    let mut sc = Scenario::straight();
    sc.horizon = Horizon::Fixed(60.0);
    let h = check(&assess(&sc, 0.5), CheckKind::Horizon);
    assert_eq!(h.verdict, Verdict::Fail);
    let need = 50.0 + sc.descent(0.5).rendezvous_time + HORIZON_MARGIN;
    assert_eq!(h.allowed[0], need);
    assert_eq!(h.fix[0], need);
    sc.horizon = Horizon::Fixed(need);
    assert_eq!(
        check(&assess(&sc, 0.5), CheckKind::Horizon).verdict,
        Verdict::Pass
    );
}

#[test]
fn a_descent_steeper_than_the_bound_fails_and_its_fix_is_the_limit() {
    let mut sc = Scenario::straight();
    sc.uav0.position[2] = -500.0;
    let a = assess(&sc, 0.5);
    let d = check(&a, CheckKind::Descent);
    assert_eq!(d.verdict, Verdict::Fail);
    // k = 1 flies the glide at v_max, within the bound whatever the height
    assert_eq!(
        check(&assess(&sc, 1.0), CheckKind::Descent).verdict,
        Verdict::Pass
    );
    // at the fix's s_f, gamma_d sits on the bound
    sc.s_f = d.fix[0];
    let gamma_d = sc.descent(0.5).gamma_d;
    assert!(
        (gamma_d - sc.limits.flight_path_min).abs() < 1e-12,
        "{gamma_d}"
    );
}

fn arcs_from_start(count: usize, lead_in: f64) -> Scenario {
    let mut sc = Scenario::straight();
    let mut segs = [Segment::Straight { length: 5000.0 }; 32];
    let mut n = 0;
    if lead_in > 0.0 {
        segs[0] = Segment::Straight { length: lead_in };
        n = 1;
    }
    for s in segs.iter_mut().skip(n).take(count) {
        *s = Segment::Arc {
            radius: 100.0,
            angle: 1f64.to_radians(),
        };
    }
    n += count;
    segs[n] = Segment::Straight { length: 5000.0 };
    sc.path = Path::new(&segs[..=n], [0.0, 0.0], FRAC_PI_4, 1.0).unwrap();
    sc
}

#[test]
fn a_road_that_starts_on_a_curve_too_tight_for_the_start_speed_fails() {
    // 18 m/s on 100 m: 3.24 m/s^2 against a 3 m/s^2 friction circle
    let a = assess(&arcs_from_start(31, 0.0), 0.5);
    let s = check(&a, CheckKind::UgvStart);
    assert_eq!(s.verdict, Verdict::Fail);
    assert!((s.value - 3.24).abs() < 1e-9, "{s:?}");
    assert!((s.fix[1] - libm::sqrt(300.0)).abs() < 1e-9);
    assert_eq!(check(&a, CheckKind::UgvCurves).verdict, Verdict::Fail);
    // with 100 m to brake in, it passes
    let a = assess(&arcs_from_start(30, 100.0), 0.5);
    assert_eq!(check(&a, CheckKind::UgvStart).verdict, Verdict::Pass);
    assert_eq!(check(&a, CheckKind::UgvCurves).verdict, Verdict::Pass);
    assert_eq!(
        check(&a, CheckKind::UgvPlannedSpeed).verdict,
        Verdict::Warning
    );
}

#[test]
fn a_tight_curve_too_close_to_brake_for_fails_with_the_speed_that_would_do() {
    let mut sc = Scenario::straight();
    let segs = [
        Segment::Straight { length: 20.0 },
        Segment::Arc {
            radius: 30.0,
            angle: 1.0,
        },
        Segment::Straight { length: 5000.0 },
    ];
    sc.path = Path::new(&segs, [0.0, 0.0], FRAC_PI_4, 1.0).unwrap();
    let c = check(&assess(&sc, 0.5), CheckKind::UgvCurves);
    assert_eq!(c.verdict, Verdict::Fail);
    assert_eq!(c.segment, Some(1));
    // braking at 3 m/s^2 for the 35 m to the arc's middle
    let s_mid = 20.0 + 15.0;
    assert!(
        (c.value - (324.0 - 6.0 * s_mid) / 30.0).abs() < 1e-9,
        "{c:?}"
    );
    sc.ugv_speed0 = c.fix[1];
    let c = check(&assess(&sc, 0.5), CheckKind::UgvCurves);
    assert!((c.value - 3.0).abs() < 1e-9, "{c:?}");
}

#[test]
fn a_short_road_is_a_warning_and_nan_never_passes() {
    let mut sc = Scenario::straight();
    sc.path = Path::new(
        &[Segment::Straight { length: 100.0 }],
        [0.0, 0.0],
        FRAC_PI_4,
        10.0,
    )
    .unwrap();
    let a = assess(&sc, 0.5);
    assert_eq!(check(&a, CheckKind::PathLength).verdict, Verdict::Warning);
    assert!(a.passed());
    sc.v_f = f64::NAN;
    let a = assess(&sc, 0.5);
    assert!(!a.passed());
    assert!(a.failures().any(|c| c.kind == CheckKind::FinalAirspeed));
}
