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
    }
}
