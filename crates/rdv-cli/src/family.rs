//! The generated scenario family of the flight envelope (issue 22,
//! docs/envelope.md): winds 0-10 m/s from any direction with up to 1 m/s
//! vertical, start heights 20-300 m, UGV speeds 10-22 m/s, `t_m` 0-100 s,
//! `k_aggr` 0-1, and roads of random straights and arcs (radii down to half
//! the friction limit at the cruise speed, arcs of 1 to 180 deg,
//! transitions from 1 m) or of many short segments. The UAV starts over the
//! UGV on its heading at its speed, or at the nearest ground speed whose
//! airspeed is flyable; it is to touch down at 1.15 `v_min` of airspeed.
//! The desired curve is [`DesiredCurve::VehicleLimited`] (the default),
//! [`DesiredCurve::RoadLimited`], [`DesiredCurve::Flyable`] or, as every
//! run before 2026-12-25 had it, [`DesiredCurve::Paper`].
//!
//! Case `i` of seed `S` is drawn from `(S, i)` alone, so any case can be
//! regenerated; [`run`] solves one on one thread and says what it found
//! in the terms of the family's table.

use crate::error::Error;
use crate::overrides::{Caller, Overrides, Precheck};
use crate::scenario_file::{ScenarioFile, SegmentEntry};
use crate::solve::solve_scenario;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use rdv_core::assessment::{assess, CheckKind, Verdict};
use rdv_core::pronto::Status;
use rdv_core::scenario::DesiredSpeed;
use rdv_core::wind::{ground_speed_for_airspeed, Wind};

/// The road a case's UGV drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Road {
    /// One straight.
    Straight,
    /// A lead-in, then one to four arcs with straights between them.
    Arcs,
    /// A lead-in, then 10 to 30 short arcs and straights.
    ShortSegments,
}

impl Road {
    /// Lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Road::Straight => "straight",
            Road::Arcs => "arcs",
            Road::ShortSegments => "short_segments",
        }
    }
}

/// One generated scenario.
#[derive(Clone, Debug)]
pub struct Case {
    /// Index in the family.
    pub index: u64,
    /// The scenario.
    pub file: ScenarioFile,
    /// Aggressiveness index.
    pub k_aggr: f64,
    /// The kind of road.
    pub road: Road,
}

/// A uniform number in `[lo, hi)` from 53 random bits.
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    lo + (hi - lo) * unit
}

/// Log-uniform in `[lo, hi)`.
fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    uniform(rng, lo.ln(), hi.ln()).exp()
}

/// A random sign.
fn sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.next_u64() & 1 == 0 {
        1.0
    } else {
        -1.0
    }
}

/// An arc of radius log-uniform in `[r_min / 2, 4 r_min]` and angle
/// uniform in `degrees`, at least [`MIN_SEGMENT`] long.
fn arc(rng: &mut ChaCha8Rng, r_min: f64, degrees: (f64, f64)) -> SegmentEntry {
    let radius_m = log_uniform(rng, 0.5 * r_min, 4.0 * r_min);
    let angle = uniform(rng, degrees.0, degrees.1).max((MIN_SEGMENT / radius_m).to_degrees());
    SegmentEntry::Arc {
        radius_m,
        angle_deg: sign(rng) * angle,
    }
}

/// The shortest segment a road has \[m\] (the curvature transition is
/// drawn from 1 m and must not exceed any segment).
const MIN_SEGMENT: f64 = 2.0;

