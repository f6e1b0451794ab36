//! What the companion flies ([`Mission`]): the scenario file's vehicles,
//! limits, descent and weights, its `[onboard]` loop, and at engagement
//! ([`Mission::engage`]) the problem from the measured state: the path
//! placed at the UGV (docs/companion.md, "Frames"), the UAV where it is,
//! the UGV at its speed, the measured wind.

use super::frame::Placement;
use super::telemetry::Telemetry;
use crate::error::Error;
use crate::overrides::{check_kaggr, Caller};
use crate::scenario_file::ScenarioFile;
use crate::sim::SimOverrides;
use rdv_core::model::UavState;
use rdv_core::onboard::LoopSettings;
use rdv_core::problem::Problem;
use rdv_core::pronto::Settings;
use rdv_core::scenario::Scenario;
use rdv_core::wind::Wind;

/// The scenario and the loop the companion flies.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    /// The scenario with the loop's plan weights.
    pub scenario: Scenario,
    /// Aggressiveness index.
    pub k_aggr: f64,
    /// The solver's settings.
    pub solver: Settings,
    /// The onboard loop's settings.
    pub onboard: LoopSettings,
    /// The scenario file's text (attached to the log).
    pub scenario_text: String,
}

/// Why the companion cannot engage yet.
#[derive(Clone, Debug, PartialEq)]
pub enum NotYet {
    /// A vehicle's telemetry is missing or not yet fresh for the span.
    Telemetry(&'static str),
    /// The UAV is outside the envelope (what, in a few words).
    Envelope(String),
}

impl NotYet {
    /// A few words for the `STATUSTEXT`.
    pub fn text(&self) -> String {
        match self {
            NotYet::Telemetry(v) => format!("{v} telemetry"),
            NotYet::Envelope(what) => what.clone(),
        }
    }
}

impl Mission {
    /// The mission of `file` (text `text`) at `k_aggr` with the replan
    /// overrides `overrides`; the replan deadline defaults to the replan
    /// period, so a replan never outlasts its slot.
    pub fn new(
        file: &ScenarioFile,
        text: &str,
        k_aggr: f64,
        overrides: &SimOverrides,
    ) -> Result<Self, Error> {
        let k = check_kaggr(k_aggr, Caller::CommandLine)?;
        let section = file.simulation.clone().unwrap_or_default();
        let onboard = overrides.apply_onboard(file.onboard.clone().unwrap_or_default());
        let touchdown = file.touchdown.clone().unwrap_or_default();
        let (core, solver) = file.to_core()?;
        let scenario = onboard.checked_plan_scenario(&core, &file.name, k, overrides.precheck)?;
        let mut loop_settings = section.to_flight(&core, &onboard, &touchdown, 1)?.onboard;
        if !loop_settings.deadline.is_finite() {
            loop_settings.deadline = loop_settings.replan_period;
        }
        // the scenario as given must plan: its errors name the key now
        Problem::new(&scenario, k).map_err(Error::from_core)?;
        Ok(Self {
            scenario,
            k_aggr: k,
            solver,
            onboard: loop_settings,
            scenario_text: text.to_string(),
        })
    }

    /// The problem from the telemetry now, and where its frame sits; or
    /// what is missing. `fresh` tells whether each vehicle's telemetry has
    /// been fresh for the engagement span.
    pub fn engage(
        &self,
        telemetry: &Telemetry,
        fresh: (bool, bool),
    ) -> Result<(Problem, Placement), NotYet> {
        if !fresh.0 {
            return Err(NotYet::Telemetry("UAV"));
        }
        if !fresh.1 {
            return Err(NotYet::Telemetry("UGV"));
        }
        let uav = telemetry.uav_state().ok_or(NotYet::Telemetry("UAV"))?;
        let ugv = telemetry
            .ugv
            .position
            .ok_or(NotYet::Telemetry("UGV"))?
            .value;
        let course = telemetry.ugv_course().ok_or(NotYet::Telemetry("UGV"))?;
        let s = &self.scenario;
        let start = s.path.position(0.0);
        let placement = Placement::new(
            start,
            s.path.heading_at(0.0),
            [ugv.position[0], ugv.position[1]],
            course,
        );
        let wind = telemetry.wind_in(&placement).unwrap_or(s.wind);
        let local_velocity = telemetry
            .uav
            .position
            .map_or([0.0; 3], |p| p.value.velocity);
        let v = placement.vector_to_plan(&local_velocity);
        let uav0 = UavState {
            position: placement.point_to_plan(&uav.position),
            course: libm::atan2(v[1], v[0]),
            ..uav
        };
        self.check_envelope(&uav0, &wind)?;
        let ugv_speed = libm::hypot(ugv.velocity[0], ugv.velocity[1]);
        let engaged = Scenario {
            uav0,
            ugv_speed0: ugv_speed,
            wind,
            ..*s
        };
        let problem = Problem::new(&engaged, self.k_aggr)
            .map_err(|e| NotYet::Envelope(format!("{} = {:.3} out of range", e.field, e.value)))?;
        Ok((problem, placement))
    }

    /// The envelope (docs/companion.md, "Engagement"): airspeed within the
    /// limits, height within half and one and a half times the scenario's
    /// start height.
    fn check_envelope(&self, uav: &UavState, wind: &Wind) -> Result<(), NotYet> {
        let s = &self.scenario;
        let v = super::setpoint::velocity(uav);
        let air = libm::sqrt(
            (v[0] - wind.north).powi(2) + (v[1] - wind.east).powi(2) + (v[2] - wind.down).powi(2),
        );
        let l = &s.limits;
        if !(air >= l.airspeed_min && air <= l.airspeed_max) {
            return Err(NotYet::Envelope(format!(
                "airspeed {air:.1} not in {:.0}..{:.0} m/s",
                l.airspeed_min, l.airspeed_max
            )));
        }
        let h0 = -s.uav0.position[2];
        let h = -uav.position[2];
        if !(h >= 0.5 * h0 && h <= 1.5 * h0) {
            return Err(NotYet::Envelope(format!(
                "height {h:.1} not in {:.0}..{:.0} m",
                0.5 * h0,
                1.5 * h0
            )));
        }
        Ok(())
    }
}
