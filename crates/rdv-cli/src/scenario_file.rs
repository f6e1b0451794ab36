//! Scenario files (TOML): every parameter explicit, units in the key names,
//! unknown keys rejected; conversion to the core's [`Scenario`] and solver
//! [`Settings`], with errors that name the key, the value and the allowed range.

use crate::error::Error;
use crate::sim::config::{OnboardSection, SimulationSection, TouchdownSection};
use rdv_core::model::UavState;
use rdv_core::params::{Limits, Uav};
use rdv_core::path::{Path, PathError, Segment};
use rdv_core::pronto::Settings;
use rdv_core::scenario::{DesiredSpeed, Horizon, Scenario, Weights};
use rdv_core::wind::Wind;
use serde::{Deserialize, Serialize};

/// The straight-line scenario file shipped in `scenarios/` and built into the binary.
pub const STRAIGHT_TOML: &str = include_str!("../../../scenarios/straight.toml");
/// The 90-degree-turn scenario file.
pub const TURN90_TOML: &str = include_str!("../../../scenarios/turn90.toml");

/// The built-in scenarios: name and file text.
pub const BUILTIN: [(&str, &str); 2] = [("straight", STRAIGHT_TOML), ("turn90", TURN90_TOML)];

/// The text of a built-in scenario.
pub fn builtin_text(name: &str) -> Result<&'static str, Error> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
        .ok_or_else(|| {
            Error::Usage(format!(
                "unknown scenario '{name}': allowed straight, turn90"
            ))
        })
}

/// Whether `c` may stand in a file name rdv makes: `[A-Za-z0-9_.-]`.
fn file_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')
}

/// `name` as part of a file name in the working directory: every character
/// outside `[A-Za-z0-9_.-]` (a `/` above all) becomes `_`, and a leading
/// dot is prefixed with `_`, so a scenario named `../x` or `/etc/x` writes
/// nowhere but here.
pub fn file_name_part(name: &str) -> String {
    let safe: String = name
        .chars()
        .map(|c| if file_name_char(c) { c } else { '_' })
        .collect();
    if safe.is_empty() || safe.starts_with('.') {
        format!("_{safe}")
    } else {
        safe
    }
}

/// Checks a scenario name for use in file names: 1 to 64 of
/// `[A-Za-z0-9_.-]`, not starting with a dot (a name that
/// [`file_name_part`] keeps as it is).
pub fn check_name(name: &str) -> Result<(), Error> {
    let ok = (1..=64).contains(&name.len()) && file_name_part(name) == name;
    if ok {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "invalid scenario name '{}': allowed 1 to 64 of A-Z a-z 0-9 _ . -, not starting with '.'",
            crate::error::excerpt(name)
        )))
    }
}

/// A scenario file's `text` with its top-level `name` set to `name`
/// (checked), every other byte kept: comments and layout survive.
pub fn renamed(text: &str, name: &str) -> Result<String, Error> {
    check_name(name)?;
    // a top-level key comes before the first table header
    let (mut done, mut in_table) = (false, false);
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            in_table |= l.trim_start().starts_with('[');
            let key = l.split('=').next().unwrap_or("").trim();
            if !done && !in_table && key == "name" && l.contains('=') {
                done = true;
                format!("name = \"{name}\"")
            } else {
                l.to_string()
            }
        })
        .collect();
    if !done {
        return Err(Error::Internal("the scenario text has no name line".into()));
    }
    Ok(lines.join("\n") + "\n")
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name, used in output file names.
    pub name: String,
    /// What the scenario is.
    pub description: String,
    /// UAV parameters.
    pub uav: UavSection,
    /// Limits.
    pub limits: LimitsSection,
    /// Wind.
    pub wind: WindSection,
    /// Initial UAV state.
    pub uav_initial: UavInitialSection,
    /// UGV start and path.
    pub ugv: UgvSection,
    /// Manoeuvre (model.md §7).
    pub manoeuvre: ManoeuvreSection,
    /// Time grid.
    pub grid: GridSection,
    /// Cost and regulator weights.
    pub weights: WeightsSection,
    /// Solver settings.
    pub solver: SolverSection,
    /// The simulator's disturbances, sensors and onboard loop (`rdv
    /// simulate`; every key optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationSection>,
    /// The onboard loop and the weights of its plans (`rdv simulate`,
    /// `rdv companion`; every key optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onboard: Option<OnboardSection>,
    /// What counts as a landing (every key optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub touchdown: Option<TouchdownSection>,
}

