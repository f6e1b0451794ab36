//! The feasibility pre-check (docs/feasibility.md): necessary conditions a
//! scenario must meet before a solve can succeed, each with its numbers, so
//! that a problem no trajectory can solve is explained before solving
//! rather than discovered by failing.
//!
//! Each [`Check`] compares one quantity with its allowed range and gives
//! the range of the scenario value that would pass (the fix). A
//! [`Verdict::Fail`] is a proof that no trajectory meets the constraints
//! (or that the desired curve cannot be flown within them); a
//! [`Verdict::Warning`] is a start or a request the solver handles but the
//! user should know of (a violation the feasibility phase absorbs, a plan
//! that must lag the desired curve).

use crate::desired::{glide_angle, CurveCursor, Descent};
use crate::scenario::{Horizon, Scenario};
use crate::wind::{air_data, ground_speed_for_airspeed};

/// Time the horizon must extend beyond the predicted rendezvous
/// `t_m + T_r,d` \[s\]: the touchdown is found within it and the terminal
/// cost does not pull on the descent.
pub const HORIZON_MARGIN: f64 = 5.0;

/// The checks, in the order [`Assessment::checks`] holds them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckKind {
    /// The UAV's airspeed at the start \[m/s\]: allowed the airspeed
    /// limits; below the stall speed at the minimum load factor (the first
    /// knot's lift coefficient and load factor cannot both be met by any
    /// input) it fails, elsewhere outside the limits it is a forced
    /// violation the feasibility phase handles (a warning).
    /// `fix`: the range of the start ground speed that gives an airspeed in
    /// the limits.
    StartAirspeed,
    /// The airspeed of the cruise speed `v0` along the UGV's heading at the
    /// start, in the wind \[m/s\]: outside the limits the plan cannot follow
    /// the desired curve and lags it (a warning). `fix`: the range of `v0`.
    CruiseAirspeed,
    /// The airspeed of level flight at the UAV's desired ground speed along
    /// the road, in the wind, at every knot from the start to the
    /// predicted rendezvous \[m/s\]: the UAV over the desired UGV, or its
    /// own speed with a lead
    /// ([`DesiredSpeed::VehicleLimited`](crate::scenario::DesiredSpeed)).
    /// Outside the limits the UAV cannot fly its desired curve there, and
    /// the plan leads, trails or weaves (a warning): a tailwind over a UGV
    /// slowed for an arc ([`DesiredSpeed::RoadLimited`](crate::scenario::DesiredSpeed)),
    /// or a cruise out of the limits. `value`: the knot's airspeed farthest
    /// outside the limits (or nearest them); `segment`: the path segment
    /// there; `fix`: the range of desired ground speed there that flies.
    DesiredAirspeed,
    /// The airspeed of the touch-down speed `v_f` along the UGV's heading
    /// at the predicted rendezvous, in the wind \[m/s\]: outside the limits
    /// the UAV cannot match the desired landing speed (fails). `fix`: the
    /// range of `v_f`.
    FinalAirspeed,
    /// The desired flight path angle `gamma_d` of model.md §7 \[rad\]:
    /// steeper than the flight-path bound, the start height cannot be lost
    /// along the planned descent (fails). `fix`: the range of `s_f` \[m\].
    Descent,
    /// The ground flight path angle `gamma_d` the desired descent asks
    /// \[rad\], against the zero-thrust glide of model.md §2 at the
    /// airspeed of its start and of its middle in the wind (the point of
    /// the shallower glide): steeper than that glide, the UAV cannot descend as
    /// planned without shedding energy in turns, and the plan lags the
    /// desired curve or weaves (a warning). `allowed`: the glide angle
    /// there; `fix[0]`: the airspeed there \[m/s\].
    DescentInWind,
    /// The height to lose \[m\] (less what speeding up to `v_max` downwind
    /// absorbs): above what the steepest sink at zero thrust of model.md §2
    /// (any airspeed in the limits, the load factor at its maximum, the
    /// ground speed at its largest) loses within the horizon, no trajectory
    /// reaches the ground in time (fails). `fix`: the range of the horizon
    /// `T` \[s\].
    HeightLoss,
    /// The horizon `T` \[s\]: it must cover `t_m + T_r,d +`
    /// [`HORIZON_MARGIN`] (fails). `fix`: the range of `T`.
    Horizon,
    /// The UGV's lateral acceleration at its start, `|sigma(0)| v_G0^2`
    /// \[m/s^2\]: above the friction circle's radius no input meets the
    /// friction circle at the first knot (fails). `fix`: the range of the
    /// UGV's start speed.
    UgvStart,
    /// The least lateral acceleration the UGV can have at the middle of the
    /// worst arc, braking at the friction limit from its start speed,
    /// `|sigma| max(v_G0^2 - 2 a_max s, 0)` \[m/s^2\] (fails above the
    /// friction circle). `segment`: the arc. `fix`: the range of the UGV's
    /// start speed.
    UgvCurves,
    /// The lateral acceleration at the planned speed (the desired arc
    /// length's rate, model.md §7) at the middle of the worst arc within the
    /// horizon \[m/s^2\]: above the friction circle the UGV must slow below
    /// the plan and the rendezvous lags the desired one (a warning).
    /// `segment`: the arc. `fix`: the range of the speed on that arc.
    UgvPlannedSpeed,
    /// The arc length the UGV is planned to drive within the horizon \[m\]:
    /// beyond the path's length its last segment is continued (a warning).
    PathLength,
}

