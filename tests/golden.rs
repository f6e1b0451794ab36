//! The binary reproduces, to the bit, the summaries and logs committed in
//! `tests/golden/` (see its README), which the code before the house-keeping
//! refactor wrote: straight `k_aggr` 0, 0.5, 1 and turn90 0.5, solved from
//! the shipped scenario files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use assert_cmd::Command;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden")
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// The committed SHA-256 of `name`'s log.
fn digest_of(name: &str) -> String {
    let list = std::fs::read_to_string(golden().join("mcap.sha256")).unwrap();
    let file = format!("{name}.mcap");
    list.lines()
        .find_map(|l| l.split_once("  ").filter(|(_, f)| *f == file))
        .map(|(d, _)| d.to_string())
        .unwrap_or_else(|| panic!("no digest for {file}"))
}

fn check(scenario: &str, k: &str) {
    let name = format!("{scenario}_k{k}");
    let dir = tempfile::tempdir().unwrap();
    let (log, summary) = (dir.path().join("run.mcap"), dir.path().join("run.json"));
    let out = Command::cargo_bin("rdv")
        .unwrap()
        .args(["solve", "--quiet", "--threads", "1", "--kaggr", k])
        .arg("--scenario")
        .arg(scenarios().join(format!("{scenario}.toml")))
        .arg("--out")
        .arg(&log)
        .arg("--summary-json")
        .arg(&summary)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut got: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
    let m = got.as_object_mut().unwrap();
    m.remove("solve_time_s");
    m.remove("threads");
    let want: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(golden().join(format!("{name}.json"))).unwrap(),
    )
    .unwrap();
    assert_eq!(got, want, "{name}: summary");
    let digest = format!("{:x}", Sha256::digest(std::fs::read(&log).unwrap()));
    assert_eq!(digest, digest_of(&name), "{name}: MCAP bytes");
}

#[test]
fn straight_k0() {
    check("straight", "0");
}

#[test]
fn straight_k05() {
    check("straight", "0.5");
}

#[test]
fn straight_k1() {
    check("straight", "1");
}

#[test]
fn turn90_k05() {
    check("turn90", "0.5");
}