/// `[uav]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct UavSection {
    pub mass_kg: f64,
    pub wing_area_m2: f64,
    pub drag_zero_lift: f64,
    pub drag_induced: f64,
    pub air_density_kg_m3: f64,
    pub gravity_m_s2: f64,
}

/// `[limits]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LimitsSection {
    pub airspeed_min_m_s: f64,
    pub airspeed_max_m_s: f64,
    pub load_factor_min: f64,
    pub load_factor_max: f64,
    pub flight_path_min_deg: f64,
    pub flight_path_max_deg: f64,
    pub thrust_max_n: f64,
    pub roll_max_deg: f64,
    pub roll_rate_max_deg_s: f64,
    pub lift_coefficient_max: f64,
    pub ugv_accel_max_m_s2: f64,
    pub ground_scale_m: f64,
    pub dock_x_m: f64,
    pub dock_y_m: f64,
    pub dock_z_m: f64,
    pub dock_course_deg: f64,
}

/// `[wind]` (NED, inertial)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct WindSection {
    pub north_m_s: f64,
    pub east_m_s: f64,
    pub down_m_s: f64,
}

/// `[uav_initial]` (NED; `down_m = -50` is 50 m above ground)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct UavInitialSection {
    pub north_m: f64,
    pub east_m: f64,
    pub down_m: f64,
    pub ground_speed_m_s: f64,
    pub course_deg: f64,
    pub flight_path_deg: f64,
    pub roll_deg: f64,
}

/// `[ugv]` and its `[[ugv.path]]` segments
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct UgvSection {
    pub start_north_m: f64,
    pub start_east_m: f64,
    pub heading_deg: f64,
    pub speed_m_s: f64,
    pub curvature_transition_m: f64,
    pub path: Vec<SegmentEntry>,
}

/// One path segment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum SegmentEntry {
    /// A straight.
    Straight {
        /// Length \[m\].
        length_m: f64,
    },
    /// An arc; positive angle turns right (NED).
    Arc {
        /// Radius \[m\].
        radius_m: f64,
        /// Turn angle \[deg\].
        angle_deg: f64,
    },
}

impl SegmentEntry {
    /// The core's segment (angles in radians), unchecked: the path's
    /// construction checks it.
    pub fn segment(&self) -> Segment {
        match *self {
            SegmentEntry::Straight { length_m } => Segment::Straight { length: length_m },
            SegmentEntry::Arc {
                radius_m,
                angle_deg,
            } => Segment::Arc {
                radius: radius_m,
                angle: angle_deg * DEG,
            },
        }
    }
}

/// `[manoeuvre]` (model.md §7)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ManoeuvreSection {
    pub start_time_s: f64,
    pub descent_distance_max_m: f64,
    pub cruise_speed_m_s: f64,
    pub final_speed_m_s: f64,
    /// The airspeed whose zero-thrust glide is `k_aggr = 1`'s descent
    /// (default: `limits.airspeed_max_m_s`, model.md §7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub glide_airspeed_m_s: Option<f64>,
    /// The desired speed's rule (default `descent`, model.md §7;
    /// `road_limited`: never above the road's speed limit; `vehicle_limited`:
    /// that, and the UAV's ground speed held to flyable airspeeds, leading
    /// or trailing the UGV; docs/envelope.md).
    #[serde(default, skip_serializing_if = "is_default_speed")]
    pub desired_speed: DesiredSpeed,
}

/// Whether `manoeuvre.desired_speed` is the default, left out when written.
fn is_default_speed(d: &DesiredSpeed) -> bool {
    *d == DesiredSpeed::default()
}

/// `[grid]`: give exactly one of `tail_s` or `horizon_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct GridSection {
    pub dt_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tail_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon_s: Option<f64>,
}

