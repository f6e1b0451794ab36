//! One episode of a campaign: its draw applied to the scenario, the flight
//! flown (`rdv simulate`'s), and its row ([`EpisodeRow`]): the one record
//! of an episode that the CSV writer and reader, the summary and Python
//! all use.

use super::dispersions::{Dispersions, Draw, KEYS};
use crate::error::Error;
use crate::overrides::{Caller, Precheck};
use crate::scenario_file::ScenarioFile;
use crate::sim::config::GustEntry;
use crate::sim::summary::SimSummary;
use crate::sim::{simulate, SimOverrides, Simulation};
use crate::summary::Timing;
use rdv_core::constraints::CONSTRAINTS;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    /// Touched down within every tolerance.
    Landed,
    /// Aborted safely: a go-around, or the loop never engaged.
    Aborted,
    /// Touched down outside a tolerance or not at all: unsafe.
    Missed,
}

impl Outcome {
    /// `landed`, `aborted` or `missed`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Landed => "landed",
            Outcome::Aborted => "aborted",
            Outcome::Missed => "missed",
        }
    }

    /// The outcome named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        [Outcome::Landed, Outcome::Aborted, Outcome::Missed]
            .into_iter()
            .find(|o| o.name() == name)
    }
}

/// One episode's results (SI units as the column names say; angles in
/// degrees). Timing fields are wall-clock, and the only ones that differ
/// between runs of one campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRow {
    /// The campaign's episode number.
    pub episode: u64,
    /// The simulation's seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Why, in a few words (empty when landed).
    pub reason: String,
    /// The drawn value of each key of [`KEYS`], in order, the scenario's
    /// own where the key is absent.
    pub values: Vec<f64>,
    /// Touchdown: time after `t_m` \[s\], `e_x`, `e_y` \[m\], `e_chi`
    /// \[deg\], `e_v`, sink rate \[m/s\]; `None` without one.
    pub touchdown: Option<[f64; 6]>,
    /// When a go-around began \[s\].
    pub go_around_s: Option<f64>,
    /// The first plan's status and Newton iterations.
    pub first_plan: (String, usize),
    /// The worst true in-flight violation of each constraint (physical
    /// units, 0: never violated), in [`CONSTRAINTS`] order.
    pub worst_violation: Vec<f64>,
    /// Replans made, failed, past their deadline.
    pub replans: [usize; 3],
    /// Replan wall-clock time \[s\]: median and largest (timing).
    pub replan_time_s: [f64; 2],
    /// The episode's wall-clock time \[s\] (timing).
    pub wall_time_s: f64,
}

/// Columns after the drawn values.
const TOUCHDOWN: [&str; 7] = [
    "touchdown_time_s",
    "e_x_m",
    "e_y_m",
    "e_chi_deg",
    "e_v_m_s",
    "sink_rate_m_s",
    "position_error_m",
];

/// The wall-clock columns (the rest are the same bits on every run).
pub const TIMING_COLUMNS: [&str; 3] = ["replan_median_s", "replan_max_s", "wall_time_s"];

