//! Reading an MCAP log written by rdv back into the records it was written
//! from, and the problem and trajectory it holds.

use crate::error::Error;
use crate::files::read_bytes;
use crate::nlp::Trajectory;
use crate::overrides::{check_kaggr, Caller, Overrides};
use crate::record::StateRecord;
use crate::scenario_file::ScenarioFile;
use crate::solve::build_problem;
use crate::summary::Summary;
use rdv_core::model::{NU, NX};
use rdv_core::problem::Problem;
use rdv_core::pronto::IterationRecord;
use std::collections::BTreeMap;
use std::path::Path;

/// What a log holds, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct LogContents {
    /// Message count per topic.
    pub counts: BTreeMap<String, usize>,
    /// Schema name per topic.
    pub schemas: BTreeMap<String, String>,
    /// The `/rdv/state` records, in order.
    pub states: Vec<StateRecord>,
    /// The `/rdv/solver` records, in order.
    pub iterations: Vec<IterationRecord>,
    /// The run summary (metadata `rdv.run`).
    pub summary: Summary,
    /// The attached scenario file.
    pub scenario_text: String,
}

impl LogContents {
    /// Knot times \[s\].
    pub fn t(&self) -> Vec<f64> {
        self.states.iter().map(|r| r.t).collect()
    }

    /// States.
    pub fn x(&self) -> Vec<[f64; NX]> {
        self.states.iter().map(StateRecord::x).collect()
    }

    /// Inputs.
    pub fn u(&self) -> Vec<[f64; NU]> {
        self.states.iter().map(StateRecord::u).collect()
    }
}

/// Reads and verifies an MCAP log written by rdv.
pub fn read_mcap(path: &Path) -> Result<LogContents, Error> {
    let bytes = read_bytes(path)?;
    let bad =
        |m: String| Error::Usage(format!("{}: not a valid rdv MCAP log: {m}", path.display()));
    let mut counts = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    let mut states = Vec::new();
    let mut iterations = Vec::new();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))?;
    for msg in stream {
        let msg = msg.map_err(|e| bad(e.to_string()))?;
        let topic = msg.channel.topic.clone();
        *counts.entry(topic.clone()).or_insert(0) += 1;
        if let Some(s) = &msg.channel.schema {
            schemas.insert(topic.clone(), s.name.clone());
        }
        let what = |e: serde_json::Error| bad(format!("{topic} message: {e}"));
        match topic.as_str() {
            "/rdv/state" => states.push(serde_json::from_slice(&msg.data).map_err(what)?),
            "/rdv/solver" => iterations.push(serde_json::from_slice(&msg.data).map_err(what)?),
            _ => {}
        }
    }
    let summary_section = mcap::Summary::read(&bytes)
        .map_err(|e| bad(e.to_string()))?
        .ok_or_else(|| bad("no summary section".into()))?;
    let mut summary = None;
    for idx in &summary_section.metadata_indexes {
        let md = mcap::read::metadata(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        if let (true, Some(s)) = (md.name == "rdv.run", md.metadata.get("summary")) {
            let parsed = serde_json::from_str(s).map_err(|e| bad(format!("run summary: {e}")))?;
            summary = Some(parsed);
        }
    }
    let mut scenario_text = String::new();
    for idx in &summary_section.attachment_indexes {
        let a = mcap::read::attachment(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        if a.name == "scenario.toml" {
            scenario_text = String::from_utf8_lossy(&a.data).into_owned();
        }
    }
    Ok(LogContents {
        counts,
        schemas,
        states,
        iterations,
        summary: summary.ok_or_else(|| bad("no rdv.run summary".into()))?,
        scenario_text,
    })
}

/// The problem a log (read from `path`) was solved for, rebuilt from its
/// attached scenario, `kaggr` and `dt`, and the trajectory it holds.
pub fn logged_trajectory(path: &Path, log: &LogContents) -> Result<(Problem, Trajectory), Error> {
    let bad = |m: String| Error::Usage(format!("{}: {m}", path.display()));
    let file = ScenarioFile::parse(
        &log.scenario_text,
        &format!("{} (attachment)", path.display()),
    )?;
    let overrides = Overrides {
        dt: Some(log.summary.dt_s),
        ..Overrides::default()
    };
    let kaggr = check_kaggr(log.summary.kaggr, Caller::Log)?;
    let (_, problem, _) = build_problem(&file, kaggr, &overrides, Caller::Log)?;
    let (x, u) = (log.x(), log.u());
    if x.len() != problem.knots() {
        return Err(bad(format!(
            "the log has {} knots, its problem {}",
            x.len(),
            problem.knots()
        )));
    }
    Ok((problem, Trajectory::from_arrays(&x, &u)))
}
