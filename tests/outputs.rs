//! Outputs never corrupt, replace or overwrite what they must not (issue
//! 23): a device or directory is refused as an output, a symlink's target
//! is written and the link kept, no output may be an input or another
//! output (by inode, not by spelling), every output goes through a unique
//! exclusive temporary that no failure leaves behind, sweep log names are
//! distinct per value, and a scenario's name cannot leave the directory.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{files_in as names, run};
use std::path::Path;

#[test]
fn a_device_or_directory_is_never_replaced_by_an_output() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for args in [
        &["solve", "--quiet", "--out", "/dev/null"][..],
        &["solve", "--quiet", "--out", "sub"],
        &["solve", "--quiet", "--summary-json", "/dev/null"],
    ] {
        let (code, out, err) = run(dir.path(), args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
        assert!(out.is_empty(), "refused before solving: {out}");
    }
    let null = std::fs::metadata("/dev/null").unwrap();
    assert!(!null.is_file());
    assert!(dir.path().join("sub").is_dir());
}

#[test]
fn a_symlinked_output_writes_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("real.mcap"), b"old").unwrap();
    std::os::unix::fs::symlink("real.mcap", dir.path().join("link.mcap")).unwrap();
    let (code, _, err) = run(dir.path(), &["solve", "--quiet", "--out", "link.mcap"]);
    assert_eq!(code, 0, "{err}");
    let link = std::fs::symlink_metadata(dir.path().join("link.mcap")).unwrap();
    assert!(link.file_type().is_symlink());
    let (code, out, _) = run(dir.path(), &["inspect", "real.mcap"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("verdict    valid"));
    // nothing but the two names: no temporary left
    assert_eq!(names(dir.path()), ["link.mcap", "real.mcap"]);
}

#[test]
fn an_output_that_is_an_input_or_another_output_is_refused_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = include_str!("../scenarios/straight.toml");
    std::fs::write(dir.path().join("s.toml"), scenario).unwrap();
    let (code, _, _) = run(dir.path(), &["solve", "--quiet", "--out", "l.mcap"]);
    assert_eq!(code, 0);
    std::fs::hard_link(dir.path().join("s.toml"), dir.path().join("hard.toml")).unwrap();
    let log = std::fs::read(dir.path().join("l.mcap")).unwrap();
    for args in [
        &["solve", "--scenario", "s.toml", "--out", "s.toml"][..],
        &["solve", "--scenario", "s.toml", "--out", "./s.toml"],
        &["solve", "--scenario", "s.toml", "--out", "hard.toml"],
        &["solve", "--out", "x.mcap", "--summary-json", "x.mcap"],
        &[
            "simulate",
            "--scenario",
            "s.toml",
            "--summary-json",
            "s.toml",
        ],
        &["certify", "l.mcap", "--json", "l.mcap"],
        &["inspect", "l.mcap", "--scenario-out", "l.mcap"],
        &["sweep", "--scenario", "s.toml", "--csv", "s.toml"],
        &[
            "sweep",
            "--kaggr",
            "0.5",
            "--out-dir",
            ".",
            "--csv",
            "straight_k0.50.mcap",
        ],
    ] {
        let (code, out, err) = run(dir.path(), args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("is the same file as"), "{args:?}: {err}");
        assert!(
            !out.contains("converged"),
            "{args:?}: refused before solving"
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.path().join("s.toml")).unwrap(),
        scenario
    );
    assert_eq!(std::fs::read(dir.path().join("l.mcap")).unwrap(), log);
    assert!(!dir.path().join("x.mcap").exists());
}

