//! Reading an MCAP log written by rdv back into the records it was written
//! from, and the problem and trajectory it holds.

use super::container::Container;
use super::open::{open, Log};
use crate::error::Error;
use crate::nlp::Trajectory;
use crate::overrides::{check_kaggr, Caller, Overrides};
use crate::record::StateRecord;
use crate::scenario_file::ScenarioFile;
use crate::solve::build_problem;
use crate::summary::Summary;
use crate::text::count;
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

/// Reads and verifies a solve's MCAP log (see [`open`]
/// for what is checked).
pub fn read_mcap(path: &Path) -> Result<LogContents, Error> {
    match open(path)? {
        Log::Solve(log) => Ok(*log),
        Log::Simulation(_) => Err(Error::Usage(format!(
            "{}: a simulated flight's log, not a solve's (rdv inspect reads every kind)",
            path.display()
        ))),
        Log::Companion(_) => Err(Error::Usage(format!(
            "{}: a companion's log, not a solve's (rdv inspect reads every kind)",
            path.display()
        ))),
    }
}

/// The first knot whose values are not all finite.
fn first_non_finite(states: &[StateRecord]) -> Option<&StateRecord> {
    states
        .iter()
        .find(|r| !(r.x().iter().chain(r.u().iter()).all(|v| v.is_finite()) && r.t.is_finite()))
}

/// A solve's log from its checked container: the run summary and the
/// scenario present and parseable, one state record and two transforms
/// per knot of the summary, one solver record per iteration, and every
/// state finite unless the summary says the solve did not converge. The
/// error names the first defect.
pub fn solve_log(c: &Container) -> Result<LogContents, String> {
    let text = c
        .metadata("rdv.run")
        .and_then(|m| m.get("summary"))
        .ok_or("no run summary (metadata rdv.run)")?;
    let summary: Summary =
        serde_json::from_str(text).map_err(|e| format!("the run summary: {e}"))?;
    let scenario_text = attached_scenario(c, "scenario.toml")?;
    let mut states = Vec::new();
    for (i, m) in c.on("/rdv/state").enumerate() {
        let r =
            serde_json::from_slice(&m.data).map_err(|e| format!("/rdv/state message {i}: {e}"))?;
        states.push(r);
    }
    let mut iterations: Vec<IterationRecord> = Vec::new();
    for (i, m) in c.on("/rdv/solver").enumerate() {
        let r =
            serde_json::from_slice(&m.data).map_err(|e| format!("/rdv/solver message {i}: {e}"))?;
        iterations.push(r);
    }
    let counts = c.counts();
    let expected = [
        ("/rdv/state", summary.knots, "one per knot"),
        ("/tf/uav", summary.knots, "one per knot"),
        ("/tf/ugv", summary.knots, "one per knot"),
        ("/rdv/solver", summary.iterations, "one per iteration"),
        ("/scene", 1, "one scene"),
    ];
    check_counts(&counts, &expected, "the run summary")?;
    if let (Some(r), true) = (first_non_finite(&states), summary.converged) {
        return Err(format!(
            "the knot at t = {} s has a non-finite value, but the run summary says converged",
            r.t
        ));
    }
    Ok(LogContents {
        counts,
        schemas: c.schemas.clone(),
        states,
        iterations,
        summary,
        scenario_text,
    })
}

/// Checks each topic's message count against what `whose` (a summary)
/// calls for: `(topic, count, why)`.
pub(super) fn check_counts(
    counts: &BTreeMap<String, usize>,
    expected: &[(&str, usize, &str)],
    whose: &str,
) -> Result<(), String> {
    for &(topic, n, why) in expected {
        let found = counts.get(topic).copied().unwrap_or(0);
        if found != n {
            return Err(format!(
                "{} on {topic}, where {whose} calls for {n} ({why})",
                count(found, "message")
            ));
        }
    }
    Ok(())
}

/// The attachment `name` of a log: present, UTF-8, and a scenario file
/// that parses.
pub(super) fn attached_scenario(c: &Container, name: &str) -> Result<String, String> {
    let bytes = c
        .attachment(name)
        .ok_or_else(|| format!("no {name} attachment"))?;
    let text =
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("attachment {name} is not UTF-8"))?;
    ScenarioFile::parse(&text, &format!("attachment {name}")).map_err(|e| e.to_string())?;
    Ok(text)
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
