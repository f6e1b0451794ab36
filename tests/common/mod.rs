//! Helpers shared by the end-to-end tests of the `rdv` binary.

// each test binary uses some of the helpers
#![allow(clippy::unwrap_used, dead_code)]

use std::path::Path;

/// The names in `dir`, sorted.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Runs `rdv ARGS` in `dir` (killed after `timeout`): its exit code
/// (`None` if killed), standard output and standard error.
pub fn run_for(
    dir: &Path,
    args: &[&str],
    timeout: std::time::Duration,
) -> (Option<i32>, String, String) {
    let out = assert_cmd::Command::cargo_bin("rdv")
        .unwrap()
        .current_dir(dir)
        .args(args)
        .timeout(timeout)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `rdv ARGS` in `dir`: its exit code (-1 if killed), standard
/// output and standard error.
pub fn run(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let (code, out, err) = run_for(dir, args, std::time::Duration::from_secs(600));
    (code.unwrap_or(-1), out, err)
}
