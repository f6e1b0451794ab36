//! A campaign's dispersion file (`[dispersions]`, docs/campaign.md): one
//! distribution per key, checked against the key's allowed range, and the
//! draw of episode `i` of a campaign of seed `S`, which depends on `(S, i)`
//! alone.
//!
//! Each key draws from its own ChaCha8 stream position, so changing one
//! key's distribution leaves every other key's draws and the episode's
//! simulation seed as they were (common random numbers across campaigns).

use crate::error::Error;
use crate::scenario_file::ScenarioFile;
use crate::sim::config::{Level, OnboardSection, SimulationSection};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use rand_distr::{Distribution as _, StandardNormal};

/// The values a key may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// `lo <= v <= hi`.
    Closed(f64, f64),
    /// `v >= 0`.
    NonNegative,
    /// `v > 0`.
    Positive,
    /// A whole number `>= 1`.
    Count,
}

impl Range {
    fn contains(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Any => true,
                Range::Closed(lo, hi) => (lo..=hi).contains(&v),
                Range::NonNegative => v >= 0.0,
                Range::Positive => v > 0.0,
                Range::Count => v >= 1.0 && v.fract() == 0.0 && v <= 1e6,
            }
    }

    fn bounded(self) -> bool {
        self != Range::Any
    }

    fn words(self) -> String {
        match self {
            Range::Any => "a finite number".into(),
            Range::Closed(lo, hi) => format!("{lo} <= value <= {hi}"),
            Range::NonNegative => "a finite number >= 0".into(),
            Range::Positive => "a finite number > 0".into(),
            Range::Count => "a whole number >= 1".into(),
        }
    }
}

/// One key of `[dispersions]`: its name (also its column in the episode
/// table), what it sets, its range and its documented default.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// The key, as in the file.
    pub name: &'static str,
    /// The table's column (the key, but `turbulence` -> `w20_m_s`).
    pub column: &'static str,
    /// What it sets, with its unit.
    pub doc: &'static str,
    /// Allowed values.
    pub range: Range,
    /// The default distribution (`--print-dispersions`).
    default: Preset,
}

/// A default: the scenario's own value, or a documented dispersion.
#[derive(Clone, Copy, Debug)]
enum Preset {
    Scenario,
    Fixed(f64),
    Normal(f64),
}

