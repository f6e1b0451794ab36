//! Reading a simulation's MCAP log back ([`read_sim_mcap`], [`sim_log`]).

use super::container::Container;
use super::open::{open, Log};
use super::read::{attached_scenario, check_counts};
use super::sim::SIMULATION_ATTACHMENT;
use crate::error::Error;
use crate::sim::summary::SimSummary;
use std::collections::BTreeMap;
use std::path::Path;

/// A simulation log's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct SimLogContents {
    /// Message count per topic.
    pub counts: BTreeMap<String, usize>,
    /// Schema name per topic.
    pub schemas: BTreeMap<String, String>,
    /// The summary (metadata `rdv.simulate`).
    pub summary: SimSummary,
    /// The scenario file as given (attachment `scenario.toml`).
    pub scenario_text: String,
    /// The scenario in effect (attachment `simulation.toml`).
    pub scenario_in_effect: String,
}

/// Reads and verifies a simulation's MCAP log (see
/// [`open`] for what is checked).
pub fn read_sim_mcap(path: &Path) -> Result<SimLogContents, Error> {
    match open(path)? {
        Log::Simulation(log) => Ok(*log),
        Log::Solve(_) => Err(Error::Usage(format!(
            "{}: a solve's log, not a simulated flight's (rdv inspect reads every kind)",
            path.display()
        ))),
        Log::Companion(_) => Err(Error::Usage(format!(
            "{}: a companion's log, not a simulated flight's (rdv inspect reads every kind)",
            path.display()
        ))),
    }
}

/// The per-step topics of a simulation log: one message each per sample.
const PER_SAMPLE: [&str; 4] = ["/sim/state", "/sim/tf/uav", "/sim/tf/ugv", "/sim/wind"];

/// A simulation's log from its checked container: the summary and both
/// scenario attachments present and parseable, every message JSON, one
/// message per sample on each per-step topic, one `/replan` message per
/// replan of the summary, and no null (non-finite) truth state in a
/// flight the summary says landed. The error names the first defect.
pub fn sim_log(c: &Container) -> Result<SimLogContents, String> {
    let text = c
        .metadata("rdv.simulate")
        .and_then(|m| m.get("summary"))
        .ok_or("no simulation summary (metadata rdv.simulate)")?;
    let summary: SimSummary =
        serde_json::from_str(text).map_err(|e| format!("the simulation summary: {e}"))?;
    let scenario_text = attached_scenario(c, "scenario.toml")?;
    let scenario_in_effect = attached_scenario(c, SIMULATION_ATTACHMENT)?;
    let mut first_null = None;
    for (i, m) in c.messages.iter().enumerate() {
        let v: serde_json::Value =
            serde_json::from_slice(&m.data).map_err(|e| format!("{} message {i}: {e}", m.topic))?;
        let null = v
            .as_object()
            .is_some_and(|o| o.values().any(serde_json::Value::is_null));
        if m.topic == "/sim/state" && null && first_null.is_none() {
            first_null = Some(m.log_time);
        }
    }
    let counts = c.counts();
    let samples = counts.get(PER_SAMPLE[0]).copied().unwrap_or(0);
    if samples == 0 {
        return Err(format!(
            "no messages on {}: a flight has at least one sample",
            PER_SAMPLE[0]
        ));
    }
    let mut expected: Vec<(&str, usize, &str)> = PER_SAMPLE
        .iter()
        .map(|t| (*t, samples, "one per sample of /sim/state"))
        .collect();
    expected.push(("/replan", summary.replans.count, "one per replan"));
    check_counts(&counts, &expected, "the simulation summary")?;
    if let (Some(t), true) = (first_null, summary.outcome == "landed") {
        return Err(format!(
            "the truth state at t = {} s is not finite, but the summary says landed",
            t as f64 * 1e-9
        ));
    }
    Ok(SimLogContents {
        counts,
        schemas: c.schemas.clone(),
        summary,
        scenario_text,
        scenario_in_effect,
    })
}