/// Number of checks.
pub const CHECKS: usize = 12;

/// What a check found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the allowed range.
    Pass,
    /// Outside it, but the solver handles it (see the kind).
    Warning,
    /// No trajectory can meet the constraints, or the desired curve cannot
    /// be flown: a solve would fail or mislead.
    Fail,
}

/// One necessary condition and its numbers (units per [`CheckKind`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Check {
    /// Which condition.
    pub kind: CheckKind,
    /// What it found.
    pub verdict: Verdict,
    /// The checked quantity.
    pub value: f64,
    /// The range `[lo, hi]` it must lie in to pass.
    pub allowed: [f64; 2],
    /// The path segment it concerns (curvature checks; 0-based).
    pub segment: Option<usize>,
    /// The range of the scenario value named by the kind that would pass
    /// (NaN bounds where none would).
    pub fix: [f64; 2],
}

/// The pre-check of one scenario at one aggressiveness index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assessment {
    /// Every check, in [`CheckKind`] order.
    pub checks: [Check; CHECKS],
}

impl Assessment {
    /// Whether no check failed.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.verdict != Verdict::Fail)
    }

    /// The failed checks.
    pub fn failures(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| c.verdict == Verdict::Fail)
    }
}

/// Pass if `value` lies in `allowed`, else `outside`.
fn verdict(value: f64, allowed: [f64; 2], outside: Verdict) -> Verdict {
    if value >= allowed[0] && value <= allowed[1] {
        Verdict::Pass
    } else {
        outside
    }
}

/// Airspeed \[m/s\] of level flight at ground speed `v` along heading `chi`,
/// and the ground speeds along it that keep the airspeed in the limits
/// (the forward roots of the wind triangle, [`ground_speed_for_airspeed`]).
fn airspeed_along(sc: &Scenario, v: f64, chi: f64) -> (f64, [f64; 2]) {
    let air = air_data(v, chi, 0.0, &sc.wind);
    let root = |va| ground_speed_for_airspeed(va, chi, &sc.wind);
    // a crosswind above v_min makes every airspeed exceed it; one above
    // v_max leaves no ground speed
    let lo = root(sc.limits.airspeed_min).unwrap_or(0.0).max(0.0);
    let hi = root(sc.limits.airspeed_max).unwrap_or(f64::NAN);
    (air.airspeed, [lo, hi])
}