/// `[weights]`: diagonals in the model.md §4 state/input order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct WeightsSection {
    pub q: [f64; 9],
    pub r: [f64; 4],
    pub p1: [f64; 9],
    pub q_reg: [f64; 9],
    pub r_reg: [f64; 4],
    pub p_reg: [f64; 9],
}

/// `solver.second_order`: which second derivatives second-order directions use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum SecondOrder {
    None,
    Cost,
    Full,
}

impl From<SecondOrder> for rdv_core::pronto::Curvature {
    fn from(s: SecondOrder) -> Self {
        match s {
            SecondOrder::None => Self::None,
            SecondOrder::Cost => Self::Cost,
            SecondOrder::Full => Self::Full,
        }
    }
}

/// `solver.initial`: the trajectory a cold solve starts from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum InitialTrajectory {
    Straight,
    #[default]
    Projected,
}

impl From<InitialTrajectory> for rdv_core::pronto::Initial {
    fn from(s: InitialTrajectory) -> Self {
        match s {
            InitialTrajectory::Straight => Self::Straight,
            InitialTrajectory::Projected => Self::Projected,
        }
    }
}

/// `[solver]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SolverSection {
    pub max_iterations: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_time_s: Option<f64>,
    pub tolerance: f64,
    pub stage_tolerance: f64,
    pub feasibility_tolerance: f64,
    pub armijo_c: f64,
    pub armijo_beta: f64,
    pub max_backtracks: usize,
    pub eps_initial: f64,
    pub eps_final: f64,
    pub eps_factor: f64,
    pub delta_initial: f64,
    pub delta_factor: f64,
    pub kappa: f64,
    pub violation_weight: f64,
    pub feasibility_tracking_scale: f64,
    pub feasibility_eps_final: f64,
    pub max_refinements: usize,
    pub second_order: SecondOrder,
    pub second_order_switch: usize,
    pub first_order_iterations: usize,
    #[serde(default)]
    pub initial: InitialTrajectory,
}

fn finite(key: &str, v: f64) -> Result<f64, Error> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::input(key, v, "a finite number"))
    }
}

impl ScenarioFile {
    /// Parses TOML text (syntax errors carry line and column).
    pub fn parse(text: &str, origin: &str) -> Result<Self, Error> {
        toml::from_str(text).map_err(|e| {
            // one line: where, then what (the parser's own text has a snippet)
            let at = e.span().map(|span| {
                let before = text.get(..span.start).unwrap_or("");
                let line = before.matches('\n').count() + 1;
                let start = before.rfind('\n').map_or(0, |i| i + 1);
                let column = before.len() - start + 1;
                let source = text.get(start..).unwrap_or("").lines().next().unwrap_or("");
                let source = source.split('#').next().unwrap_or("").trim();
                format!("line {line}, column {column} (`{source}`): ")
            });
            Error::Parse {
                origin: origin.to_string(),
                message: format!("{}{}", at.unwrap_or_default(), e.message().trim()),
            }
        })
    }

    /// Reads and parses a file (`-`: standard input); returns it with its
    /// text.
    pub fn load(path: &std::path::Path) -> Result<(Self, String), Error> {
        let text = crate::files::read_text(path)?;
        let origin = if crate::files::is_stdin(path) {
            "standard input".to_string()
        } else {
            path.display().to_string()
        };
        Ok((Self::parse(&text, &origin)?, text))
    }

    /// The file at `path`, or without one the built-in straight-line
    /// scenario (the commands' default), with its text.
    pub fn load_or_default(path: Option<&std::path::Path>) -> Result<(Self, String), Error> {
        match path {
            Some(p) => Self::load(p),
            None => Self::builtin("straight").map(|(f, text)| (f, text.to_string())),
        }
    }

    /// A built-in scenario by name (one of [`BUILTIN`]), with its text.
    pub fn builtin(name: &str) -> Result<(Self, &'static str), Error> {
        let text = builtin_text(name)?;
        Ok((Self::parse(text, &format!("built-in {name}"))?, text))
    }