/// Every key, in the table's column order. The order also fixes each
/// key's random stream: append new keys at the end.
pub const KEYS: [Key; 26] = [
    key(
        "k_aggr",
        "aggressiveness index",
        Range::Closed(0.0, 1.0),
        Preset::Fixed(0.5),
    ),
    key(
        "wind_speed_m_s",
        "mean horizontal wind speed [m/s]",
        Range::Closed(0.0, 30.0),
        Preset::Scenario,
    ),
    key(
        "wind_from_deg",
        "direction the mean wind blows from, clockwise from north [deg]",
        Range::Any,
        Preset::Scenario,
    ),
    key(
        "wind_down_m_s",
        "mean vertical wind, down positive [m/s]",
        Range::Closed(-5.0, 5.0),
        Preset::Scenario,
    ),
    Key {
        column: "w20_m_s",
        ..key(
            "turbulence",
            "turbulence: a level name (none, light, moderate, severe) or W20 [m/s]",
            Range::Closed(0.0, 50.0),
            Preset::Scenario,
        )
    },
    key(
        "gust_amplitude_m_s",
        "amplitude of a 1-cosine gust [m/s] (0: none)",
        Range::NonNegative,
        Preset::Fixed(0.0),
    ),
    key(
        "gust_from_deg",
        "direction the gust blows from [deg]",
        Range::Any,
        Preset::Fixed(0.0),
    ),
    key(
        "gust_length_m",
        "the gust's length [m]",
        Range::Positive,
        Preset::Fixed(50.0),
    ),
    key(
        "gust_start_s",
        "when the gust begins [s]",
        Range::NonNegative,
        Preset::Fixed(60.0),
    ),
    key(
        "uav_north_error_m",
        "added to the UAV's initial north position [m]",
        Range::Any,
        Preset::Normal(5.0),
    ),
    key(
        "uav_east_error_m",
        "added to the UAV's initial east position [m]",
        Range::Any,
        Preset::Normal(5.0),
    ),
    key(
        "uav_height_error_m",
        "added to the UAV's initial height [m]",
        Range::Any,
        Preset::Normal(2.0),
    ),
    key(
        "uav_speed_error_m_s",
        "added to the UAV's initial ground speed, so to its airspeed [m/s]",
        Range::Any,
        Preset::Normal(0.5),
    ),
    key(
        "uav_course_error_deg",
        "added to the UAV's initial course [deg]",
        Range::Any,
        Preset::Normal(2.0),
    ),
    key(
        "ugv_speed_error_m_s",
        "added to the UGV's initial and planned speed [m/s]",
        Range::Any,
        Preset::Normal(0.5),
    ),
    key(
        "ugv_lag_s",
        "the UGV's speed response lag [s]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "ugv_accel_noise_m_s2",
        "the UGV's speed-tracking error: random acceleration [m/s^2]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "position_noise_m",
        "position sensor noise, 1 sigma [m]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "velocity_noise_m_s",
        "velocity sensor noise, 1 sigma [m/s]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "roll_noise_deg",
        "roll sensor noise, 1 sigma [deg]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "ugv_arc_noise_m",
        "UGV arc-length sensor noise, 1 sigma [m]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "ugv_speed_noise_m_s",
        "UGV speed sensor noise, 1 sigma [m/s]",
        Range::NonNegative,
        Preset::Scenario,
    ),
    key(
        "wind_bias_north_m_s",
        "bias of the wind estimate, north [m/s]",
        Range::Any,
        Preset::Normal(0.3),
    ),
    key(
        "wind_bias_east_m_s",
        "bias of the wind estimate, east [m/s]",
        Range::Any,
        Preset::Normal(0.3),
    ),
    key(
        "replan_period_s",
        "time between replans [s]",
        Range::Positive,
        Preset::Scenario,
    ),
    key(
        "replan_steps",
        "Newton steps of a real-time replan",
        Range::Count,
        Preset::Scenario,
    ),
];

const fn key(name: &'static str, doc: &'static str, range: Range, default: Preset) -> Key {
    Key {
        name,
        column: name,
        doc,
        range,
        default,
    }
}

/// A key's distribution.
#[derive(Clone, Debug, PartialEq)]
pub enum Distribution {
    /// Always this value.
    Fixed(f64),
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
    /// One of these values, each equally likely.
    Choice(Vec<f64>),
}

impl Distribution {
    /// Draws a value.
    fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match self {
            Distribution::Fixed(v) => *v,
            Distribution::Uniform { lo, hi } => lo + (hi - lo) * unit(rng),
            Distribution::Normal { mean, sd } => {
                let z: f64 = StandardNormal.sample(rng);
                mean + sd * z
            }
            Distribution::Choice(vs) => {
                let i = ((unit(rng) * vs.len() as f64) as usize).min(vs.len().saturating_sub(1));
                vs.get(i).copied().unwrap_or(f64::NAN)
            }
        }
    }
}

/// A uniform number in `[0, 1)` from 53 random bits.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A parsed, checked dispersion file: one distribution per key (a key
/// left out keeps the scenario's value; an error key, 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Dispersions {
    /// Per key of [`KEYS`], in order: the distribution, `None` if absent.
    pub keys: Vec<Option<Distribution>>,
}

/// Random words of each key's stream position: far more than a draw uses.
const STREAM_WORDS: u128 = 1 << 20;

/// One episode's draw: its simulation seed and a value per key.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// The campaign's episode number.
    pub episode: u64,
    /// The simulation's seed.
    pub seed: u64,
    /// The value of each key of [`KEYS`], in order (`None`: absent, the
    /// scenario's value is kept).
    pub values: Vec<Option<f64>>,
}

