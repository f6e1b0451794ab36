//! `rdv inspect`: read and verify a log (a solve's, a simulation's or a
//! companion's),
//! print a verdict, its summary and channels, and optionally write its
//! scenario out.

use rdv_cli::args::InspectArgs;
use rdv_cli::error::Error;
use rdv_cli::files::{check_distinct, check_writable, write_atomic};
use rdv_cli::log::sim::SIMULATION_ATTACHMENT;
use rdv_cli::log::{open, Log};
use rdv_cli::text::{count, summary_text, Detail};
use std::collections::BTreeMap;
use std::process::ExitCode;

/// The kind's name of a companion's log.
const COMPANION_KIND: &str = "a companion flight's log";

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
    if let Some(limit) = a.max_log_bytes {
        rdv_cli::files::set_log_limit(limit);
    }
    if let Some(out) = &a.scenario_out {
        check_writable(out)?;
        check_distinct(&[("the log", &a.file)], &[("--scenario-out", out)])?;
    }
    let log = match open(&a.file)? {
        Log::Solve(log) => Inspected {
            kind: "a solve's log",
            text: summary_text(&log.summary, Detail::Plain),
            summary: log.summary.to_value(),
            attachments: vec![("scenario.toml", log.scenario_text.len())],
            counts: log.counts,
            schemas: log.schemas,
            scenario: log.scenario_text,
        },
        Log::Simulation(log) => Inspected {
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
        },
        Log::Companion(log) => Inspected {
            kind: COMPANION_KIND,
            text: String::new(),
            summary: log.summary,
            attachments: vec![("scenario.toml", log.scenario_text.len())],
            counts: log.counts,
            schemas: log.schemas,
            scenario: log.scenario_text,
        },
    };
    if a.verify {
        print_verified(&a, &log)?;
    } else {
        print_log(&a, &log)?;
    }
    if let Some(out) = &a.scenario_out {
        write_atomic(out, log.scenario.as_bytes())?;
        outln!("scenario   written to {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The verdict line: what the log is and what it holds.
fn verdict(a: &InspectArgs, log: &Inspected) -> Result<(), Error> {
    let messages: usize = log.counts.values().sum();
    outln!(
        "verdict    valid: {} written by rdv ({} on {}, {} attached)",
        log.kind,
        count(messages, "message"),
        count(log.counts.len(), "channel"),
        count(log.attachments.len(), "file")
    );
    outln!("file       {}", a.file.display());
    Ok(())
}

/// `--verify`: the verdict and the checks it rests on.
fn print_verified(a: &InspectArgs, log: &Inspected) -> Result<(), Error> {
    verdict(a, log)?;
    outln!("verified   MCAP magic, record lengths, data, summary and chunk CRCs");
    outln!("verified   statistics, chunk, attachment and metadata indexes against the records");
    outln!("verified   the summary and every attached scenario parse; every message parses");
    outln!("verified   message counts against the summary's; states finite or the run flagged as failed");
    Ok(())
}

fn print_log(a: &InspectArgs, log: &Inspected) -> Result<(), Error> {
    verdict(a, log)?;
    out!("{}", log.text);
    outln!("channels");
    for (topic, n) in &log.counts {
        let schema = log.schemas.get(topic).map(String::as_str).unwrap_or("-");
        outln!("  {topic:14} {schema:24} {}", count(*n, "message"));
    }
    for (name, len) in &log.attachments {
        outln!("attachment {name}: {}", count(*len, "byte"));
    }
    if log.kind == COMPANION_KIND {
        outln!("summary    as stored (a real-time flight: its times are the companion's clock)");
    } else {
        outln!(
            "summary    as stored (wall-clock times and threads are not: the same inputs give the same file)"
        );
    }
    outln!(
        "{}",
        serde_json::to_string_pretty(&log.summary).unwrap_or_default()
    );
    Ok(())
}
