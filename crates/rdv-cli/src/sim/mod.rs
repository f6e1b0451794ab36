//! The closed-loop simulator (model.md §10, solver.md §8): the plan flown by
//! rdv-core's onboard loop against a truth model in turbulence, shear and
//! gusts, seen through noisy sensors, with a UGV that does not hold its
//! command exactly. Deterministic: the same scenario, settings and seed
//! give the same bits (the replans' wall-clock times aside, and the
//! deadline when one is set, which reads the clock).
//!
//! [`config`] (the scenario file's `[simulation]` and `[touchdown]`) ->
//! [`dryden`], [`wind`], [`truth`], [`sensors`] -> [`flight`] (one flight)
//! -> [`summary`].

pub mod config;
pub mod dryden;
pub mod flight;
pub mod sensors;
pub mod summary;
pub mod truth;
pub mod vehicles;
pub mod wind;

use crate::error::Error;
use crate::overrides::{check_kaggr, check_threads, Caller, Precheck};
use crate::scenario_file::ScenarioFile;
use config::{Level, OnboardSection, ReplanKind, ShearKind, SimulationSection, TouchdownSection};
use flight::{fly, Flight};
use rdv_core::problem::Problem;

/// What a caller changes of the scenario's `[simulation]` section.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimOverrides {
    /// The turbulence level.
    pub turbulence: Option<Level>,
    /// `W20` \[m/s\] (instead of the level's).
    pub w20: Option<f64>,
    /// The shear.
    pub shear: Option<ShearKind>,
    /// The seed.
    pub seed: Option<u64>,
    /// How the loop replans.
    pub replan: Option<ReplanKind>,
    /// Newton steps of a real-time replan.
    pub replan_steps: Option<usize>,
    /// The replan period \[s\].
    pub replan_period: Option<f64>,
    /// The replan deadline \[s\].
    pub replan_deadline: Option<f64>,
    /// Solver threads (0: one per core; the result does not depend on it).
    pub threads: Option<usize>,
    /// Whether the loop's plan scenario is first pre-checked (a campaign
    /// episode and its replay skip it: a plan that fails is a safe abort).
    pub precheck: Precheck,
}

impl SimOverrides {
    /// Checks the overrides that are not checked with the scenario's
    /// sections (which name the `[simulation]`/`[onboard]` key), naming the
    /// parameter in `caller`'s terms.
    pub fn check(&self, caller: Caller) -> Result<(), Error> {
        if let Some(w) = self.w20 {
            if !(w.is_finite() && w >= 0.0) {
                let name = match caller {
                    Caller::CommandLine => "--w20",
                    Caller::Python | Caller::Log => "w20",
                };
                return Err(Error::input(name, w, "a finite number >= 0 [m/s]"));
            }
        }
        Ok(())
    }

    /// The onboard section with these overrides applied.
    pub fn apply_onboard(&self, mut onboard: OnboardSection) -> OnboardSection {
        if let Some(r) = self.replan {
            onboard.replan = r;
        }
        if let Some(n) = self.replan_steps {
            onboard.replan_steps = n;
        }
        if let Some(p) = self.replan_period {
            onboard.replan_period_s = p;
        }
        if let Some(d) = self.replan_deadline {
            onboard.replan_deadline_s = Some(d);
        }
        onboard
    }

    /// `section` with these overrides applied.
    pub fn apply(&self, mut section: SimulationSection) -> SimulationSection {
        if let Some(l) = self.turbulence {
            section.turbulence = l;
            section.w20_m_s = None;
        }
        if let Some(w) = self.w20 {
            section.w20_m_s = Some(w);
        }
        if let Some(s) = self.shear {
            section.shear = s;
        }
        if let Some(s) = self.seed {
            section.seed = s;
        }
        section
    }
}

/// A simulated flight with what it was made from.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    /// The scenario file.
    pub scenario: ScenarioFile,
    /// Its text (attached to logs).
    pub scenario_text: String,
    /// Aggressiveness index.
    pub k_aggr: f64,
    /// The `[simulation]` section in effect (overrides applied).
    pub section: SimulationSection,
    /// The `[onboard]` section in effect (overrides applied).
    pub onboard: OnboardSection,
    /// The `[touchdown]` section in effect.
    pub touchdown: TouchdownSection,
    /// The flight.
    pub flight: Flight,
    /// Wall-clock time of the whole simulation \[s\].
    pub wall_time: f64,
}

impl Simulation {
    /// The scenario file in effect, as TOML: the given file with the
    /// `[simulation]`, `[onboard]` and `[touchdown]` sections this flight
    /// used (overrides applied, every key written), headed by the command
    /// that flies the same flight again from it.
    pub fn scenario_in_effect(&self) -> Result<String, Error> {
        let mut f = self.scenario.clone();
        f.simulation = Some(self.section.clone());
        f.onboard = Some(self.onboard.clone());
        f.touchdown = Some(self.touchdown.clone());
        let body = toml::to_string(&f).map_err(|e| Error::Internal(e.to_string()))?;
        Ok(format!(
            "# the scenario of an rdv simulate run, with every setting in effect:\n\
             # rdv simulate --scenario THIS_FILE --kaggr {}\n{body}",
            self.k_aggr
        ))
    }
}

/// Simulates `file` (whose text is `text`) at `k_aggr` with `overrides`
/// of its `[simulation]` section; errors name the parameter in `caller`'s
/// terms or the key.
pub fn simulate(
    file: &ScenarioFile,
    text: &str,
    k_aggr: f64,
    overrides: &SimOverrides,
    caller: Caller,
) -> Result<Simulation, Error> {
    let start = std::time::Instant::now();
    let k = check_kaggr(k_aggr, caller)?;
    overrides.check(caller)?;
    let threads = match overrides.threads {
        Some(t) => check_threads(i64::try_from(t).unwrap_or(i64::MAX), caller)?,
        None => 1,
    };
    let section = overrides.apply(file.simulation.clone().unwrap_or_default());
    let onboard = overrides.apply_onboard(file.onboard.clone().unwrap_or_default());
    let touchdown = file.touchdown.clone().unwrap_or_default();
    let (core, settings) = file.to_core()?;
    let planned = onboard.checked_plan_scenario(&core, &file.name, k, overrides.precheck)?;
    let problem = Problem::new(&planned, k).map_err(Error::from_core)?;
    let flight_settings = section.to_flight(&core, &onboard, &touchdown, threads)?;
    let flight = fly(&problem, &settings, &flight_settings)?;
    Ok(Simulation {
        scenario: file.clone(),
        scenario_text: text.to_string(),
        k_aggr: k,
        section,
        onboard,
        touchdown,
        flight,
        wall_time: start.elapsed().as_secs_f64(),
    })
}
