//! The `--max-time` budget of a whole `rdv solve`, timed (issue 23). In a
//! test binary of its own: cargo runs test binaries one after another, so
//! no other test's solves share the machine while this one is timed (in
//! tests/cli.rs a parallel test's load once stretched it to 7.3 s).

#![allow(clippy::unwrap_used, clippy::expect_used)]

fn rdv() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("rdv").unwrap()
}

/// `--max-time` covers the log's writing: the solver is given the budget
/// less the log's predicted writing time (the same number on every run,
/// recorded with the settings), the output says how the budget was
/// shared, and the whole command ends near its budget (a wide margin:
/// before, at `--dt 0.001`, the command took 5.6 times its budget).
#[test]
fn max_time_keeps_the_log_its_writing_time() {
    use rdv_cli::budget::LOG_WRITE_S_PER_KNOT;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("b.mcap");
    let start = std::time::Instant::now();
    let out = rdv()
        .args(["solve", "--quiet", "--dt", "0.002", "--max-time", "3"])
        .args(["--threads", "1", "--out"])
        .arg(&log)
        .output()
        .unwrap();
    let took = start.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    let line = stdout.lines().find(|l| l.starts_with("budget")).unwrap();
    let knots: f64 = line
        .split_once("the log of ")
        .and_then(|(_, r)| r.split_once(" knots"))
        .and_then(|(n, _)| n.parse().ok())
        .unwrap();
    assert_eq!(knots, 65_570.0, "{line}");
    let solver = 3.0 - knots * LOG_WRITE_S_PER_KNOT;
    assert!(
        line.contains(&format!("{solver:.2} s for the solve")),
        "{line}"
    );
    let container =
        rdv_cli::log::container::Container::parse(&std::fs::read(&log).unwrap()).unwrap();
    let settings = &container.metadata("rdv.run").unwrap()["settings"];
    assert!(
        settings.contains(&format!("max_time: {solver:?},")),
        "{settings}"
    );
    assert!(took < 2.0 * 3.0, "took {took} s of a 3 s budget");
}
