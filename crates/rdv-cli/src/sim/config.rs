//! The scenario file's `[simulation]` and `[touchdown]` sections (every key
//! optional, its default documented, unknown keys rejected) and their
//! conversion to a flight's settings, checked with errors naming the key.

use super::flight::FlightSettings;
use super::sensors::SensorNoise;
use super::truth::{AccelFault, UgvResponse};
use super::wind::{Gust, Shear, WindSettings, KNOT};
use crate::error::Error;
use crate::overrides::Precheck;
use crate::precheck::refuse_failed;
use rdv_core::assessment::{assess, CheckKind};
use rdv_core::onboard::{GoAround, LoopSettings, Replanning, Touchdown};
use rdv_core::scenario::Scenario;
use serde::{Deserialize, Serialize};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// MIL-F-8785C's turbulence levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// No turbulence.
    None,
    /// `W20` = 15 kt.
    Light,
    /// `W20` = 30 kt.
    Moderate,
    /// `W20` = 45 kt.
    Severe,
}

impl Level {
    /// The level's `W20` \[m/s\].
    pub fn w20(self) -> f64 {
        match self {
            Level::None => 0.0,
            Level::Light => 15.0 * KNOT,
            Level::Moderate => 30.0 * KNOT,
            Level::Severe => 45.0 * KNOT,
        }
    }

    /// The level named `name` (`none`, `light`, `moderate`, `severe`).
    pub fn from_name(name: &str) -> Option<Self> {
        [Level::None, Level::Light, Level::Moderate, Level::Severe]
            .into_iter()
            .find(|l| l.name() == name)
    }

    /// Lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Level::None => "none",
            Level::Light => "light",
            Level::Moderate => "moderate",
            Level::Severe => "severe",
        }
    }
}

/// `simulation.shear`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShearKind {
    /// MIL-F-8785C's log profile.
    Log,
    /// None.
    None,
}

impl ShearKind {
    /// The shear named `name` (`log`, `none`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "log" => Some(ShearKind::Log),
            "none" => Some(ShearKind::None),
            _ => None,
        }
    }
}

/// `onboard.replan`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplanKind {
    /// Real-time iterations (`replan_steps` Newton steps).
    RealTime,
    /// Full warm-started solves.
    Full,
    /// No replanning: the regulator alone.
    Off,
}

impl ReplanKind {
    /// The kind named `name` (`real_time`, `full`, `off`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "real_time" => Some(ReplanKind::RealTime),
            "full" => Some(ReplanKind::Full),
            "off" => Some(ReplanKind::Off),
            _ => None,
        }
    }
}

/// `[[simulation.gust]]`: a 1-cosine gust.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct GustEntry {
    pub start_s: f64,
    pub length_m: f64,
    #[serde(default)]
    pub north_m_s: f64,
    #[serde(default)]
    pub east_m_s: f64,
    #[serde(default)]
    pub down_m_s: f64,
}

/// `[[simulation.ugv_fault]]`: an acceleration added to the UGV's command.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct UgvFaultEntry {
    pub start_s: f64,
    pub duration_s: f64,
    pub accel_m_s2: f64,
}

/// `[simulation]`: the disturbances, the sensors and the UGV's response
/// (model.md §10). Every key is optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct SimulationSection {
    pub turbulence: Level,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub w20_m_s: Option<f64>,
    pub shear: ShearKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_reference_height_m: Option<f64>,
    pub seed: u64,
    pub step_s: f64,
    pub position_noise_m: f64,
    pub velocity_noise_m_s: f64,
    pub roll_noise_deg: f64,
    pub ugv_arc_noise_m: f64,
    pub ugv_speed_noise_m_s: f64,
    pub wind_estimate_time_s: f64,
    pub wind_estimate_bias_m_s: [f64; 3],
    pub ugv_lag_s: f64,
    pub ugv_accel_noise_m_s2: f64,
    pub ugv_accel_noise_time_s: f64,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub gust: Vec<GustEntry>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ugv_fault: Vec<UgvFaultEntry>,
}