fn straight(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> SegmentEntry {
    SegmentEntry::Straight {
        length_m: uniform(rng, lo, hi),
    }
}

/// A road of kind `road` for a UGV cruising at `v` \[m/s\] with grip
/// `a_max` \[m/s^2\]: a lead-in straight long enough to brake for the first
/// arc, the segments, and a 5 km straight.
fn road_segments(rng: &mut ChaCha8Rng, road: Road, v: f64, a_max: f64) -> Vec<SegmentEntry> {
    let r_min = v * v / a_max;
    let mut segs = vec![straight(rng, 50.0 + v * v / (2.0 * a_max), 1200.0)];
    match road {
        Road::Straight => {}
        Road::Arcs => {
            let n = 1 + (rng.next_u64() % 4) as usize;
            for i in 0..n {
                if i > 0 {
                    segs.push(straight(rng, 20.0, 600.0));
                }
                segs.push(arc(rng, r_min, (1.0, 180.0)));
            }
        }
        Road::ShortSegments => {
            let n = 10 + (rng.next_u64() % 21) as usize;
            for i in 0..n {
                segs.push(if i % 2 == 0 {
                    arc(rng, r_min, (1.0, 5.0))
                } else {
                    straight(rng, 5.0, 100.0)
                });
            }
        }
    }
    segs.push(SegmentEntry::Straight { length_m: 5000.0 });
    segs
}

/// How a case's desired curve (model.md §7) is set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DesiredCurve {
    /// As model.md §7 and the paper: the cruise speed `v0` is the UGV's
    /// speed, even where its airspeed in the wind is outside the limits,
    /// and `k_aggr = 1` descends at the zero-thrust glide at `v_max`.
    Paper,
    /// A curve the model can fly: `v0` is the UAV's start ground speed (a
    /// flyable airspeed) and `k_aggr = 1` descends at the zero-thrust glide
    /// at the approach airspeed, 1.15 `v_min` (`manoeuvre.glide_airspeed_m_s`).
    Flyable,
    /// [`Flyable`](Self::Flyable), and the UGV's desired speed never above
    /// the road's speed limit (`manoeuvre.desired_speed = "road_limited"`):
    /// a desired curve the UGV can drive too.
    RoadLimited,
    /// [`RoadLimited`](Self::RoadLimited), and the UAV's desired ground
    /// speed held to flyable airspeeds (`manoeuvre.desired_speed =
    /// "vehicle_limited"`): the UAV leads or trails the UGV where the
    /// UGV's speed is not flyable.
    #[default]
    VehicleLimited,
}

impl DesiredCurve {
    /// Every desired curve.
    pub const ALL: [DesiredCurve; 4] = [
        DesiredCurve::Paper,
        DesiredCurve::Flyable,
        DesiredCurve::RoadLimited,
        DesiredCurve::VehicleLimited,
    ];

    /// Lowercase name (`paper`, `flyable`, `road_limited`, `vehicle_limited`).
    pub fn name(self) -> &'static str {
        match self {
            DesiredCurve::Paper => "paper",
            DesiredCurve::Flyable => "flyable",
            DesiredCurve::RoadLimited => "road_limited",
            DesiredCurve::VehicleLimited => "vehicle_limited",
        }
    }

    /// The curve `name` names, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }
}

/// Each case's wall-clock budget \[s\] (`solver.max_time_s`, docs/envelope.md).
pub const BUDGET_S: f64 = 10.0;

