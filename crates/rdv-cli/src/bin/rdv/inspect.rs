//! `rdv inspect`: read and verify a log, print its summary and channels.

use crate::args::InspectArgs;
use rdv_cli::error::Error;
use rdv_cli::log::read_mcap;
use std::process::ExitCode;

/// Runs `rdv inspect`.
pub fn run(a: InspectArgs) -> Result<ExitCode, Error> {
    let log = read_mcap(&a.file)?;
    println!("file      {}", a.file.display());
    println!(
        "summary   {}",
        serde_json::to_string_pretty(&log.summary.to_value()).unwrap_or_default()
    );
    println!("channels");
    for (topic, count) in &log.counts {
        let schema = log.schemas.get(topic).map(String::as_str).unwrap_or("-");
        println!("  {topic:14} {schema:24} {count} messages");
    }
    println!("knots     {}", log.states.len());
    println!(
        "attachment scenario.toml: {} bytes",
        log.scenario_text.len()
    );
    Ok(ExitCode::SUCCESS)
}
