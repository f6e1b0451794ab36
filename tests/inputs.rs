//! Hostile inputs fail fast and clearly, and standard output fails safely
//! (issue 23): devices and FIFOs are refused without reading or blocking,
//! files over their limit are refused before they are read whole, an error
//! quotes at most 200 characters of what it read; a closed pipe ends a
//! command quietly (141, as SIGPIPE), a full device with one message and
//! exit 1, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use assert_cmd::Command;
use std::path::Path;
use std::time::Duration;

/// Runs rdv in `dir` with `args`, killed after 30 s: (exit code, stderr).
fn run(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let (code, _, err) = common::run_for(dir, args, Duration::from_secs(30));
    (code, err)
}

/// Every command that reads a file, with `path` as that file.
fn readers(path: &str) -> Vec<Vec<String>> {
    [
        vec!["check", path],
        vec!["solve", "--quiet", "--scenario", path],
        vec!["simulate", "--scenario", path],
        vec!["inspect", path],
        vec!["certify", path],
    ]
    .into_iter()
    .map(|v| v.into_iter().map(String::from).collect())
    .collect()
}

fn refused_quickly(dir: &Path, path: &str, says: &str) {
    for args in readers(path) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, err) = run(dir, &args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.starts_with("rdv: error: "), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(err.len() < 600, "{args:?}: {} bytes of error", err.len());
    }
}

#[test]
fn a_device_is_refused_without_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    refused_quickly(dir.path(), "/dev/zero", "not a regular file");
}

#[test]
fn a_fifo_without_a_writer_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    refused_quickly(dir.path(), fifo.to_str().unwrap(), "not a regular file");
}

#[test]
fn a_directory_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    refused_quickly(dir.path(), ".", "not a regular file");
}

#[test]
fn a_scenario_over_its_cap_is_refused_before_parsing() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
    for args in [
        &["check", "big.toml"][..],
        &["solve", "--quiet", "--scenario", "big.toml"],
    ] {
        let (code, err) = run(dir.path(), args);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("1048577 bytes, over the 1048576-byte limit of a scenario file"),
            "{err}"
        );
    }
}

#[test]
fn an_error_quotes_at_most_200_characters_of_a_long_line() {
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join("long.toml");
    // one line of 500 000 characters that is not TOML
    std::fs::write(&long, "x".repeat(500_000)).unwrap();
    let (code, err) = run(dir.path(), &["check", "long.toml"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("cannot parse"), "{err}");
    let longest = err.lines().map(str::len).max().unwrap_or(0);
    assert!(longest <= 260, "a line of {longest} characters: {err}");
    assert!(err.contains("..."), "{err}");
}

/// Runs rdv with its standard output's reader closed before it writes:
/// (exit code, stderr).
fn with_closed_stdout(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("rdv"))
        .current_dir(dir)
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run(dir.path(), &["solve", "--quiet", "--out", "a.mcap"]);
    assert_eq!(code, Some(0), "{err}");
    for args in [
        &["inspect", "a.mcap"][..],
        &["sweep", "--kaggr", "0.5"],
        &["solve", "--quiet", "--out", "b.mcap"],
        &["solve", "--quiet", "--out", "c.mcap", "--summary-json", "-"],
    ] {
        let (code, err) = with_closed_stdout(dir.path(), args);
        assert_eq!(code, Some(141), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

#[test]
fn a_full_output_device_is_one_message_and_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["scenario"][..],
        &["solve", "--quiet", "--summary-json", "-", "--out", "a.mcap"],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("rdv"))
            .current_dir(dir.path())
            .args(args)
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(
            err.trim_end(),
            "rdv: error: cannot write to standard output: No space left on device (os error 28)",
            "{args:?}"
        );
    }
}

#[test]
fn a_logs_out_of_range_value_is_named_as_the_logs() {
    use rdv_cli::overrides::{Caller, Overrides};
    let dir = tempfile::tempdir().unwrap();
    let (file, text) = rdv_cli::scenario_file::ScenarioFile::load_or_default(None).unwrap();
    let overrides = Overrides {
        max_iterations: Some(1),
        ..Overrides::default()
    };
    let mut sol = rdv_cli::solve::solve_scenario(
        &file,
        &text,
        0.5,
        &overrides,
        Caller::CommandLine,
        &mut |_| {},
    )
    .unwrap();
    // a log whose metadata says k_aggr = 2 (edited, or from another tool)
    sol.k_aggr = 2.0;
    let log = dir.path().join("edited.mcap");
    rdv_cli::log::write_mcap(&sol, &log).unwrap();
    let (code, err) = run(dir.path(), &["certify", "edited.mcap"]);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(
        err.trim_end(),
        "rdv: error: the log's metadata has kaggr = 2, allowed 0 <= k_aggr <= 1"
    );
}

