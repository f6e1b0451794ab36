//! The feasibility pre-check in the scenario file's words: each check of
//! [`rdv_core::assessment`] as one sentence naming the keys, the numbers
//! and what would fix it (docs/feasibility.md), and the refusal of a
//! scenario that fails one.

use crate::error::Error;
use rdv_core::assessment::{assess, stall_speed, Assessment, Check, CheckKind, Verdict};
use rdv_core::path::Segment;
use rdv_core::scenario::{DesiredSpeed, Horizon, Scenario};

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// `[lo, hi]` of a fix as words (`between 23.0 and 31.0`, `at least 116.1`,
/// `at most 17.3` where `lo` is 0).
fn range(fix: [f64; 2], unit: &str) -> String {
    match (fix[0].is_finite() && fix[0] > 0.0, fix[1].is_finite()) {
        (true, true) => format!("between {:.1} and {:.1} {unit}", fix[0], fix[1]),
        (true, false) => format!("at least {:.1} {unit}", fix[0]),
        (false, true) => format!("at most {:.1} {unit}", fix[1]),
        (false, false) => "no value".to_string(),
    }
}

/// The radius of path segment `i` \[m\] (NaN for a straight).
fn radius(sc: &Scenario, i: Option<usize>) -> f64 {
    match i.and_then(|i| sc.path.segments().get(i)) {
        Some(Segment::Arc { radius, .. }) => *radius,
        _ => f64::NAN,
    }
}

/// One check as a sentence; `sc` is the scenario it was made from.
pub fn describe(sc: &Scenario, k_aggr: f64, c: &Check) -> String {
    match c.kind {
        CheckKind::UgvStart
        | CheckKind::UgvCurves
        | CheckKind::UgvPlannedSpeed
        | CheckKind::PathLength => describe_road(sc, c),
        _ => describe_flight(sc, k_aggr, c),
    }
}

/// [`describe`] of the UAV's checks: airspeeds, descent, height, horizon.
fn describe_flight(sc: &Scenario, k_aggr: f64, c: &Check) -> String {
    let (v, [lo, hi]) = (c.value, c.allowed);
    let airspeeds = format!("the limits {lo:.1} to {hi:.1} m/s");
    let pass = c.verdict == Verdict::Pass;
    match c.kind {
        CheckKind::StartAirspeed if pass => format!("start airspeed {v:.1} m/s within {airspeeds}"),
        CheckKind::StartAirspeed if c.verdict == Verdict::Fail => format!(
            "the start airspeed is {v:.1} m/s, below the stall speed {:.1} m/s at the minimum load factor (no input at the first knot meets both the lift-coefficient and the load-factor limits): set uav_initial.ground_speed_m_s {} in this wind",
            stall_speed(sc),
            range(c.fix, "m/s")
        ),
        CheckKind::StartAirspeed => format!(
            "the start airspeed {v:.1} m/s is outside {airspeeds}: a violation the initial state forces, which the feasibility phase reduces to the least the dynamics allow (solver.md §4); uav_initial.ground_speed_m_s {} would avoid it",
            range(c.fix, "m/s")
        ),
        CheckKind::CruiseAirspeed if pass => format!(
            "cruise airspeed {v:.1} m/s within {airspeeds}"
        ),
        CheckKind::CruiseAirspeed => format!(
            "manoeuvre.cruise_speed_m_s = {:.1} asks an airspeed of {v:.1} m/s along the road, outside {airspeeds}: the plan cannot follow the desired curve and lags it; a cruise speed {} would not",
            sc.v0,
            range(c.fix, "m/s")
        ),
        CheckKind::DesiredAirspeed if pass => format!(
            "desired airspeed within {airspeeds} to the rendezvous (nearest a limit: {v:.1} m/s)"
        ),
        CheckKind::DesiredAirspeed => format!(
            "{}the desired curve asks an airspeed of {v:.1} m/s (level flight at the UAV's desired ground speed, in the wind), outside {airspeeds}: the UAV cannot fly its desired curve there, and the plan leads, trails or weaves; a desired ground speed {} there would fly{}",
            c.segment.map_or(String::new(), |i| format!("ugv.path[{i}]: ")),
            range(c.fix, "m/s"),
            if sc.desired_speed == DesiredSpeed::RoadLimited && v < lo {
                " (manoeuvre.desired_speed = \"road_limited\" slows it for the road's curves; \"vehicle_limited\" lets the UAV lead the UGV there)"
            } else {
                ""
            }
        ),
        CheckKind::FinalAirspeed if pass => format!(
            "touch-down airspeed {v:.1} m/s within {airspeeds}"
        ),
        CheckKind::FinalAirspeed => format!(
            "manoeuvre.final_speed_m_s = {:.1} gives an airspeed of {v:.1} m/s along the UGV's course at the predicted rendezvous, in the wind, outside {airspeeds}: set it {}",
            sc.v_f,
            range(c.fix, "m/s")
        ),
        CheckKind::Descent if pass => format!(
            "desired flight path angle {:.2} deg within limits.flight_path_min_deg = {:.1}",
            v * DEG,
            lo * DEG
        ),
        CheckKind::Descent => format!(
            "the desired descent (model.md §7) at k_aggr = {k_aggr} loses {:.0} m at {:.2} deg, steeper than limits.flight_path_min_deg = {:.1}: set manoeuvre.descent_distance_max_m {} (it is {:.0}), start lower, or raise k_aggr",
            -sc.uav0.position[2],
            v * DEG,
            lo * DEG,
            range(c.fix, "m"),
            sc.s_f
        ),
        CheckKind::DescentInWind if pass => format!(
            "the desired descent at {:.2} deg is within the zero-thrust glide of {:.2} deg at {:.1} m/s of airspeed",
            v * DEG,
            lo * DEG,
            c.fix[0]
        ),
        CheckKind::DescentInWind => format!(
            "the desired descent at {:.2} deg is steeper than the zero-thrust glide of {:.2} deg at {:.1} m/s of airspeed in this wind: the UAV cannot descend as planned but by shedding energy in turns, and the plan lags the desired curve or weaves (a lower k_aggr, a longer manoeuvre.descent_distance_max_m, manoeuvre.glide_airspeed_m_s nearer the approach airspeed, or a headwind would help)",
            v * DEG,
            lo * DEG,
            c.fix[0]
        ),
        CheckKind::HeightLoss if pass => format!(
            "height to lose {v:.0} m within the {hi:.0} m the steepest zero-thrust sink loses in the horizon"
        ),
        CheckKind::HeightLoss => format!(
            "{v:.0} m of height to lose, but the steepest zero-thrust sink loses at most {hi:.0} m within the horizon: set a horizon {}",
            range(c.fix, "s")
        ),
        CheckKind::Horizon if pass => format!(
            "horizon {v:.1} s covers the predicted rendezvous and {:.0} s more",
            rdv_core::assessment::HORIZON_MARGIN
        ),
        CheckKind::Horizon => {
            let fix = match sc.horizon {
                Horizon::Fixed(_) => format!("set grid.horizon_s {}", range(c.fix, "s")),
                Horizon::Tail(_) => format!("set grid.tail_s {}", range(c.fix, "s")),
            };
            format!(
                "the horizon {v:.1} s ends before the predicted rendezvous t_m + T_r,d plus {:.0} s, {lo:.1} s: {fix}",
                rdv_core::assessment::HORIZON_MARGIN
            )
        }
        _ => String::new(),
    }
}