impl Dispersions {
    /// Parses and checks a dispersion file (errors name the key).
    pub fn parse(text: &str, origin: &str) -> Result<Self, Error> {
        let root: toml::Table = toml::from_str(text).map_err(|e| Error::Parse {
            origin: origin.to_string(),
            message: e.message().trim().to_string(),
        })?;
        if let Some(k) = root.keys().find(|k| *k != "dispersions") {
            return Err(Error::Usage(format!(
                "{origin}: unknown table or key `{k}`: a dispersion file has one table, [dispersions]"
            )));
        }
        let table = match root.get("dispersions") {
            Some(toml::Value::Table(t)) => t.clone(),
            Some(_) => {
                return Err(Error::Usage(format!(
                    "{origin}: `dispersions` must be a table"
                )))
            }
            None => toml::Table::new(),
        };
        if let Some(k) = table
            .keys()
            .find(|k| !KEYS.iter().any(|s| s.name == k.as_str()))
        {
            return Err(Error::Usage(format!(
                "{origin}: unknown key dispersions.{k}: known keys are {}",
                KEYS.iter().map(|k| k.name).collect::<Vec<_>>().join(", ")
            )));
        }
        let keys = KEYS
            .iter()
            .map(|k| {
                table
                    .get(k.name)
                    .map(|v| parse_distribution(k, v))
                    .transpose()
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { keys })
    }

    /// The draw of episode `episode` of a campaign of seed `seed`.
    pub fn draw(&self, seed: u64, episode: u64) -> Draw {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(episode);
        let sim_seed = rng.next_u64();
        let values = self
            .keys
            .iter()
            .enumerate()
            .map(|(slot, d)| {
                d.as_ref().map(|d| {
                    rng.set_word_pos((slot as u128 + 1) * STREAM_WORDS);
                    d.draw(&mut rng)
                })
            })
            .collect();
        Draw {
            episode,
            seed: sim_seed,
            values,
        }
    }
}

/// `dispersions.NAME` with a message.
fn bad(k: &Key, what: impl std::fmt::Display) -> Error {
    Error::Usage(format!("dispersions.{}: {what}", k.name))
}

/// A number (or for `turbulence` a level name, as its `W20`).
fn number(k: &Key, v: &toml::Value) -> Result<f64, Error> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) if k.name == "turbulence" => match Level::from_name(s) {
            Some(l) => l.w20(),
            None => {
                return Err(bad(
                    k,
                    format!("unknown level \"{s}\": none, light, moderate or severe"),
                ))
            }
        },
        other => return Err(bad(k, format!("expected a number, found `{other}`"))),
    };
    if !k.range.contains(x) {
        return Err(Error::Input {
            field: format!("dispersions.{}", k.name),
            value: x,
            allowed: k.range.words(),
        });
    }
    Ok(x)
}

/// A number inside a distribution's table.
fn field(k: &Key, t: &toml::Table, name: &str) -> Result<f64, Error> {
    let v = t
        .get(name)
        .ok_or_else(|| bad(k, format!("missing `{name}`")))?;
    match v {
        toml::Value::Float(f) if f.is_finite() => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(bad(
            k,
            format!("`{name}` must be a finite number, found `{other}`"),
        )),
    }
}