    /// The TOML text of this scenario.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The core scenario and solver settings, validated: every number finite
    /// and in range (errors name the key).
    pub fn to_core(&self) -> Result<(Scenario, Settings), Error> {
        let uav = self.uav.to_core()?;
        let path = self.ugv.path()?;
        let scenario = Scenario {
            uav,
            limits: self.limits.to_core(),
            wind: Wind {
                north: self.wind.north_m_s,
                east: self.wind.east_m_s,
                down: self.wind.down_m_s,
            },
            path,
            uav0: self.uav_initial.to_core(),
            ugv_speed0: self.ugv.speed_m_s,
            t_m: self.manoeuvre.start_time_s,
            s_f: self.manoeuvre.descent_distance_max_m,
            v0: self.manoeuvre.cruise_speed_m_s,
            v_f: self.manoeuvre.final_speed_m_s,
            glide_airspeed: self
                .manoeuvre
                .glide_airspeed_m_s
                .unwrap_or(self.limits.airspeed_max_m_s),
            desired_speed: self.manoeuvre.desired_speed,
            dt: self.grid.dt_s,
            horizon: self.grid.horizon()?,
            weights: self.weights.to_core(),
        };
        // the core's validation, with its field names mapped to the file's keys
        rdv_core::validate::scenario(&scenario, 0.5).map_err(Error::from_core)?;
        Ok((scenario, self.solver.to_core()?))
    }
}

const DEG: f64 = std::f64::consts::PI / 180.0;

impl UavSection {
    /// The UAV's parameters (finite: the core checks their ranges).
    fn to_core(&self) -> Result<Uav, Error> {
        let u = self;
        for (k, v) in [
            ("uav.mass_kg", u.mass_kg),
            ("uav.wing_area_m2", u.wing_area_m2),
            ("uav.drag_zero_lift", u.drag_zero_lift),
            ("uav.drag_induced", u.drag_induced),
            ("uav.air_density_kg_m3", u.air_density_kg_m3),
            ("uav.gravity_m_s2", u.gravity_m_s2),
        ] {
            finite(k, v)?;
        }
        Ok(Uav {
            mass: u.mass_kg,
            wing_area: u.wing_area_m2,
            drag_zero_lift: u.drag_zero_lift,
            drag_induced: u.drag_induced,
            air_density: u.air_density_kg_m3,
            gravity: u.gravity_m_s2,
        })
    }
}

impl LimitsSection {
    /// The limits in the core's units (radians).
    fn to_core(&self) -> Limits {
        let l = self;
        Limits {
            airspeed_min: l.airspeed_min_m_s,
            airspeed_max: l.airspeed_max_m_s,
            load_factor_min: l.load_factor_min,
            load_factor_max: l.load_factor_max,
            flight_path_min: l.flight_path_min_deg * DEG,
            flight_path_max: l.flight_path_max_deg * DEG,
            thrust_max: l.thrust_max_n,
            roll_max: l.roll_max_deg * DEG,
            roll_rate_max: l.roll_rate_max_deg_s * DEG,
            lift_coefficient_max: l.lift_coefficient_max,
            ugv_accel_max: l.ugv_accel_max_m_s2,
            ground_scale: l.ground_scale_m,
            dock_x: l.dock_x_m,
            dock_y: l.dock_y_m,
            dock_z: l.dock_z_m,
            dock_course: l.dock_course_deg * DEG,
        }
    }
}

impl UavInitialSection {
    /// The initial UAV state (inertial, radians).
    fn to_core(&self) -> UavState {
        let a = self;
        UavState {
            position: [a.north_m, a.east_m, a.down_m],
            speed: a.ground_speed_m_s,
            flight_path: a.flight_path_deg * DEG,
            course: a.course_deg * DEG,
            roll: a.roll_deg * DEG,
        }
    }
}

impl GridSection {
    /// The horizon rule: exactly one of `tail_s` and `horizon_s`.
    fn horizon(&self) -> Result<Horizon, Error> {
        match (self.tail_s, self.horizon_s) {
            (Some(t), None) => Ok(Horizon::Tail(t)),
            (None, Some(t)) => Ok(Horizon::Fixed(t)),
            _ => Err(Error::Usage(
                "grid: give exactly one of tail_s or horizon_s".to_string(),
            )),
        }
    }
}

impl WeightsSection {
    /// The weights (the core checks them).
    fn to_core(&self) -> Weights {
        let w = self;
        Weights {
            q: w.q,
            r: w.r,
            p1: w.p1,
            q_reg: w.q_reg,
            r_reg: w.r_reg,
            p_reg: w.p_reg,
        }
    }
}