/// [`describe`] of the UGV's road checks.
fn describe_road(sc: &Scenario, c: &Check) -> String {
    let (v, [_, hi]) = (c.value, c.allowed);
    let a_max = sc.limits.ugv_accel_max;
    let seg = c
        .segment
        .map_or(String::new(), |i| format!("ugv.path[{i}]: "));
    let pass = c.verdict == Verdict::Pass;
    match c.kind {
        CheckKind::UgvStart if pass => format!(
            "UGV start: lateral acceleration {v:.2} m/s^2 within its friction circle"
        ),
        CheckKind::UgvStart => format!(
            "ugv.path[0]: the UGV starts on a curve at ugv.speed_m_s = {:.1}, a lateral acceleration of {v:.2} m/s^2 beyond limits.ugv_accel_max_m_s2 = {a_max} (no input meets the friction circle at the first knot): start {} or begin the path with a straight",
            sc.ugv_speed0,
            range(c.fix, "m/s")
        ),
        CheckKind::UgvCurves if pass => "UGV curves: each can be braked for".to_string(),
        CheckKind::UgvCurves => format!(
            "{seg}even braking at limits.ugv_accel_max_m_s2 = {a_max} from ugv.speed_m_s = {:.1}, the UGV reaches the middle of this arc (radius {:.1} m) with a lateral acceleration of {v:.2} m/s^2: start {} or lengthen the road before the arc",
            sc.ugv_speed0,
            radius(sc, c.segment),
            range(c.fix, "m/s")
        ),
        CheckKind::UgvPlannedSpeed if pass => {
            "UGV curves: each within the friction circle at the planned speed".to_string()
        }
        CheckKind::UgvPlannedSpeed => format!(
            "{seg}at the planned speed this arc (radius {:.1} m) asks {v:.2} m/s^2 of lateral acceleration, beyond {a_max}: the UGV must slow to {} there and the rendezvous lags the desired one (manoeuvre.desired_speed = \"road_limited\" plans the slower speed)",
            radius(sc, c.segment),
            range(c.fix, "m/s")
        ),
        CheckKind::PathLength if pass => format!(
            "the UGV is planned to drive {v:.0} m of the road's {hi:.0} m"
        ),
        CheckKind::PathLength => format!(
            "the UGV is planned to drive {v:.0} m, beyond the road's {hi:.0} m: its last segment is continued"
        ),
        _ => String::new(),
    }
}

/// The pre-check of `sc` at `k_aggr`, or the error that lists every failed
/// check (exit 2: the scenario is rejected before solving).
pub fn precheck(sc: &Scenario, name: &str, k_aggr: f64) -> Result<Assessment, Error> {
    let a = assess(sc, k_aggr);
    refuse_failed(sc, name, k_aggr, &a)?;
    Ok(a)
}

/// The error that lists every failed check of `a`, the assessment of `sc`
/// (named `name`) at `k_aggr`; `Ok` if none failed.
pub fn refuse_failed(sc: &Scenario, name: &str, k_aggr: f64, a: &Assessment) -> Result<(), Error> {
    if a.passed() {
        return Ok(());
    }
    let reasons: Vec<String> = a.failures().map(|c| describe(sc, k_aggr, c)).collect();
    Err(Error::Infeasible {
        scenario: name.to_string(),
        k_aggr,
        reasons,
    })
}