/// The table's header: every column, in order.
pub fn header() -> Vec<String> {
    let mut h: Vec<String> = ["episode", "seed", "outcome", "reason"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    h.extend(KEYS.iter().map(|k| k.column.to_string()));
    h.extend(TOUCHDOWN.iter().map(|s| s.to_string()));
    h.extend(["go_around_s", "first_plan_status", "first_plan_iterations"].map(String::from));
    h.extend(CONSTRAINTS.iter().map(|c| format!("worst_{}", c.name)));
    h.extend(["replans", "replan_failures", "deadline_misses"].map(String::from));
    h.extend(TIMING_COLUMNS.map(String::from));
    h
}

/// A float as its shortest round-trip text (empty: none).
fn cell(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

impl EpisodeRow {
    /// The touchdown's position error `hypot(e_x, e_y)` \[m\].
    pub fn position_error(&self) -> Option<f64> {
        self.touchdown.map(|t| t[1].hypot(t[2]))
    }

    /// The row's cells, in [`header`]'s order.
    pub fn cells(&self) -> Vec<String> {
        let mut c = vec![
            self.episode.to_string(),
            self.seed.to_string(),
            self.outcome.name().to_string(),
            self.reason.clone(),
        ];
        c.extend(self.values.iter().map(|v| cell(Some(*v))));
        let t = self.touchdown;
        c.extend((0..6).map(|i| cell(t.and_then(|t| t.get(i).copied()))));
        c.push(cell(self.position_error()));
        c.push(cell(self.go_around_s));
        c.push(self.first_plan.0.clone());
        c.push(self.first_plan.1.to_string());
        c.extend(self.worst_violation.iter().map(|v| cell(Some(*v))));
        c.extend(self.replans.iter().map(|n| n.to_string()));
        c.extend(self.replan_time_s.iter().map(|v| cell(Some(*v))));
        c.push(cell(Some(self.wall_time_s)));
        c
    }

    /// The row read back from its cells (in [`header`]'s order); `None`
    /// if any cell does not parse.
    pub fn from_cells(c: &[String]) -> Option<Self> {
        if c.len() != header().len() {
            return None;
        }
        let mut it = c.iter().map(String::as_str);
        let mut next = || it.next();
        let num = |s: Option<&str>| s.and_then(|s| s.parse::<f64>().ok());
        let opt = |s: Option<&str>| match s {
            Some("") => Some(None),
            other => num(other).map(Some),
        };
        let episode = next()?.parse().ok()?;
        let seed = next()?.parse().ok()?;
        let outcome = Outcome::from_name(next()?)?;
        let reason = next()?.to_string();
        let values = (0..KEYS.len())
            .map(|_| num(next()))
            .collect::<Option<Vec<_>>>()?;
        let t: Vec<Option<f64>> = (0..7).map(|_| opt(next())).collect::<Option<_>>()?;
        let touchdown = match t.get(..6) {
            Some(t) if t.iter().all(Option::is_some) => Some(std::array::from_fn(|i| {
                t.get(i).copied().flatten().unwrap_or(f64::NAN)
            })),
            _ => None,
        };
        let go_around_s = opt(next())?;
        let first_plan = (next()?.to_string(), next()?.parse().ok()?);
        let worst_violation = (0..CONSTRAINTS.len())
            .map(|_| num(next()))
            .collect::<Option<Vec<_>>>()?;
        let mut count = || next().and_then(|s| s.parse::<usize>().ok());
        let replans = [count()?, count()?, count()?];
        let replan_time_s = [num(next())?, num(next())?];
        let wall_time_s = num(next())?;
        Some(Self {
            episode,
            seed,
            outcome,
            reason,
            values,
            touchdown,
            go_around_s,
            first_plan,
            worst_violation,
            replans,
            replan_time_s,
            wall_time_s,
        })
    }

    /// This row with its wall-clock columns zeroed (what must be the same
    /// bits on every run of a campaign).
    pub fn without_timing(&self) -> Self {
        Self {
            replan_time_s: [0.0; 2],
            wall_time_s: 0.0,
            ..self.clone()
        }
    }
}

/// A value in `[0, 360)` degrees.
fn wrap_deg(v: f64) -> f64 {
    v.rem_euclid(360.0)
}

/// Episode `draw` of a campaign over `base`: the scenario it flies, its
/// `k_aggr` and the simulation's overrides, and every key's value (the
/// scenario's own where the key is absent).
pub fn prepare(
    base: &ScenarioFile,
    d: &Dispersions,
    draw: &Draw,
) -> (ScenarioFile, f64, SimOverrides, Vec<f64>) {
    let mut f = base.clone();
    let values: Vec<f64> = KEYS
        .iter()
        .zip(&draw.values)
        .map(|(k, v)| v.unwrap_or_else(|| super::dispersions::scenario_value(k, base)))
        .collect();
    let get = |name: &str| {
        KEYS.iter()
            .position(|k| k.name == name)
            .and_then(|i| values.get(i).copied())
            .unwrap_or(0.0)
    };
    let given = |name: &str| {
        KEYS.iter()
            .position(|k| k.name == name)
            .and_then(|i| d.keys.get(i))
            .is_some_and(Option::is_some)
    };
    if given("wind_speed_m_s") || given("wind_from_deg") {
        let (speed, from) = (get("wind_speed_m_s"), get("wind_from_deg").to_radians());
        f.wind.north_m_s = -speed * from.cos();
        f.wind.east_m_s = -speed * from.sin();
    }
    f.wind.down_m_s = get("wind_down_m_s");
    let u = &mut f.uav_initial;
    u.north_m += get("uav_north_error_m");
    u.east_m += get("uav_east_error_m");
    u.down_m -= get("uav_height_error_m");
    u.ground_speed_m_s += get("uav_speed_error_m_s");
    u.course_deg = wrap_deg(u.course_deg + get("uav_course_error_deg"));
    f.ugv.speed_m_s += get("ugv_speed_error_m_s");
    let mut s = f.simulation.clone().unwrap_or_default();
    s.ugv_lag_s = get("ugv_lag_s");
    s.ugv_accel_noise_m_s2 = get("ugv_accel_noise_m_s2");
    s.position_noise_m = get("position_noise_m");
    s.velocity_noise_m_s = get("velocity_noise_m_s");
    s.roll_noise_deg = get("roll_noise_deg");
    s.ugv_arc_noise_m = get("ugv_arc_noise_m");
    s.ugv_speed_noise_m_s = get("ugv_speed_noise_m_s");
    s.wind_estimate_bias_m_s[0] = get("wind_bias_north_m_s");
    s.wind_estimate_bias_m_s[1] = get("wind_bias_east_m_s");
    let amplitude = get("gust_amplitude_m_s");
    if amplitude > 0.0 {
        let from = get("gust_from_deg").to_radians();
        s.gust.push(GustEntry {
            start_s: get("gust_start_s"),
            length_m: get("gust_length_m"),
            north_m_s: -amplitude * from.cos(),
            east_m_s: -amplitude * from.sin(),
            down_m_s: 0.0,
        });
    }
    f.simulation = Some(s);
    let mut o = f.onboard.clone().unwrap_or_default();
    o.replan_period_s = get("replan_period_s");
    o.replan_steps = get("replan_steps") as usize;
    f.onboard = Some(o);
    let overrides = SimOverrides {
        w20: Some(get("turbulence")),
        seed: Some(draw.seed),
        threads: Some(1),
        // a drawn episode whose plans fail is flown as a safe abort
        precheck: Precheck::Skip,
        ..SimOverrides::default()
    };
    (f, get("k_aggr"), overrides, values)
}

/// Flies episode `episode` of the campaign of seed `seed` over `base`
/// with `d`'s dispersions: its row, and the simulation (to log) unless the
/// loop never engaged. An episode whose first plan does not converge is a
/// safe abort (the loop never engages); bad drawn input is an error naming
/// the episode.
pub fn fly(
    base: &ScenarioFile,
    d: &Dispersions,
    seed: u64,
    episode: u64,
) -> Result<(EpisodeRow, Option<Simulation>), Error> {
    let start = std::time::Instant::now();
    let draw = d.draw(seed, episode);
    let (file, k, overrides, values) = prepare(base, d, &draw);
    let text = file.to_toml();
    let sim = match simulate(&file, &text, k, &overrides, Caller::Log) {
        Ok(sim) => sim,
        Err(Error::NoFirstPlan { status, iterations }) => {
            let row = EpisodeRow {
                episode,
                seed: draw.seed,
                outcome: Outcome::Aborted,
                reason: format!("the first plan did not converge ({status}): not engaged"),
                values,
                touchdown: None,
                go_around_s: None,
                first_plan: (status, iterations),
                worst_violation: vec![0.0; CONSTRAINTS.len()],
                replans: [0; 3],
                replan_time_s: [f64::NAN; 2],
                wall_time_s: start.elapsed().as_secs_f64(),
            };
            return Ok((row, None));
        }
        Err(e) => {
            return Err(Error::Usage(format!(
                "episode {episode} (seed {seed}) drew a scenario rdv cannot fly: {e}"
            )))
        }
    };
    let s = SimSummary::of(&sim, Timing::Include);
    let outcome = Outcome::from_name(&s.outcome).unwrap_or(Outcome::Missed);
    let times = s.replans.solve_time_s;
    let row = EpisodeRow {
        episode,
        seed: draw.seed,
        outcome,
        reason: s.reason.clone(),
        values,
        touchdown: s.touchdown.map(|t| {
            [
                t.time_s,
                t.e_x_m,
                t.e_y_m,
                t.e_chi_deg,
                t.e_v_mps,
                t.sink_rate_mps,
            ]
        }),
        go_around_s: s.go_around_time_s,
        first_plan: (s.first_plan.status.clone(), s.first_plan.iterations),
        worst_violation: CONSTRAINTS
            .iter()
            .map(|c| s.worst_violation.get(c.name).copied().unwrap_or(f64::NAN))
            .collect(),
        replans: [
            s.replans.count,
            s.replans.failures,
            s.replans.deadline_misses,
        ],
        replan_time_s: times.map_or([f64::NAN; 2], |t| [t.median, t.max]),
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    Ok((row, Some(sim)))
}