/// One key's distribution: `{ fixed = v }`, `{ uniform = { lo, hi } }`,
/// `{ normal = { mean, sd } }` or `{ choice = [..] }` (a bare value: fixed).
fn parse_distribution(k: &Key, v: &toml::Value) -> Result<Distribution, Error> {
    let t = match v {
        toml::Value::Table(t) => t,
        bare => return Ok(Distribution::Fixed(number(k, bare)?)),
    };
    let mut kinds = t.iter();
    let (kind, body) = match (kinds.next(), kinds.next()) {
        (Some(one), None) => one,
        _ => return Err(bad(k, "give exactly one of fixed, uniform, normal, choice")),
    };
    let sub = |name: &str| -> Result<&toml::Table, Error> {
        body.as_table().ok_or_else(|| {
            bad(
                k,
                format!("`{name}` takes a table, for example {name} = {{ .. }}"),
            )
        })
    };
    let check_fields = |t: &toml::Table, allowed: &[&str]| -> Result<(), Error> {
        match t.keys().find(|f| !allowed.contains(&f.as_str())) {
            Some(f) => Err(bad(
                k,
                format!("unknown field `{f}` (allowed: {})", allowed.join(", ")),
            )),
            None => Ok(()),
        }
    };
    match kind.as_str() {
        "fixed" => Ok(Distribution::Fixed(number(k, body)?)),
        "uniform" => {
            let t = sub("uniform")?;
            check_fields(t, &["lo", "hi"])?;
            let (lo, hi) = (field(k, t, "lo")?, field(k, t, "hi")?);
            if lo > hi {
                return Err(bad(k, format!("uniform lo = {lo} > hi = {hi}")));
            }
            for v in [lo, hi] {
                number(k, &toml::Value::Float(v))?;
            }
            if k.range == Range::Count {
                return Err(bad(k, "a whole number: use fixed or choice"));
            }
            Ok(Distribution::Uniform { lo, hi })
        }
        "normal" => {
            let t = sub("normal")?;
            check_fields(t, &["mean", "sd"])?;
            let (mean, sd) = (field(k, t, "mean")?, field(k, t, "sd")?);
            if sd < 0.0 {
                return Err(Error::Input {
                    field: format!("dispersions.{}.normal.sd", k.name),
                    value: sd,
                    allowed: "a finite number >= 0".into(),
                });
            }
            if k.range.bounded() && sd > 0.0 {
                return Err(bad(
                    k,
                    format!(
                        "a normal distribution can draw outside {}: use uniform or choice",
                        k.range.words()
                    ),
                ));
            }
            Ok(Distribution::Normal { mean, sd })
        }
        "choice" => {
            let vs = body.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
                bad(
                    k,
                    "`choice` takes a non-empty list, for example choice = [1, 2]",
                )
            })?;
            Ok(Distribution::Choice(
                vs.iter().map(|v| number(k, v)).collect::<Result<_, _>>()?,
            ))
        }
        other => Err(bad(
            k,
            format!("unknown distribution `{other}`: fixed, uniform, normal or choice"),
        )),
    }
}

/// The scenario's own value of a key (what an absent key keeps).
pub fn scenario_value(k: &Key, file: &ScenarioFile) -> f64 {
    let sim = file.simulation.clone().unwrap_or_default();
    let onboard = file.onboard.clone().unwrap_or_default();
    scenario_value_in(k, file, &sim, &onboard)
}

fn scenario_value_in(k: &Key, f: &ScenarioFile, s: &SimulationSection, o: &OnboardSection) -> f64 {
    let w = &f.wind;
    match k.name {
        "wind_speed_m_s" => w.north_m_s.hypot(w.east_m_s),
        "wind_from_deg" => {
            let from = (-w.east_m_s).atan2(-w.north_m_s).to_degrees();
            if from < 0.0 {
                from + 360.0
            } else {
                from
            }
        }
        "wind_down_m_s" => w.down_m_s,
        "turbulence" => s.w20(),
        "ugv_lag_s" => s.ugv_lag_s,
        "ugv_accel_noise_m_s2" => s.ugv_accel_noise_m_s2,
        "position_noise_m" => s.position_noise_m,
        "velocity_noise_m_s" => s.velocity_noise_m_s,
        "roll_noise_deg" => s.roll_noise_deg,
        "ugv_arc_noise_m" => s.ugv_arc_noise_m,
        "ugv_speed_noise_m_s" => s.ugv_speed_noise_m_s,
        "wind_bias_north_m_s" => s.wind_estimate_bias_m_s[0],
        "wind_bias_east_m_s" => s.wind_estimate_bias_m_s[1],
        "replan_period_s" => o.replan_period_s,
        "replan_steps" => o.replan_steps as f64,
        "k_aggr" => 0.5,
        _ => 0.0,
    }
}