/// The stall speed at the minimum load factor \[m/s\]:
/// `sqrt(2 n_min m g / (rho S C_L,max))`.
pub fn stall_speed(sc: &Scenario) -> f64 {
    let (u, l) = (&sc.uav, &sc.limits);
    libm::sqrt(
        2.0 * l.load_factor_min * u.mass * u.gravity
            / (u.air_density * u.wing_area * l.lift_coefficient_max),
    )
}

fn start_airspeed(sc: &Scenario) -> Check {
    let a = &sc.uav0;
    let air = air_data(a.speed, a.course, a.flight_path, &sc.wind);
    let allowed = [sc.limits.airspeed_min, sc.limits.airspeed_max];
    let (_, fix) = airspeed_along(sc, a.speed, a.course);
    let outside = if air.airspeed < stall_speed(sc) {
        Verdict::Fail
    } else {
        Verdict::Warning
    };
    Check {
        kind: CheckKind::StartAirspeed,
        verdict: verdict(air.airspeed, allowed, outside),
        value: air.airspeed,
        allowed,
        segment: None,
        fix,
    }
}

fn cruise_airspeed(sc: &Scenario) -> Check {
    let (va, fix) = airspeed_along(sc, sc.v0, sc.path.heading_at(0.0));
    let allowed = [sc.limits.airspeed_min, sc.limits.airspeed_max];
    Check {
        kind: CheckKind::CruiseAirspeed,
        verdict: verdict(va, allowed, Verdict::Warning),
        value: va,
        allowed,
        segment: None,
        fix,
    }
}

/// Knots the desired airspeed is checked at, at most (a longer grid is
/// sampled at this many evenly spaced times).
const AIRSPEED_SAMPLES: f64 = 20_000.0;

/// The index of the path segment that holds arc length `s` \[m\] (the
/// last one beyond the path's end).
fn segment_at(sc: &Scenario, s: f64) -> usize {
    let mut end = 0.0;
    let count = sc.path.segments().len();
    for (i, seg) in sc.path.segments().iter().enumerate() {
        end += seg.length();
        if s < end {
            return i;
        }
    }
    count.saturating_sub(1)
}

fn desired_airspeed(sc: &Scenario, d: &Descent) -> Check {
    let allowed = [sc.limits.airspeed_min, sc.limits.airspeed_max];
    let t_end = sc.t_m + d.rendezvous_time;
    let n = libm::ceil(t_end / sc.dt).min(AIRSPEED_SAMPLES);
    let n = if n >= 1.0 { n as usize } else { 0 };
    // (margin to the nearer limit, airspeed, arc length, ground speed, course)
    let mut worst = (f64::INFINITY, f64::NAN, 0.0, 0.0, 0.0);
    let mut cursor = CurveCursor::default();
    for k in 0..=n {
        let t = if n == 0 {
            0.0
        } else {
            t_end * k as f64 / n as f64
        };
        // the UAV's desired ground speed and course: the UGV's, or its own
        // on the road ahead with a lead
        let p = d.point_from(&mut cursor, t);
        let s = p.arc_length + p.lead;
        let (v, chi) = (p.uav_speed, sc.path.heading_at(s));
        let va = air_data(v, chi, 0.0, &sc.wind).airspeed;
        let margin = (va - allowed[0]).min(allowed[1] - va);
        // a NaN margin is the worst of all
        if margin < worst.0 || margin.is_nan() {
            worst = (margin, va, s, v, chi);
            if margin.is_nan() {
                break;
            }
        }
    }
    let (_, va, s, v, chi) = worst;
    Check {
        kind: CheckKind::DesiredAirspeed,
        verdict: verdict(va, allowed, Verdict::Warning),
        value: va,
        allowed,
        segment: Some(segment_at(sc, s)),
        fix: airspeed_along(sc, v, chi).1,
    }
}

