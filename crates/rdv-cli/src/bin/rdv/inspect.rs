//! `rdv inspect`: read and verify a log (a solve's or a simulation's),
//! print its summary and channels, and optionally write its scenario out.

use crate::args::InspectArgs;
use rdv_cli::error::Error;
use rdv_cli::files::{check_writable, write_atomic};
use rdv_cli::log::read_mcap;
use rdv_cli::log::sim::SIMULATION_ATTACHMENT;
use rdv_cli::log::sim_read::{log_kind, read_sim_mcap, LogKind};
use std::collections::BTreeMap;
use std::process::ExitCode;

/// Runs `rdv inspect`.
pub fn run(a: InspectArgs) -> Result<ExitCode, Error> {
    if let Some(out) = &a.scenario_out {
        check_writable(out)?;
    }
    let (summary, counts, schemas, attachments, scenario) = match log_kind(&a.file)? {
        LogKind::Solve => {
            let log = read_mcap(&a.file)?;
            let attached = vec![("scenario.toml", log.scenario_text.len())];
            let s = log.summary.to_value();
            (s, log.counts, log.schemas, attached, log.scenario_text)
        }
        LogKind::Simulation => {
            let log = read_sim_mcap(&a.file)?;
            let attached = vec![
                ("scenario.toml", log.scenario_text.len()),
                (SIMULATION_ATTACHMENT, log.scenario_in_effect.len()),
            ];
            let s = log.summary.to_value();
            (s, log.counts, log.schemas, attached, log.scenario_in_effect)
        }
    };
    print_log(&a, &summary, &counts, &schemas, &attachments);
    if let Some(out) = &a.scenario_out {
        write_atomic(out, scenario.as_bytes())?;
        println!("scenario  written to {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn print_log(
    a: &InspectArgs,
    summary: &serde_json::Value,
    counts: &BTreeMap<String, usize>,
    schemas: &BTreeMap<String, String>,
    attachments: &[(&str, usize)],
) {
    println!("file      {}", a.file.display());
    println!(
        "summary   {}",
        serde_json::to_string_pretty(summary).unwrap_or_default()
    );
    println!("channels");
    for (topic, count) in counts {
        let schema = schemas.get(topic).map(String::as_str).unwrap_or("-");
        println!("  {topic:14} {schema:24} {count} messages");
    }
    for (name, len) in attachments {
        println!("attachment {name}: {len} bytes");
    }
}
