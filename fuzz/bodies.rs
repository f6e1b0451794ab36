//! The bodies of the fuzz targets, shared with the tests that run the seed
//! corpus (tests/fuzz_corpus.rs): each takes arbitrary bytes and must
//! return, never panic, never hang, never allocate without bound.

use clap::Parser;
use rdv_cli::args::{Cli, Command};
use rdv_cli::overrides::{check_kaggr, check_threads, Caller, Overrides};
use rdv_cli::scenario_file::ScenarioFile;

/// Scenario parsing: a scenario file's text, parsed, converted to the
/// core's problem data and printed back.
#[allow(dead_code)]
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = ScenarioFile::parse(text, "fuzz") {
        let _ = file.to_core();
        let _ = file.to_toml();
    }
}

/// Log reading: `rdv inspect --verify`, `certify`'s and Python's reader.
#[allow(dead_code)]
pub fn log(data: &[u8]) {
    let _ = rdv_cli::log::verify_bytes(data);
}

/// MAVLink bytes as `rdv companion` receives them: rust-mavlink's reader
/// (MAVLink 1 or 2, common dialect), each message into the companion's
/// telemetry, then the estimate it makes for the straight scenario.
#[allow(dead_code)]
pub fn mavlink(data: &[u8]) {
    use rdv_cli::companion::frame::Placement;
    use rdv_cli::companion::telemetry::Telemetry;
    let mut reader = mavlink::MavlinkReader::new(data);
    let mut telemetry = Telemetry::new(1, 2);
    let scenario = rdv_core::scenario::Scenario::straight();
    let model = scenario.model();
    let placement = Placement::new([0.0, 0.0], 0.8, [10.0, -5.0], 0.3);
    // every read consumes at least a byte or ends: bounded by the input
    for k in 0..=data.len() {
        match reader.read_any_message::<mavlink::dialects::common::MavMessage>() {
            Ok((header, msg)) => {
                let now = 0.01 * k as f64;
                let _ = telemetry.receive(&header, &msg, now, 0.5);
                let _ = telemetry.estimate(&model, &placement, 0.0, &model.wind);
            }
            Err(mavlink::error::MessageReadError::Io(_)) => return,
            Err(_) => {}
        }
    }
}

/// The command line's number parsing: the bytes as arguments (one per
/// line) after `rdv`, parsed by clap, then each number checked against
/// its range as the commands do.
#[allow(dead_code)]
pub fn flags(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let args = std::iter::once("rdv").chain(text.split('\n'));
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.render().to_string();
            return;
        }
    };
    let caller = Caller::CommandLine;
    let (kaggrs, threads, overrides) = match cli.command {
        Command::Solve(a) => (
            vec![a.kaggr],
            a.threads,
            overrides(a.dt, a.max_iter, a.max_time),
        ),
        Command::Sweep(a) => (a.kaggr, a.threads, overrides(a.dt, None, None)),
        Command::Simulate(a) => (vec![a.kaggr], a.threads, Overrides::default()),
        _ => return,
    };
    for k in kaggrs {
        if let Ok(k) = check_kaggr(k, caller) {
            let _ = rdv_cli::solve::default_file_name("straight", k);
        }
    }
    let _ = check_threads(threads, caller);
    let _ = overrides.check(caller);
}

/// The solve's overrides from its flags.
fn overrides(dt: Option<f64>, max_iterations: Option<usize>, max_time: Option<f64>) -> Overrides {
    Overrides {
        dt,
        max_iterations,
        max_time,
        threads: None,
        ..Overrides::default()
    }
}