#[test]
fn sweep_log_names_are_distinct_per_value() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = run(
        dir.path(),
        &[
            "sweep",
            "--quiet",
            "--kaggr",
            "1e-320,0.001,-0",
            "--out-dir",
            "runs",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        names(&dir.path().join("runs")),
        [
            "straight_k0.00.mcap",
            "straight_k0.001.mcap",
            "straight_k1e-320.mcap"
        ]
    );
    for dup in ["0.5,0.5", "0.5,0.50"] {
        let (code, _, err) = run(dir.path(), &["sweep", "--kaggr", dup, "--out-dir", "r2"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("twice"), "{err}");
    }
}

#[test]
fn a_scenario_name_cannot_write_outside_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let text = include_str!("../scenarios/straight.toml");
    for (name, file) in [
        ("../x", "_.._x_k0.50.mcap"),
        ("/tmp/abs", "_tmp_abs_k0.50.mcap"),
        (".hidden", "_.hidden_k0.50.mcap"),
    ] {
        let renamed = text.replace("name = \"straight\"", &format!("name = \"{name}\""));
        std::fs::write(work.join("s.toml"), renamed).unwrap();
        let (code, _, err) = run(&work, &["solve", "--quiet", "--scenario", "s.toml"]);
        assert_eq!(code, 0, "{name}: {err}");
        assert!(work.join(file).is_file(), "{name}: {:?}", names(&work));
        std::fs::remove_file(work.join(file)).unwrap();
    }
    assert_eq!(names(dir.path()), ["work"]);
    assert_eq!(names(&work), ["s.toml"]);
}

#[test]
fn a_failed_write_leaves_the_old_file_and_no_temporary() {
    // a file-size limit of 50 kB (SIGXFSZ ignored, so the write fails with
    // EFBIG as on a full disk): the 3 MB log cannot be written
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.mcap"), b"old").unwrap();
    let rdv = assert_cmd::cargo::cargo_bin("rdv");
    let out = std::process::Command::new("sh")
        .current_dir(dir.path())
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 100; exec \"$0\" solve --quiet --out a.mcap")
        .arg(&rdv)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("rdv: error: a.mcap: File too large"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.path().join("a.mcap")).unwrap(), b"old");
    assert_eq!(names(dir.path()), ["a.mcap"]);
}

/// `rdv ARGS` started in `dir`, each output held `delay_ms` between its
/// write and its rename (the test hook `RDV_TEST_WRITE_DELAY_MS`).
fn spawn_slow(dir: &Path, args: &[&str], delay_ms: u64) -> std::process::Child {
    std::process::Command::new(assert_cmd::cargo::cargo_bin("rdv"))
        .current_dir(dir)
        .args(args)
        .env("RDV_TEST_WRITE_DELAY_MS", delay_ms.to_string())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn concurrent_writers_to_one_output_leave_one_whole_log() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<_> = ["0.3", "0.7"]
        .iter()
        .map(|k| {
            let args = [
                "solve",
                "--kaggr",
                k,
                "--dt",
                "1",
                "--quiet",
                "--out",
                "same.mcap",
            ];
            spawn_slow(dir.path(), &args, 1500)
        })
        .collect();
    // both hold a temporary at once (1.5 s each, started together)
    for r in runs {
        let out = r.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(names(dir.path()), ["same.mcap"]);
    let (code, out, err) = run(dir.path(), &["inspect", "--verify", "same.mcap"]);
    assert_eq!(code, 0, "the last rename is one whole log: {err}");
    assert!(out.contains("valid: a solve's log"), "{out}");
}

#[test]
fn a_signal_during_a_write_leaves_no_temporary_and_no_output() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = tempfile::tempdir().unwrap();
        let args = ["solve", "--dt", "1", "--quiet", "--out", "x.mcap"];
        let child = spawn_slow(dir.path(), &args, 30_000);
        let start = std::time::Instant::now();
        while !names(dir.path()).iter().any(|n| n.ends_with(".tmp")) {
            assert!(start.elapsed().as_secs() < 60, "no temporary appeared");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let killed = std::process::Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {err}");
        assert!(err.contains("rdv: stopped by signal"), "{err}");
        assert!(
            names(dir.path()).is_empty(),
            "SIG{signal}: {:?}",
            names(dir.path())
        );
    }
}

#[test]
fn sweep_refuses_an_unwritable_log_directory_before_the_first_solve() {
    // /sys refuses new files even to root (a chmod'ed directory would not)
    let dir = tempfile::tempdir().unwrap();
    let sys = Path::new("/sys");
    if !sys.is_dir() || std::fs::File::create(sys.join("rdv-probe")).is_ok() {
        eprintln!("skipped: /sys accepts new files here");
        return;
    }
    let (code, out, err) = run(
        dir.path(),
        &["sweep", "--out-dir", "/sys", "--kaggr", "0,1"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/sys/straight_k0.00.mcap"), "{err}");
    // no solve ran: no table row, not even its header
    assert!(out.is_empty(), "{out}");
}