/// Case `index` of the family of seed `seed`, at time step `dt` \[s\],
/// with the desired curve `desired`: the built-in straight scenario with
/// every dispersed key drawn. The draws do not depend on `desired`.
pub fn case(seed: u64, index: u64, dt: f64, desired: DesiredCurve) -> Result<Case, Error> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // each case its own stream: case i never depends on the cases before it
    rng.set_stream(index);
    let (mut f, _) = ScenarioFile::builtin("straight")?;
    f.name = format!("family-{seed}-{index}");
    f.description = "a case of the envelope family (docs/envelope.md)".to_string();
    let (speed, dir) = (uniform(&mut rng, 0.0, 10.0), uniform(&mut rng, 0.0, 360.0));
    f.wind.north_m_s = speed * dir.to_radians().cos();
    f.wind.east_m_s = speed * dir.to_radians().sin();
    f.wind.down_m_s = uniform(&mut rng, -1.0, 1.0);
    let height = uniform(&mut rng, 20.0, 300.0);
    let v = uniform(&mut rng, 10.0, 22.0);
    let heading = uniform(&mut rng, 0.0, 360.0);
    f.uav_initial.down_m = -height;
    // the UAV keeps the UGV's pace where that airspeed is flyable, else
    // the nearest flyable one (0.5 m/s inside the limits)
    let chi = heading.to_radians();
    let wind = Wind {
        north: f.wind.north_m_s,
        east: f.wind.east_m_s,
        down: f.wind.down_m_s,
    };
    // the family's winds (10 m/s at most) are under every airspeed asked
    let ground_speed = |va, chi| ground_speed_for_airspeed(va, chi, &wind).unwrap_or(f64::NAN);
    let (lo, hi) = (
        f.limits.airspeed_min_m_s + 0.5,
        f.limits.airspeed_max_m_s - 0.5,
    );
    // (and faster than the wind, as the wind triangle needs)
    f.uav_initial.ground_speed_m_s = v
        .clamp(ground_speed(lo, chi), ground_speed(hi, chi))
        .max(speed + 0.5);
    f.uav_initial.course_deg = heading;
    f.ugv.heading_deg = heading;
    f.ugv.speed_m_s = v;
    f.manoeuvre.cruise_speed_m_s = match desired {
        DesiredCurve::Paper => v,
        DesiredCurve::Flyable | DesiredCurve::RoadLimited | DesiredCurve::VehicleLimited => {
            f.uav_initial.ground_speed_m_s
        }
    };
    f.manoeuvre.start_time_s = uniform(&mut rng, 0.0, 100.0);
    // the gentlest descent (k_aggr = 0) at 3 deg at most: within the
    // zero-thrust glide of model.md §2 at every airspeed in the limits
    // (3.13 deg at 12 m/s). At 5 deg, as the family first had it, every
    // start above 174 m asked a gentlest descent steeper than gamma_1 (the
    // glide at v_max, 4.50 deg), so that no k_aggr asked one zero thrust
    // can fly without turns (docs/envelope.md)
    f.manoeuvre.descent_distance_max_m = 2000f64.max(height / 3f64.to_radians().sin());
    let k_aggr = uniform(&mut rng, 0.0, 1.0);
    let road = match rng.next_u64() % 10 {
        0..=1 => Road::Straight,
        2..=6 => Road::Arcs,
        _ => Road::ShortSegments,
    };
    let transition = log_uniform(&mut rng, 1.0, 20.0);
    f.ugv.path = road_segments(&mut rng, road, v, f.limits.ugv_accel_max_m_s2);
    let shortest = f
        .ugv
        .path
        .iter()
        .map(|s| s.segment().length())
        .fold(f64::INFINITY, f64::min);
    f.ugv.curvature_transition_m = transition.min(shortest);
    f.grid.dt_s = dt;
    f.solver.max_time_s = Some(BUDGET_S);
    // touch down at 1.15 v_min of airspeed along the road's course at the
    // predicted rendezvous (model.md §9's v_f, in this wind)
    let va_f = 1.15 * f.limits.airspeed_min_m_s;
    if desired != DesiredCurve::Paper {
        f.manoeuvre.glide_airspeed_m_s = Some(va_f);
    }
    f.manoeuvre.desired_speed = match desired {
        DesiredCurve::Paper | DesiredCurve::Flyable => DesiredSpeed::Descent,
        DesiredCurve::RoadLimited => DesiredSpeed::RoadLimited,
        DesiredCurve::VehicleLimited => DesiredSpeed::VehicleLimited,
    };
    for _ in 0..2 {
        let (core, _) = f.to_core()?;
        let d = core.descent(k_aggr);
        let chi = core
            .path
            .heading_at(d.arc_length(core.t_m + d.rendezvous_time));
        f.manoeuvre.final_speed_m_s = ground_speed(va_f, chi);
    }
    Ok(Case {
        index,
        file: f,
        k_aggr,
        road,
    })
}

impl Finding {
    /// Whether the start forced a violation (the start airspeed warned).
    pub fn forced(&self) -> bool {
        matches!(self, Finding::Solved { warnings, .. } if warnings.contains(&CheckKind::StartAirspeed))
    }
}

/// What a case came to.
#[derive(Clone, Debug, PartialEq)]
pub enum Finding {
    /// The pre-check refused it: the failed checks.
    Rejected(Vec<CheckKind>),
    /// Solved: the status, and the checks that warned.
    Solved {
        /// Solver status.
        status: Status,
        /// The checks that warned (a forced start, a plan that must lag).
        warnings: Vec<CheckKind>,
    },
}

/// One case's result.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The case.
    pub case: Case,
    /// What it came to.
    pub finding: Finding,
    /// The solution, if solved.
    pub solution: Option<crate::solve::Solution>,
}

/// Solves `case` on one thread (pre-check first).
pub fn run(case: Case) -> Result<Outcome, Error> {
    let (core, _) = case.file.to_core()?;
    let a = assess(&core, case.k_aggr);
    if !a.passed() {
        let failed = a.failures().map(|c| c.kind).collect();
        return Ok(Outcome {
            case,
            finding: Finding::Rejected(failed),
            solution: None,
        });
    }
    let warnings = a
        .checks
        .iter()
        .filter(|c| c.verdict == Verdict::Warning)
        .map(|c| c.kind)
        .collect();
    // assessed above: the solve need not assess again
    let overrides = Overrides {
        threads: Some(1),
        precheck: Precheck::Skip,
        ..Overrides::default()
    };
    let text = case.file.to_toml();
    let sol = solve_scenario(
        &case.file,
        &text,
        case.k_aggr,
        &overrides,
        Caller::CommandLine,
        &mut |_| {},
    )?;
    Ok(Outcome {
        finding: Finding::Solved {
            status: sol.outcome.status,
            warnings,
        },
        case,
        solution: Some(sol),
    })
}