fn final_airspeed(sc: &Scenario, d: &Descent) -> Check {
    let s = d.arc_length(sc.t_m + d.rendezvous_time);
    let (va, fix) = airspeed_along(sc, sc.v_f, sc.path.heading_at(s));
    let allowed = [sc.limits.airspeed_min, sc.limits.airspeed_max];
    Check {
        kind: CheckKind::FinalAirspeed,
        verdict: verdict(va, allowed, Verdict::Fail),
        value: va,
        allowed,
        segment: None,
        fix,
    }
}

/// `gamma_d = k gamma_1 + (1 - k) gamma_0 >= gamma_min` with
/// `gamma_0 = asin(z0 / s_f)` (model.md §7); the fix is the `s_f` at
/// which it holds with equality.
fn descent(sc: &Scenario, d: &Descent, k_aggr: f64) -> Check {
    let g_min = sc.limits.flight_path_min;
    let allowed = [g_min, 0.0];
    let height = -sc.uav0.position[2];
    let s_f_min = if k_aggr < 1.0 {
        let gamma_0 = (g_min - k_aggr * d.gamma_1) / (1.0 - k_aggr);
        if gamma_0 < 0.0 && gamma_0 > -core::f64::consts::FRAC_PI_2 {
            height / libm::sin(-gamma_0)
        } else {
            f64::NAN
        }
    } else {
        f64::NAN
    };
    let fix = if d.gamma_1 >= g_min {
        [s_f_min, f64::INFINITY]
    } else {
        [f64::NAN, f64::NAN]
    };
    Check {
        kind: CheckKind::Descent,
        verdict: verdict(d.gamma_d, allowed, Verdict::Fail),
        value: d.gamma_d,
        allowed,
        segment: None,
        fix,
    }
}

/// The airspeed \[m/s\] of flying ground speed `v` along `chi` at ground
/// flight path angle `gamma`, and the ground flight path angle \[rad\] of
/// the steady zero-thrust glide there in model.md §2: drag and thrust act
/// along the ground velocity, so the steady zero-thrust flight has
/// `sin gamma = -D / (m g)` with level-flight lift, the
/// [`glide_angle`] of that airspeed (small-angle form). The wind enters
/// only through the airspeed: a tailwind flattens the glide by slowing
/// the air over the wing, and a vertical wind does not carry the UAV.
fn in_wind(sc: &Scenario, v: f64, chi: f64, gamma: f64) -> (f64, f64) {
    let airspeed = air_data(v, chi, gamma, &sc.wind).airspeed;
    (airspeed, glide_angle(&sc.uav, airspeed))
}

fn descent_in_wind(sc: &Scenario, d: &Descent) -> Check {
    // the descent's start and its middle (half its length flown, half its
    // speed change made): the bulk of it, where the end is one instant
    let s_start = d.arc_length(sc.t_m);
    let s_middle = s_start + 0.5 * d.s_r;
    let start = (sc.v0, sc.path.heading_at(s_start));
    let middle = (0.5 * (sc.v0 + sc.v_f), sc.path.heading_at(s_middle));
    // the point of the shallower glide
    let mut worst = (f64::INFINITY, 0.0, 0.0);
    for (v, chi) in [start, middle] {
        let (airspeed, glide) = in_wind(sc, v, chi, d.gamma_d);
        if d.gamma_d - glide < worst.0 {
            worst = (d.gamma_d - glide, glide, airspeed);
        }
    }
    let (_, glide, airspeed) = worst;
    let allowed = [glide, 0.0];
    Check {
        kind: CheckKind::DescentInWind,
        verdict: verdict(d.gamma_d, allowed, Verdict::Warning),
        value: d.gamma_d,
        allowed,
        segment: None,
        fix: [airspeed, 0.0],
    }
}

/// Airspeeds over which the steepest sink is sought.
const SINK_SAMPLES: usize = 32;