/// The complete default dispersion file for `file` (`rdv campaign
/// --print-dispersions`): every key, the scenario's own values fixed, the
/// documented initial-state, UGV and wind-estimate dispersions
/// (docs/campaign.md).
pub fn default_text(file: &ScenarioFile) -> String {
    let mut out = format!(
        "# rdv dispersion file (docs/campaign.md): one distribution per key,\n\
         #   key = {{ fixed = v }} | {{ uniform = {{ lo = a, hi = b }} }}\n\
         #       | {{ normal = {{ mean = m, sd = s }} }} | {{ choice = [a, b, ..] }}\n\
         # A key left out keeps the scenario's value (an error key: 0).\n\
         # Fixed values below are scenario {:?}'s own.\n\n[dispersions]\n",
        file.name
    );
    let sim = file.simulation.clone().unwrap_or_default();
    for k in &KEYS {
        let value = match k.default {
            Preset::Normal(sd) => format!("{{ normal = {{ mean = 0.0, sd = {sd:?} }} }}"),
            Preset::Fixed(v) => format!("{{ fixed = {v:?} }}"),
            Preset::Scenario if k.name == "turbulence" && sim.w20_m_s.is_none() => {
                format!("{{ fixed = \"{}\" }}", sim.turbulence.name())
            }
            Preset::Scenario if k.range == Range::Count => {
                format!("{{ fixed = {} }}", scenario_value(k, file))
            }
            Preset::Scenario => format!("{{ fixed = {:?} }}", round(scenario_value(k, file))),
        };
        out += &format!("{:<22} = {value:<40} # {}\n", k.name, k.doc);
    }
    out
}