#[test]
fn a_uav_that_cannot_glide_is_named_before_any_solve() {
    let dir = tempfile::tempdir().unwrap();
    let text = rdv_cli::scenario_file::builtin_text("straight").unwrap();
    let heavy = text.replace("mass_kg = 1.56", "mass_kg = 1e300");
    assert_ne!(heavy, text);
    std::fs::write(dir.path().join("heavy.toml"), heavy).unwrap();
    for args in [
        &["check", "heavy.toml"][..],
        &["solve", "--quiet", "--scenario", "heavy.toml"],
    ] {
        let (code, err) = run(dir.path(), args);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("invalid gamma_1 = "), "{err}");
        assert!(err.contains("the steepest glide"), "{err}");
        assert!(err.contains("uav.mass_kg"), "{err}");
        assert!(!err.contains("NaN"), "{err}");
    }
}

#[test]
fn a_scenario_can_come_from_standard_input_within_its_cap() {
    let dir = tempfile::tempdir().unwrap();
    let text = rdv_cli::scenario_file::builtin_text("turn90").unwrap();
    let rdv = || Command::cargo_bin("rdv").unwrap();
    let out = rdv()
        .args(["check", "-"])
        .write_stdin(text)
        .output()
        .unwrap();
    assert!(out.status.success());
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.starts_with("standard input: valid scenario 'turn90'; feasibility pre-check"),
        "{said}"
    );
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--quiet", "--max-iter", "1", "--scenario", "-"])
        .write_stdin(text)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(common::files_in(dir.path()), ["turn90_k0.50.mcap"]);
    let out = rdv()
        .args(["check", "-"])
        .write_stdin(vec![b'#'; (1 << 20) + 1])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("standard input: over the 1048576-byte limit of a scenario file"),
        "{err}"
    );
}

#[test]
fn the_log_limit_is_a_flag_that_names_itself() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run(
        dir.path(),
        &["solve", "--quiet", "--dt", "1", "--out", "a.mcap"],
    );
    assert_eq!(code, Some(0), "{err}");
    let size = std::fs::metadata(dir.path().join("a.mcap")).unwrap().len();
    for reader in ["inspect", "certify"] {
        let (code, err) = run(dir.path(), &[reader, "--max-log-bytes", "1000", "a.mcap"]);
        assert_eq!(code, Some(2), "{err}");
        let says =
            format!("{size} bytes, over the 1000-byte limit of a log (--max-log-bytes raises it)");
        assert!(err.contains(&says), "{err}");
        let (code, err) = run(dir.path(), &[reader, "--max-log-bytes", "0", "a.mcap"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("allowed a whole number of bytes from 1 to"),
            "{err}"
        );
    }
    let enough = size.to_string();
    let (code, err) = run(
        dir.path(),
        &["inspect", "--max-log-bytes", &enough, "a.mcap"],
    );
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn max_time_bounds_the_polish_and_the_certificate_too() {
    // turn90 does not converge in 1 s; its polish once ran 34 s past that
    let dir = tempfile::tempdir().unwrap();
    let start = std::time::Instant::now();
    let out = Command::cargo_bin("rdv")
        .unwrap()
        .current_dir(dir.path())
        .args([
            "solve",
            "--quiet",
            "--polish",
            "--max-time",
            "1",
            "--out",
            "t.mcap",
        ])
        .args([
            "--scenario",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/turn90.toml"),
        ])
        .output()
        .unwrap();
    let elapsed = start.elapsed().as_secs_f64();
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{said}");
    let polish = said
        .lines()
        .find(|l| l.starts_with("polish "))
        .unwrap_or_default();
    assert!(
        polish.contains("not made: the --max-time budget was spent")
            || polish.contains("its time budget ran out"),
        "{said}"
    );
    assert!(
        said.contains("certificate     not made: the --max-time budget was spent"),
        "{said}"
    );
    // a wide margin: the log's writing comes after the budget
    assert!(elapsed < 15.0, "{elapsed} s");
}