impl Default for SimulationSection {
    fn default() -> Self {
        let s = SensorNoise::default();
        let u = UgvResponse::default();
        Self {
            turbulence: Level::Light,
            w20_m_s: None,
            shear: ShearKind::Log,
            shear_reference_height_m: None,
            seed: 1,
            step_s: 0.01,
            position_noise_m: s.position,
            velocity_noise_m_s: s.velocity,
            roll_noise_deg: s.roll / DEG,
            ugv_arc_noise_m: s.ugv_arc,
            ugv_speed_noise_m_s: s.ugv_speed,
            wind_estimate_time_s: s.wind_time,
            wind_estimate_bias_m_s: s.wind_bias,
            ugv_lag_s: u.lag,
            ugv_accel_noise_m_s2: u.noise,
            ugv_accel_noise_time_s: u.noise_time,
            gust: Vec::new(),
            ugv_fault: Vec::new(),
        }
    }
}

/// `[onboard]`: the onboard loop (solver.md §8) and the weights of its
/// plans. Every key is optional. The loop plans with the scenario's cost,
/// but with the relative position weighted by `position_weight` (the
/// terminal weight ten times that) and the projection's regulator weights
/// `q_reg`, `r_reg`, `p_reg`: the regulator is the loop's tracking
/// feedback (docs/simulation.md). Its plans touch down at the scenario's
/// `v_f` plus `final_speed_margin_m_s` \[m/s\], the margin over the stall
/// that turbulence asks of an approach (solver.md §8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct OnboardSection {
    pub control_rate_hz: f64,
    pub replan: ReplanKind,
    pub replan_steps: usize,
    pub replan_period_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan_deadline_s: Option<f64>,
    pub decision_height_m: f64,
    pub commit_height_m: f64,
    pub max_failed_replans: usize,
    pub max_relative_decrement: f64,
    pub safe_height_m: f64,
    pub climb_angle_deg: f64,
    pub go_around_airspeed_m_s: f64,
    pub go_around_load_factor_max: f64,
    pub position_weight: f64,
    pub final_speed_margin_m_s: f64,
    pub q_reg: [f64; 9],
    pub r_reg: [f64; 4],
    pub p_reg: [f64; 9],
}

impl Default for OnboardSection {
    fn default() -> Self {
        let l = LoopSettings::default();
        let g = GoAround::default();
        let q_reg = [1.0, 1.0, 100.0, 10.0, 100.0, 10.0, 10.0, 0.1, 1e-4];
        Self {
            control_rate_hz: l.control_rate,
            replan: ReplanKind::RealTime,
            replan_steps: rdv_core::onboard::REAL_TIME_STEPS,
            replan_period_s: l.replan_period,
            replan_deadline_s: None,
            decision_height_m: l.decision_height,
            commit_height_m: l.commit_height,
            max_failed_replans: l.max_failed_replans,
            max_relative_decrement: l.max_relative_decrement,
            safe_height_m: g.safe_height,
            climb_angle_deg: g.climb_angle / DEG,
            go_around_airspeed_m_s: g.airspeed,
            go_around_load_factor_max: g.load_factor_max,
            position_weight: 0.1,
            final_speed_margin_m_s: FINAL_SPEED_MARGIN,
            q_reg,
            r_reg: [1.0, 10.0, 1.0, 1.0],
            p_reg: q_reg.map(|v| 10.0 * v),
        }
    }
}

/// `[touchdown]`: what counts as a landing (model.md §10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct TouchdownSection {
    pub e_x_m: f64,
    pub e_y_m: f64,
    pub e_v_m_s: f64,
    pub e_chi_deg: f64,
    pub sink_rate_m_s: f64,
}

impl Default for TouchdownSection {
    fn default() -> Self {
        let t = Touchdown::default();
        Self {
            e_x_m: t.e_x,
            e_y_m: t.e_y,
            e_v_m_s: t.e_v,
            e_chi_deg: t.e_chi / DEG,
            sink_rate_m_s: t.sink_rate,
        }
    }
}

/// A value that must be finite and `>= 0`, or the error naming `key`.
fn non_negative(key: &str, v: f64) -> Result<f64, Error> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::input(key, v, "a finite number >= 0"))
    }
}

fn finite(key: &str, v: f64) -> Result<f64, Error> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::input(key, v, "a finite number"))
    }
}

impl SimulationSection {
    /// The `W20` \[m/s\]: the explicit one, else the level's.
    pub fn w20(&self) -> f64 {
        self.w20_m_s.unwrap_or(self.turbulence.w20())
    }