/// `v` to 12 significant digits (the file shows 5.0, not 4.999999999999999).
fn round(v: f64) -> f64 {
    format!("{v:.12e}").parse().unwrap_or(v)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn parse(body: &str) -> Result<Dispersions, Error> {
        Dispersions::parse(&format!("[dispersions]\n{body}\n"), "test")
    }

    fn slot(name: &str) -> usize {
        KEYS.iter()
            .position(|k| k.name == name)
            .unwrap_or(usize::MAX)
    }

    fn values(d: &Dispersions, name: &str, n: u64) -> Vec<f64> {
        (0..n)
            .map(|i| d.draw(7, i).values[slot(name)].unwrap_or(f64::NAN))
            .collect()
    }

    fn mean_sd(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, var.sqrt())
    }

    #[test]
    fn bad_files_name_the_key() {
        let cases = [
            (
                "uav_north_error_m = { normal = { mean = 0, sd = -1 } }",
                "dispersions.uav_north_error_m.normal.sd",
            ),
            (
                "k_aggr = { uniform = { lo = 0.8, hi = 0.2 } }",
                "dispersions.k_aggr: uniform lo = 0.8 > hi = 0.2",
            ),
            (
                "k_aggr = { beta = { a = 1 } }",
                "dispersions.k_aggr: unknown distribution `beta`",
            ),
            (
                "wind_speed = { fixed = 3 }",
                "unknown key dispersions.wind_speed",
            ),
            (
                "k_aggr = { fixed = 1.5 }",
                "invalid dispersions.k_aggr = 1.5: allowed 0 <= value <= 1",
            ),
            (
                "k_aggr = { normal = { mean = 0.5, sd = 0.1 } }",
                "dispersions.k_aggr: a normal distribution can draw outside",
            ),
            (
                "turbulence = { choice = [\"light\", \"stormy\"] }",
                "dispersions.turbulence: unknown level \"stormy\"",
            ),
            (
                "replan_steps = { fixed = 1.5 }",
                "invalid dispersions.replan_steps = 1.5",
            ),
            (
                "k_aggr = { choice = [] }",
                "dispersions.k_aggr: `choice` takes a non-empty list",
            ),
        ];
        for (body, message) in cases {
            match parse(body) {
                Err(e) => assert!(e.to_string().contains(message), "{body}: {e}"),
                Ok(_) => panic!("{body} was accepted"),
            }
        }
    }

    #[test]
    fn the_default_file_parses_and_keeps_the_scenario() {
        let (file, _) = ScenarioFile::builtin("straight").expect("built-in");
        let d = Dispersions::parse(&default_text(&file), "default").expect("parses");
        assert!(d.keys.iter().all(Option::is_some), "every key is written");
        let draw = d.draw(1, 0);
        let v = |name: &str| draw.values[slot(name)].unwrap_or(f64::NAN);
        assert!((v("wind_speed_m_s") - 4.33f64.hypot(2.5)).abs() < 1e-10);
        assert!((v("wind_from_deg") - 330.0).abs() < 1e-3);
        assert_eq!(v("turbulence"), Level::Light.w20());
        assert_eq!(v("k_aggr"), 0.5);
    }

    #[test]
    fn draws_follow_their_distributions() {
        let n = 4000;
        let d = parse(
            "k_aggr = { uniform = { lo = 0.2, hi = 0.6 } }\n\
             uav_north_error_m = { normal = { mean = 1.0, sd = 3.0 } }\n\
             replan_steps = { choice = [1, 2, 4] }",
        )
        .expect("parses");
        // uniform on [0.2, 0.6]: mean 0.4, sd 0.4 / sqrt(12); 5 sigma bounds
        let u = values(&d, "k_aggr", n);
        assert!(u.iter().all(|x| (0.2..=0.6).contains(x)));
        let (m, s) = mean_sd(&u);
        let sd = 0.4 / 12f64.sqrt();
        assert!((m - 0.4).abs() < 5.0 * sd / (n as f64).sqrt(), "mean {m}");
        assert!((s - sd).abs() < 0.05 * sd, "sd {s}");
        let g = values(&d, "uav_north_error_m", n);
        let (m, s) = mean_sd(&g);
        assert!((m - 1.0).abs() < 5.0 * 3.0 / (n as f64).sqrt(), "mean {m}");
        assert!((s - 3.0).abs() < 0.1, "sd {s}");
        // the fraction within one sd of the mean: 68.27 %
        let within = g.iter().filter(|x| (*x - 1.0).abs() < 3.0).count() as f64 / n as f64;
        assert!((within - 0.6827).abs() < 0.03, "{within}");
        let c = values(&d, "replan_steps", n);
        for v in [1.0, 2.0, 4.0] {
            let share = c.iter().filter(|x| **x == v).count() as f64 / n as f64;
            // binomial sd sqrt(p (1 - p) / n) = 0.0075: 5 sigma
            assert!((share - 1.0 / 3.0).abs() < 0.0375, "{v}: {share}");
        }
    }

    #[test]
    fn each_key_and_the_seed_draw_from_their_own_stream() {
        let a = parse("uav_north_error_m = { normal = { mean = 0, sd = 1 } }").expect("a");
        let b = parse(
            "uav_north_error_m = { normal = { mean = 0, sd = 1 } }\n\
             k_aggr = { uniform = { lo = 0, hi = 1 } }",
        )
        .expect("b");
        for i in [0, 1, 17, 1 << 40] {
            let (da, db) = (a.draw(3, i), b.draw(3, i));
            assert_eq!(da.seed, db.seed, "the simulation seed");
            let n = slot("uav_north_error_m");
            assert_eq!(da.values[n], db.values[n], "another key's draw");
            assert_eq!(da, a.draw(3, i), "a draw depends on (seed, episode) alone");
        }
        assert_ne!(a.draw(3, 0).seed, a.draw(3, 1).seed);
        assert_ne!(a.draw(3, 0).seed, a.draw(4, 0).seed);
    }
}