/// The fastest descent at zero thrust \[m/s\] in model.md §2, where the
/// specific energy `v^2 / 2 + g h` of the ground speed `v` changes at
/// `v (T - D) / m`: over airspeeds in the limits, `v D / (m g)` with the
/// lift of the maximum load factor (its induced drag the most a
/// wings-level UAV can make) and the ground speed at its largest,
/// `v_a + |w|` (downwind). A vertical wind does not carry the UAV there.
fn steepest_sink(sc: &Scenario) -> f64 {
    let (u, l) = (&sc.uav, &sc.limits);
    let w = u.mass * u.gravity;
    let wind = libm::sqrt(sc.wind.speed_squared());
    let mut best = 0.0f64;
    for i in 0..=SINK_SAMPLES {
        let va =
            l.airspeed_min + (l.airspeed_max - l.airspeed_min) * i as f64 / SINK_SAMPLES as f64;
        let q = 0.5 * u.air_density * va * va * u.wing_area;
        let cl = (l.load_factor_max * w / q).min(l.lift_coefficient_max);
        let drag = q * (u.drag_zero_lift + u.drag_induced * cl * cl);
        best = best.max((va + wind) * drag / w);
    }
    best
}

fn height_loss(sc: &Scenario, d: &Descent) -> Check {
    let g = sc.uav.gravity;
    let a = &sc.uav0;
    // speeding up to the fastest ground speed, v_max downwind, turns
    // height into speed: no drag needed for it
    let vmax = sc.limits.airspeed_max + libm::sqrt(sc.wind.speed_squared());
    let absorbed = (0.5 * (vmax * vmax - a.speed * a.speed) / g).max(0.0);
    let to_lose = -a.position[2] - absorbed;
    let sink = steepest_sink(sc);
    let t = sc.horizon_time_for(d);
    let can = if sink > 0.0 { t * sink } else { 0.0 };
    let need = if sink > 0.0 {
        to_lose / sink
    } else {
        f64::INFINITY
    };
    Check {
        kind: CheckKind::HeightLoss,
        verdict: verdict(to_lose, [f64::NEG_INFINITY, can], Verdict::Fail),
        value: to_lose,
        allowed: [f64::NEG_INFINITY, can],
        segment: None,
        fix: [need, f64::INFINITY],
    }
}

fn horizon(sc: &Scenario, d: &Descent) -> Check {
    let t = sc.horizon_time_for(d);
    let need = sc.t_m + d.rendezvous_time + HORIZON_MARGIN;
    let allowed = [need, f64::INFINITY];
    let fix = match sc.horizon {
        Horizon::Fixed(_) => allowed,
        Horizon::Tail(_) => [HORIZON_MARGIN, f64::INFINITY],
    };
    Check {
        kind: CheckKind::Horizon,
        verdict: verdict(t, allowed, Verdict::Fail),
        value: t,
        allowed,
        segment: None,
        fix,
    }
}

fn ugv_start(sc: &Scenario) -> Check {
    let a_max = sc.limits.ugv_accel_max;
    let kappa = libm::fabs(sc.path.curvature_derivatives(0.0).0);
    let v = sc.ugv_speed0;
    let fix = if kappa > 0.0 {
        [0.0, libm::sqrt(a_max / kappa)]
    } else {
        [0.0, f64::INFINITY]
    };
    let allowed = [0.0, a_max];
    Check {
        kind: CheckKind::UgvStart,
        verdict: verdict(kappa * v * v, allowed, Verdict::Fail),
        value: kappa * v * v,
        allowed,
        segment: None,
        fix,
    }
}

/// The path's arcs: index, the arc length of the middle \[m\], and the
/// curvature's magnitude there \[1/m\] (blended: a short arc with long
/// transitions never reaches its nominal curvature).
fn arcs(sc: &Scenario) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
    let mut start = 0.0;
    sc.path
        .segments()
        .iter()
        .enumerate()
        .filter_map(move |(i, seg)| {
            let middle = start + 0.5 * seg.length();
            start += seg.length();
            let kappa = libm::fabs(sc.path.curvature_derivatives(middle).0);
            (kappa > 0.0).then_some((i, middle, kappa))
        })
}

