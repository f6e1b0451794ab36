//! Errors of the rdv tools, each with one clear message and an exit code.

use std::fmt;

/// An error the CLI and the Python module report.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A value out of range: names the key, the value and what is allowed.
    Input {
        /// Key, as in the scenario file (or the command-line flag).
        field: String,
        /// Offending value.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// A scenario file that is not valid TOML or not of the expected shape.
    Parse {
        /// File or source.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// Reading or writing a file failed.
    Io {
        /// Path.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Any other bad usage.
    Usage(String),
    /// A simulated flight's first plan did not converge: the onboard loop
    /// never engaged. Exit 3, as a solve that did not converge.
    NoFirstPlan {
        /// The solve's status, by name.
        status: String,
        /// The Newton iterations the solve took.
        iterations: usize,
    },
    /// The scenario fails the feasibility pre-check (docs/feasibility.md):
    /// no solve is started. Exit 2, as other bad input.
    Infeasible {
        /// The scenario's name.
        scenario: String,
        /// The aggressiveness index it was checked at.
        k_aggr: f64,
        /// Each failed check, in words.
        reasons: Vec<String>,
    },
    /// Not the user's fault.
    Internal(String),
    /// Standard output was closed by its reader (`rdv inspect F | head
    /// -1`): the command ends quietly, as a program killed by SIGPIPE.
    ClosedOutput,
    /// Writing to standard output failed otherwise (a full device).
    Output(String),
}

impl Error {
    /// An [`Error::Input`].
    pub fn input(field: &str, value: f64, allowed: &str) -> Self {
        Error::Input {
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        }
    }

    /// Maps a core validation error to the scenario file's keys and units.
    pub fn from_core(e: rdv_core::validate::InputError) -> Self {
        let (key, factor) = file_key(e.field);
        let key = match e.index {
            Some(i) => format!("{key}[{i}]"),
            None => key.to_string(),
        };
        let mut allowed = e.allowed.to_string();
        for (core, _) in KEYS {
            // only dotted names: bare words such as `dt` also appear in prose
            if core.contains('.') && allowed.contains(core) {
                allowed = allowed.replace(core, file_key(core).0);
            }
        }
        Error::Input {
            field: key,
            value: e.value * factor,
            allowed,
        }
    }

    /// Process exit code: 2 for bad input, 3 for a flight without a first
    /// plan, 1 for internal errors and
    /// failed writes to standard output, 141 (128 + SIGPIPE) for a closed one.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Internal(_) | Error::Output(_) => 1,
            Error::ClosedOutput => 141,
            Error::NoFirstPlan { .. } => 3,
            _ => 2,
        }
    }
}

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// Core field name -> (scenario-file key, factor from core to file units).
const KEYS: &[(&str, (&str, f64))] = &[
    ("uav.mass", ("uav.mass_kg", 1.0)),
    ("uav.wing_area", ("uav.wing_area_m2", 1.0)),
    ("uav.air_density", ("uav.air_density_kg_m3", 1.0)),
    ("uav.gravity", ("uav.gravity_m_s2", 1.0)),
    ("limits.airspeed_min", ("limits.airspeed_min_m_s", 1.0)),
    ("limits.airspeed_max", ("limits.airspeed_max_m_s", 1.0)),
    (
        "limits.flight_path_min",
        ("limits.flight_path_min_deg", DEG),
    ),
    (
        "limits.flight_path_max",
        ("limits.flight_path_max_deg", DEG),
    ),
    ("limits.thrust_max", ("limits.thrust_max_n", 1.0)),
    ("limits.roll_max", ("limits.roll_max_deg", DEG)),
    ("limits.roll_rate_max", ("limits.roll_rate_max_deg_s", DEG)),
    ("limits.ugv_accel_max", ("limits.ugv_accel_max_m_s2", 1.0)),
    ("limits.ground_scale", ("limits.ground_scale_m", 1.0)),
    ("limits.dock_x", ("limits.dock_x_m", 1.0)),
    ("limits.dock_y", ("limits.dock_y_m", 1.0)),
    ("limits.dock_z", ("limits.dock_z_m", 1.0)),
    ("limits.dock_course", ("limits.dock_course_deg", DEG)),
    ("wind.north", ("wind.north_m_s", 1.0)),
    ("wind.east", ("wind.east_m_s", 1.0)),
    ("wind.down", ("wind.down_m_s", 1.0)),
    ("uav0.north", ("uav_initial.north_m", 1.0)),
    ("uav0.east", ("uav_initial.east_m", 1.0)),
    ("uav0.down", ("uav_initial.down_m", 1.0)),
    ("uav0.speed", ("uav_initial.ground_speed_m_s", 1.0)),
    ("uav0.flight_path", ("uav_initial.flight_path_deg", DEG)),
    ("uav0.course", ("uav_initial.course_deg", DEG)),
    ("uav0.roll", ("uav_initial.roll_deg", DEG)),
    ("ugv0.speed", ("ugv.speed_m_s", 1.0)),
    ("t_m", ("manoeuvre.start_time_s", 1.0)),
    ("s_f", ("manoeuvre.descent_distance_max_m", 1.0)),
    ("v0", ("manoeuvre.cruise_speed_m_s", 1.0)),
    ("v_f", ("manoeuvre.final_speed_m_s", 1.0)),
    ("glide_airspeed", ("manoeuvre.glide_airspeed_m_s", 1.0)),
    ("dt", ("grid.dt_s", 1.0)),
    ("t_tail", ("grid.tail_s", 1.0)),
    ("horizon", ("grid.horizon_s", 1.0)),
    ("touchdown.e_chi_deg", ("touchdown.e_chi_deg", DEG)),
    ("onboard.climb_angle_deg", ("onboard.climb_angle_deg", DEG)),
    (
        "simulation.roll_noise_deg",
        ("simulation.roll_noise_deg", DEG),
    ),
];