    /// The `[[simulation.gust]]` entries, checked.
    fn gusts(&self) -> Result<Vec<Gust>, Error> {
        let mut gusts = Vec::new();
        for (i, g) in self.gust.iter().enumerate() {
            let key = |k: &str| format!("simulation.gust[{i}].{k}");
            finite(&key("start_s"), g.start_s)?;
            if !(g.length_m.is_finite() && g.length_m > 0.0) {
                return Err(Error::input(
                    &key("length_m"),
                    g.length_m,
                    "a finite number > 0",
                ));
            }
            let a = [
                finite(&key("north_m_s"), g.north_m_s)?,
                finite(&key("east_m_s"), g.east_m_s)?,
                finite(&key("down_m_s"), g.down_m_s)?,
            ];
            gusts.push(Gust {
                start: g.start_s,
                length: g.length_m,
                amplitude: a,
            });
        }
        Ok(gusts)
    }

    /// The `[[simulation.ugv_fault]]` entries, checked.
    fn ugv_faults(&self) -> Result<Vec<AccelFault>, Error> {
        let mut faults = Vec::new();
        for (i, f) in self.ugv_fault.iter().enumerate() {
            let key = |k: &str| format!("simulation.ugv_fault[{i}].{k}");
            finite(&key("start_s"), f.start_s)?;
            non_negative(&key("duration_s"), f.duration_s)?;
            finite(&key("accel_m_s2"), f.accel_m_s2)?;
            faults.push(AccelFault {
                start: f.start_s,
                duration: f.duration_s,
                accel: f.accel_m_s2,
            });
        }
        Ok(faults)
    }

    /// The flight's settings for `scenario` with touchdown tolerances
    /// `touchdown`, every value checked (errors name the key).
    pub fn to_flight(
        &self,
        scenario: &Scenario,
        onboard: &OnboardSection,
        touchdown: &TouchdownSection,
        threads: usize,
    ) -> Result<FlightSettings, Error> {
        let s = self;
        let step = s.step_s;
        if !(step.is_finite() && step > 0.0 && step <= 0.1) {
            return Err(Error::input(
                "simulation.step_s",
                step,
                "0 < step_s <= 0.1 s",
            ));
        }
        let w20 = non_negative("simulation.w20_m_s", s.w20())?;
        let shear = match s.shear {
            ShearKind::None => Shear::None,
            ShearKind::Log => {
                let h = s
                    .shear_reference_height_m
                    .unwrap_or(-scenario.uav0.position[2]);
                if !(h.is_finite() && h > 0.1) {
                    return Err(Error::input(
                        "simulation.shear_reference_height_m",
                        h,
                        "a finite number > 0.1 m",
                    ));
                }
                Shear::Log {
                    reference_height: h,
                }
            }
        };
        let gusts = self.gusts()?;
        let faults = self.ugv_faults()?;
        let bias = s.wind_estimate_bias_m_s;
        for (i, b) in bias.iter().enumerate() {
            finite(&format!("simulation.wind_estimate_bias_m_s[{i}]"), *b)?;
        }
        let sensors = SensorNoise {
            position: non_negative("simulation.position_noise_m", s.position_noise_m)?,
            velocity: non_negative("simulation.velocity_noise_m_s", s.velocity_noise_m_s)?,
            roll: non_negative("simulation.roll_noise_deg", s.roll_noise_deg)? * DEG,
            ugv_arc: non_negative("simulation.ugv_arc_noise_m", s.ugv_arc_noise_m)?,
            ugv_speed: non_negative("simulation.ugv_speed_noise_m_s", s.ugv_speed_noise_m_s)?,
            wind_time: non_negative("simulation.wind_estimate_time_s", s.wind_estimate_time_s)?,
            wind_bias: bias,
        };
        let ugv = UgvResponse {
            lag: non_negative("simulation.ugv_lag_s", s.ugv_lag_s)?,
            noise: non_negative("simulation.ugv_accel_noise_m_s2", s.ugv_accel_noise_m_s2)?,
            noise_time: non_negative(
                "simulation.ugv_accel_noise_time_s",
                s.ugv_accel_noise_time_s,
            )?,
            faults,
        };
        let onboard = onboard.loop_settings(touchdown);
        onboard.validate(scenario.dt).map_err(Error::from_core)?;
        Ok(FlightSettings {
            seed: s.seed,
            step,
            wind: WindSettings {
                mean: scenario.wind,
                shear,
                w20,
                gusts,
            },
            sensors,
            ugv,
            onboard,
            threads,
        })
    }
}