/// The check `kind` at the path's worst arc: `lateral(middle, kappa)` gives
/// an arc's lateral acceleration \[m/s^2\] and the speed bound that would
/// meet the friction circle (`None`: the arc is not reached); outside the
/// friction circle the verdict is `outside`.
fn worst_arc(
    sc: &Scenario,
    kind: CheckKind,
    outside: Verdict,
    lateral: impl Fn(f64, f64) -> Option<(f64, f64)>,
) -> Check {
    let allowed = [0.0, sc.limits.ugv_accel_max];
    let mut worst = Check {
        kind,
        verdict: Verdict::Pass,
        value: 0.0,
        allowed,
        segment: None,
        fix: [0.0, f64::INFINITY],
    };
    for (i, s, kappa) in arcs(sc) {
        if let Some((a, v_max)) = lateral(s, kappa) {
            if a > worst.value {
                worst.value = a;
                worst.segment = Some(i);
                worst.fix = [0.0, v_max];
            }
        }
    }
    worst.verdict = verdict(worst.value, allowed, outside);
    worst
}

fn ugv_curves(sc: &Scenario) -> Check {
    let (a_max, v0) = (sc.limits.ugv_accel_max, sc.ugv_speed0);
    // braking at the limit from the start gives the least speed there
    worst_arc(sc, CheckKind::UgvCurves, Verdict::Fail, |s, kappa| {
        let lateral = kappa * (v0 * v0 - 2.0 * a_max * s).max(0.0);
        Some((lateral, libm::sqrt(a_max / kappa + 2.0 * a_max * s)))
    })
}

/// The time \[s\] at which the desired arc length reaches `s` (bisection on
/// the monotone `s_d(t)` over `[0, t_end]`; `None` beyond it).
fn planned_time(d: &Descent, s: f64, t_end: f64) -> Option<f64> {
    if d.arc_length(t_end) < s {
        return None;
    }
    let (mut lo, mut hi) = (0.0, t_end);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if d.arc_length(mid) < s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

fn ugv_planned_speed(sc: &Scenario, d: &Descent, t_end: f64) -> Check {
    let a_max = sc.limits.ugv_accel_max;
    worst_arc(
        sc,
        CheckKind::UgvPlannedSpeed,
        Verdict::Warning,
        |s, kappa| {
            let v = d.speed_height(planned_time(d, s, t_end)?).0;
            Some((kappa * v * v, libm::sqrt(a_max / kappa)))
        },
    )
}

fn path_length(sc: &Scenario, d: &Descent, t_end: f64) -> Check {
    let driven = d.arc_length(t_end);
    let allowed = [0.0, sc.path.length()];
    Check {
        kind: CheckKind::PathLength,
        verdict: verdict(driven, allowed, Verdict::Warning),
        value: driven,
        allowed,
        segment: None,
        fix: [driven, f64::INFINITY],
    }
}

/// The pre-check of `scenario` at aggressiveness index `k_aggr` (which sets
/// the descent and the horizon). Expects a scenario that passed
/// [`crate::validate`]; on other input the checks report NaN values as
/// failures, never panic.
pub fn assess(scenario: &Scenario, k_aggr: f64) -> Assessment {
    let sc = scenario;
    let d = sc.descent(k_aggr);
    let t_end = sc.horizon_time_for(&d);
    let mut checks = [
        start_airspeed(sc),
        cruise_airspeed(sc),
        desired_airspeed(sc, &d),
        final_airspeed(sc, &d),
        descent(sc, &d, k_aggr),
        descent_in_wind(sc, &d),
        height_loss(sc, &d),
        horizon(sc, &d),
        ugv_start(sc),
        ugv_curves(sc),
        ugv_planned_speed(sc, &d, t_end),
        path_length(sc, &d, t_end),
    ];
    // a NaN compares false with every bound, and must not be a warning
    for c in checks.iter_mut() {
        if c.value.is_nan() {
            c.verdict = Verdict::Fail;
        }
    }
    Assessment { checks }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests;