fn file_key(core: &str) -> (&str, f64) {
    KEYS.iter()
        .find(|(c, _)| *c == core)
        .map(|(_, k)| *k)
        .unwrap_or((core, 1.0))
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input {
                field,
                value,
                allowed,
            } => {
                let a = value.abs();
                // whole numbers as written (a thread count is no float)
                let shown = if value.fract() == 0.0 && a < 9.007e15 {
                    format!("{value:.0}")
                } else if a != 0.0 && a.is_finite() && !(1e-4..1e9).contains(&a) {
                    format!("{value:e}")
                } else {
                    format!("{value}")
                };
                if field.contains(' ') {
                    // a phrase naming where the value came from
                    write!(f, "{field} = {shown}, allowed {allowed}")
                } else {
                    write!(f, "invalid {field} = {shown}: allowed {allowed}")
                }
            }
            Error::Parse { origin, message } => {
                write!(f, "cannot parse {origin}: {}", excerpt(message.trim_end()))
            }
            Error::Io { path, message } => write!(f, "{path}: {message}"),
            Error::Usage(m) => write!(f, "{m}"),
            Error::NoFirstPlan { status, iterations } => write!(
                f,
                "the first plan did not converge ({status} after {iterations} iterations): \
                 the onboard loop did not engage"
            ),
            Error::Infeasible {
                scenario,
                k_aggr,
                reasons,
            } => {
                write!(
                    f,
                    "scenario '{scenario}' at k_aggr = {k_aggr} fails the feasibility pre-check (docs/feasibility.md); nothing was solved:"
                )?;
                for r in reasons {
                    write!(f, "\n  - {r}")?;
                }
                Ok(())
            }
            Error::Internal(m) => write!(f, "internal error: {m}"),
            Error::ClosedOutput => write!(f, "standard output was closed"),
            Error::Output(m) => write!(f, "cannot write to standard output: {m}"),
        }
    }
}

impl std::error::Error for Error {}

/// Most characters of one line of user input an error quotes.
const EXCERPT: usize = 200;

/// `text` with every line cut to [`EXCERPT`] characters (`...` where cut):
/// a parser quotes the offending line, which may be megabytes long.
pub(crate) fn excerpt(text: &str) -> String {
    text.lines()
        .map(|l| match l.char_indices().nth(EXCERPT) {
            Some((i, _)) => format!("{}...", &l[..i]),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}
