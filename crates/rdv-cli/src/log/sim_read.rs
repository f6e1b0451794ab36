//! Reading a simulation's MCAP log back ([`read_sim_mcap`]), and telling a
//! simulation's log from a solve's ([`log_kind`]).

use super::sim::SIMULATION_ATTACHMENT;
use crate::error::Error;
use crate::files::read_bytes;
use crate::sim::summary::SimSummary;
use std::collections::BTreeMap;
use std::path::Path;

/// What an rdv log holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogKind {
    /// A solve (`rdv solve`: metadata `rdv.run`).
    Solve,
    /// A simulated flight (`rdv simulate`: metadata `rdv.simulate`).
    Simulation,
}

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

/// The summary section of the MCAP bytes read from `path`, or the error
/// naming the file.
fn summary_section(path: &Path, bytes: &[u8]) -> Result<mcap::Summary, Error> {
    let bad =
        |m: String| Error::Usage(format!("{}: not a valid rdv MCAP log: {m}", path.display()));
    mcap::Summary::read(bytes)
        .map_err(|e| bad(e.to_string()))?
        .ok_or_else(|| bad("no summary section".into()))
}

/// Whether the log at `path` is a solve's or a simulation's.
pub fn log_kind(path: &Path) -> Result<LogKind, Error> {
    let bytes = read_bytes(path)?;
    let section = summary_section(path, &bytes)?;
    for idx in &section.metadata_indexes {
        match idx.name.as_str() {
            "rdv.run" => return Ok(LogKind::Solve),
            "rdv.simulate" => return Ok(LogKind::Simulation),
            _ => {}
        }
    }
    Err(Error::Usage(format!(
        "{}: not a valid rdv MCAP log: no rdv.run or rdv.simulate metadata",
        path.display()
    )))
}

/// Reads and checks a simulation's log: every message parsed as MCAP, the
/// summary, both attachments.
pub fn read_sim_mcap(path: &Path) -> Result<SimLogContents, Error> {
    let bytes = read_bytes(path)?;
    let bad = |m: String| {
        Error::Usage(format!(
            "{}: not a valid rdv simulation log: {m}",
            path.display()
        ))
    };
    let mut counts = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))?;
    for msg in stream {
        let msg = msg.map_err(|e| bad(e.to_string()))?;
        let topic = msg.channel.topic.clone();
        serde_json::from_slice::<serde_json::Value>(&msg.data)
            .map_err(|e| bad(format!("{topic} message: {e}")))?;
        *counts.entry(topic.clone()).or_insert(0) += 1;
        if let Some(s) = &msg.channel.schema {
            schemas.insert(topic, s.name.clone());
        }
    }
    let section = summary_section(path, &bytes)?;
    let mut summary = None;
    for idx in &section.metadata_indexes {
        let md = mcap::read::metadata(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        if let (true, Some(s)) = (md.name == "rdv.simulate", md.metadata.get("summary")) {
            summary = Some(serde_json::from_str(s).map_err(|e| bad(format!("summary: {e}")))?);
        }
    }
    let (mut scenario_text, mut scenario_in_effect) = (None, None);
    for idx in &section.attachment_indexes {
        let a = mcap::read::attachment(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        let text = String::from_utf8(a.data.into_owned())
            .map_err(|_| bad(format!("attachment {} is not UTF-8", a.name)))?;
        match a.name.as_str() {
            "scenario.toml" => scenario_text = Some(text),
            n if n == SIMULATION_ATTACHMENT => scenario_in_effect = Some(text),
            _ => {}
        }
    }
    let missing = |what: &str| bad(format!("no {what}"));
    Ok(SimLogContents {
        counts,
        schemas,
        summary: summary.ok_or_else(|| missing("rdv.simulate summary"))?,
        scenario_text: scenario_text.ok_or_else(|| missing("scenario.toml attachment"))?,
        scenario_in_effect: scenario_in_effect
            .ok_or_else(|| missing("simulation.toml attachment"))?,
    })
}
