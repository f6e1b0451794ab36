//! `rdv inspect`: read and verify a log (a solve's or a simulation's),
//! print a verdict, its summary and channels, and optionally write its
//! scenario out.

use crate::args::InspectArgs;
use rdv_cli::error::Error;
use rdv_cli::files::{check_distinct, check_writable, write_atomic};
use rdv_cli::log::read_mcap;
use rdv_cli::log::sim::SIMULATION_ATTACHMENT;
use rdv_cli::log::sim_read::{log_kind, read_sim_mcap, LogKind};
use rdv_cli::text::{count, summary_text, Detail};
use std::collections::BTreeMap;
use std::process::ExitCode;

/// What a log holds, for printing.
struct Inspected {
    kind: &'static str,
    /// The stored summary in words (a solve's), or empty.
    text: String,
    summary: serde_json::Value,
    counts: BTreeMap<String, usize>,
    schemas: BTreeMap<String, String>,
    attachments: Vec<(&'static str, usize)>,
    scenario: String,
}

/// Runs `rdv inspect`.
pub fn run(a: InspectArgs) -> Result<ExitCode, Error> {
    if let Some(out) = &a.scenario_out {
        check_writable(out)?;
        check_distinct(&[("the log", &a.file)], &[("--scenario-out", out)])?;
    }
    let log = match log_kind(&a.file)? {
        LogKind::Solve => {
            let log = read_mcap(&a.file)?;
            Inspected {
                kind: "a solve's log",
                text: summary_text(&log.summary, Detail::Plain),
                summary: log.summary.to_value(),
                attachments: vec![("scenario.toml", log.scenario_text.len())],
                counts: log.counts,
                schemas: log.schemas,
                scenario: log.scenario_text,
            }
        }
        LogKind::Simulation => {
            let log = read_sim_mcap(&a.file)?;
            Inspected {
                kind: "a simulated flight's log",
                text: String::new(),
                summary: log.summary.to_value(),
                attachments: vec![
                    ("scenario.toml", log.scenario_text.len()),
                    (SIMULATION_ATTACHMENT, log.scenario_in_effect.len()),
                ],
                counts: log.counts,
                schemas: log.schemas,
                scenario: log.scenario_in_effect,
            }
        }
    };
    print_log(&a, &log)?;
    if let Some(out) = &a.scenario_out {
        write_atomic(out, log.scenario.as_bytes())?;
        outln!("scenario   written to {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn print_log(a: &InspectArgs, log: &Inspected) -> Result<(), Error> {
    let messages: usize = log.counts.values().sum();
    outln!(
        "verdict    valid: {} written by rdv ({} on {}, {} attached)",
        log.kind,
        count(messages, "message"),
        count(log.counts.len(), "channel"),
        count(log.attachments.len(), "file")
    );
    outln!("file       {}", a.file.display());
    out!("{}", log.text);
    outln!("channels");
    for (topic, n) in &log.counts {
        let schema = log.schemas.get(topic).map(String::as_str).unwrap_or("-");
        outln!("  {topic:14} {schema:24} {}", count(*n, "message"));
    }
    for (name, len) in &log.attachments {
        outln!("attachment {name}: {}", count(*len, "byte"));
    }
    outln!(
        "summary    as stored (wall-clock times and threads are not: the same inputs give the same file)"
    );
    outln!(
        "{}",
        serde_json::to_string_pretty(&log.summary).unwrap_or_default()
    );
    Ok(())
}