impl OnboardSection {
    /// The onboard loop's settings (checked by [`LoopSettings::validate`]).
    pub fn loop_settings(&self, t: &TouchdownSection) -> LoopSettings {
        let s = self;
        LoopSettings {
            control_rate: s.control_rate_hz,
            replanning: match s.replan {
                ReplanKind::RealTime => Replanning::RealTime {
                    iterations: s.replan_steps,
                },
                ReplanKind::Full => Replanning::Full,
                ReplanKind::Off => Replanning::Off,
            },
            replan_period: s.replan_period_s,
            deadline: s.replan_deadline_s.unwrap_or(f64::INFINITY),
            decision_height: s.decision_height_m,
            commit_height: s.commit_height_m,
            max_failed_replans: s.max_failed_replans,
            max_relative_decrement: s.max_relative_decrement,
            touchdown: Touchdown {
                e_x: t.e_x_m,
                e_y: t.e_y_m,
                e_v: t.e_v_m_s,
                e_chi: t.e_chi_deg * DEG,
                sink_rate: t.sink_rate_m_s,
            },
            go_around: GoAround {
                safe_height: s.safe_height_m,
                climb_angle: s.climb_angle_deg * DEG,
                airspeed: s.go_around_airspeed_m_s,
                load_factor_max: s.go_around_load_factor_max,
                ..GoAround::default()
            },
        }
    }
}

/// The default `[onboard] final_speed_margin_m_s` \[m/s\]: it takes the
/// reference scenarios' `v_f` of 1.15 `airspeed_min` (13.8 m/s) to 1.3
/// (15.6 m/s), the approach speed over the stall that pilots fly before
/// they add a gust increment (docs/campaign.md, "An approach speed margin").
pub const FINAL_SPEED_MARGIN: f64 = 1.8;

impl OnboardSection {
    /// `scenario` as the loop plans it: the position weight on `e_x`,
    /// `e_y` (ten times that at the end), the regulator's weights and the
    /// touchdown speed `v_f + final_speed_margin_m_s`, every one checked
    /// by the core.
    pub fn plan_scenario(&self, scenario: &Scenario) -> Result<Scenario, Error> {
        let w = self.position_weight;
        if !(w.is_finite() && w > 0.0) {
            return Err(Error::input(
                "onboard.position_weight",
                w,
                "a finite number > 0",
            ));
        }
        let margin = non_negative(
            "onboard.final_speed_margin_m_s",
            self.final_speed_margin_m_s,
        )?;
        let mut sc = *scenario;
        sc.v_f += margin;
        use rdv_core::model::state::{EX, EY};
        for i in [EX, EY] {
            sc.weights.q[i] = w;
            sc.weights.p1[i] = 10.0 * w;
        }
        sc.weights.q_reg = self.q_reg;
        sc.weights.r_reg = self.r_reg;
        sc.weights.p_reg = self.p_reg;
        rdv_core::validate::scenario(&sc, 0.5).map_err(|e| {
            let e = Error::from_core(e);
            match e {
                Error::Input {
                    field,
                    value,
                    allowed,
                } => Error::Input {
                    field: field.replace("weights.", "onboard."),
                    value,
                    allowed,
                },
                other => other,
            }
        })?;
        Ok(sc)
    }

    /// [`Self::plan_scenario`] of `scenario` (named `name`), refused with
    /// its reasons if it fails the feasibility pre-check at `k_aggr` and
    /// `precheck` asks for it; a reason that names `v_f` adds that the
    /// loop's is the file's plus the margin, a value not in the file.
    pub fn checked_plan_scenario(
        &self,
        scenario: &Scenario,
        name: &str,
        k_aggr: f64,
        precheck: Precheck,
    ) -> Result<Scenario, Error> {
        let planned = self.plan_scenario(scenario)?;
        if precheck == Precheck::Skip {
            return Ok(planned);
        }
        let assessment = assess(&planned, k_aggr);
        let margin = self.final_speed_margin_m_s;
        let touchdown_fails = assessment
            .failures()
            .any(|c| c.kind == CheckKind::FinalAirspeed);
        refuse_failed(&planned, name, k_aggr, &assessment).map_err(|e| match e {
            Error::Infeasible {
                scenario: file,
                k_aggr,
                mut reasons,
            } if margin > 0.0 && touchdown_fails => {
                reasons.push(format!(
                    "the loop's plans touch down at manoeuvre.final_speed_m_s ({} m/s in the file) plus [onboard] final_speed_margin_m_s ({margin} m/s): lower either",
                    scenario.v_f
                ));
                Error::Infeasible {
                    scenario: file,
                    k_aggr,
                    reasons,
                }
            }
            other => other,
        })?;
        Ok(planned)
    }
}