impl SolverSection {
    /// The solver settings, validated.
    fn to_core(&self) -> Result<Settings, Error> {
        let s = self;
        if let Some(t) = s.max_time_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::input(
                    "solver.max_time_s",
                    t,
                    "a finite number > 0 (omit for no limit)",
                ));
            }
        }
        let settings = Settings {
            max_iterations: s.max_iterations,
            max_time: s.max_time_s.unwrap_or(f64::INFINITY),
            tolerance: s.tolerance,
            stage_tolerance: s.stage_tolerance,
            feasibility_tolerance: s.feasibility_tolerance,
            armijo_c: s.armijo_c,
            armijo_beta: s.armijo_beta,
            max_backtracks: s.max_backtracks,
            eps_initial: s.eps_initial,
            eps_final: s.eps_final,
            eps_factor: s.eps_factor,
            delta_initial: s.delta_initial,
            delta_factor: s.delta_factor,
            kappa: s.kappa,
            violation_weight: s.violation_weight,
            feasibility_tracking_scale: s.feasibility_tracking_scale,
            feasibility_eps_final: s.feasibility_eps_final,
            max_refinements: s.max_refinements,
            second_order: s.second_order.into(),
            second_order_switch: s.second_order_switch,
            first_order_iterations: s.first_order_iterations,
            warm_start: false,
            initial: s.initial.into(),
        };
        settings.validate().map_err(Error::from_core)?;
        Ok(settings)
    }
}

impl UgvSection {
    /// The UGV's path (segments finite, then the core's checks).
    fn path(&self) -> Result<Path, Error> {
        let mut segments = Vec::with_capacity(self.path.len());
        for (i, s) in self.path.iter().enumerate() {
            match *s {
                SegmentEntry::Straight { length_m } => {
                    finite_indexed("length_m", i, length_m)?;
                }
                SegmentEntry::Arc {
                    radius_m,
                    angle_deg,
                } => {
                    finite_indexed("radius_m", i, radius_m)?;
                    finite_indexed("angle_deg", i, angle_deg)?;
                }
            }
            segments.push(s.segment());
        }
        Path::new(
            &segments,
            [
                finite("ugv.start_north_m", self.start_north_m)?,
                finite("ugv.start_east_m", self.start_east_m)?,
            ],
            finite("ugv.heading_deg", self.heading_deg)? * DEG,
            self.curvature_transition_m,
        )
        .map_err(|e| self.path_error(e))
    }

    fn path_error(&self, e: PathError) -> Error {
        match e {
            PathError::Empty => {
                Error::Usage("ugv.path: at least one segment is required".to_string())
            }
            PathError::TooManySegments(n) => {
                Error::input("ugv.path", n as f64, "at most 32 segments")
            }
            PathError::InvalidSegment { index } => {
                let (key, value) = match self.path.get(index) {
                    Some(SegmentEntry::Straight { length_m }) => ("length_m", *length_m),
                    Some(SegmentEntry::Arc {
                        radius_m,
                        angle_deg,
                    }) => {
                        if radius_m.is_nan() || *radius_m <= 0.0 {
                            ("radius_m", *radius_m)
                        } else {
                            ("angle_deg", *angle_deg)
                        }
                    }
                    None => ("segment", f64::NAN),
                };
                Error::Input {
                    field: format!("ugv.path[{index}].{key}"),
                    value,
                    allowed: "a finite number > 0 (angle: non-zero)".to_string(),
                }
            }
            PathError::InvalidTransition { index } => Error::Input {
                field: "ugv.curvature_transition_m".to_string(),
                value: self.curvature_transition_m,
                allowed: format!("a finite number >= 0 and no longer than segment {index}"),
            },
            PathError::InvalidStart => {
                Error::Usage("ugv start position and heading must be finite".to_string())
            }
        }
    }
}

fn finite_indexed(key: &str, i: usize, v: f64) -> Result<f64, Error> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::Input {
            field: format!("ugv.path[{i}].{key}"),
            value: v,
            allowed: "a finite number".to_string(),
        })
    }
}
