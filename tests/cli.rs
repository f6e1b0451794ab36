//! End-to-end tests of the `rdv` binary (issue 4): the newcomer's path, MCAP
//! output, determinism, sweep = solve, and every bad-input case.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use assert_cmd::Command;
use common::files_in;
use std::path::{Path, PathBuf};

fn rdv() -> Command {
    Command::cargo_bin("rdv").unwrap()
}

/// The run exited 0; otherwise its standard error is the failure message.
fn assert_exit_ok(out: &std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

#[test]
fn newcomer_solve_writes_progress_summary_and_log() {
    let dir = tempfile::tempdir().unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--kaggr", "0.5"])
        .output()
        .unwrap();
    assert_exit_ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains(": converged in 7 iterations ("), "{stdout}");
    assert!(
        stdout.contains("the UAV lands on the UGV 62.1 s after"),
        "{stdout}"
    );
    assert!(
        stderr.starts_with("progress: phase") && stderr.contains("optimising   stage 5 of 5"),
        "progress lines on stderr: {stderr}"
    );
    let log = dir.path().join("straight_k0.50.mcap");
    assert!(log.metadata().unwrap().len() > 1000);
    // rdv inspect verifies and agrees on the channels
    let insp = rdv()
        .args(["inspect", log.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(insp.status.code(), Some(0));
    let text = String::from_utf8_lossy(&insp.stdout);
    for topic in ["/tf/uav", "/tf/ugv", "/scene", "/rdv/state", "/rdv/solver"] {
        assert!(text.contains(topic), "{text}");
    }
    assert!(text.contains("foxglove.FrameTransform") && text.contains("foxglove.SceneUpdate"));
}

/// `rdv solve --quiet` with `extra` flags, logging to `NAME.mcap` and the
/// summary to `NAME.json` in `dir`: exits 0; returns its standard output,
/// the log's bytes and the summary.
fn solve_logged(dir: &Path, name: &str, extra: &[&str]) -> (String, Vec<u8>, serde_json::Value) {
    let p = dir.join(format!("{name}.mcap"));
    let s = dir.join(format!("{name}.json"));
    let out = rdv()
        .args(["solve", "--quiet"])
        .args(extra)
        .args(["--out", p.to_str().unwrap()])
        .args(["--summary-json", s.to_str().unwrap()])
        .output()
        .unwrap();
    assert_exit_ok(&out);
    let summary = serde_json::from_slice(&std::fs::read(&s).unwrap()).unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    (stdout, std::fs::read(&p).unwrap(), summary)
}

#[test]
fn identical_runs_give_byte_identical_logs_and_summary_json() {
    let dir = tempfile::tempdir().unwrap();
    let mut logs = Vec::new();
    for name in ["a", "b"] {
        let (_, log, v) = solve_logged(dir.path(), name, &["--kaggr", "1"]);
        logs.push(log);
        for key in [
            "scenario",
            "kaggr",
            "status",
            "converged",
            "iterations",
            "cost",
            "newton_decrement",
            "rendezvous_time_s",
            "predicted_rendezvous_time_s",
            "errors_at_rendezvous",
            "max_violation",
            "active_fraction",
            "solve_time_s",
            "dt_s",
            "knots",
            "workspace_bytes",
        ] {
            assert!(v.get(key).is_some(), "summary lacks {key}");
        }
        assert_eq!(v["converged"], true);
        assert!(v["errors_at_rendezvous"]["e_chi_deg"].is_number());
    }
    assert!(logs[0] == logs[1], "logs differ");
}

#[test]
fn summary_json_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--kaggr", "0", "--quiet", "--summary-json", "-"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenario"], "straight");
    assert_eq!(v["kaggr"], 0.0);
    let t = v["rendezvous_time_s"].as_f64().unwrap();
    let td = v["predicted_rendezvous_time_s"].as_f64().unwrap();
    assert!((t - td).abs() < 2.0);
}

fn sweep_equals_solve(scenario: &str, ks: &[&str], extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sweep.csv");
    let file = scenarios().join(format!("{scenario}.toml"));
    let kl = ks.join(",");
    let mut args = vec![
        "sweep",
        "--scenario",
        file.to_str().unwrap(),
        "--kaggr",
        &kl,
        "--quiet",
        "--csv",
        csv.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    // the sweep and the single solves run side by side (they are independent)
    let bin = assert_cmd::cargo::cargo_bin("rdv");
    let piped = |a: &[&str]| {
        std::process::Command::new(&bin)
            .args(a)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let sweep = piped(&args);
    let solves: Vec<_> = ks
        .iter()
        .map(|k| {
            let mcap = dir.path().join(format!("{k}.mcap"));
            let mut sargs = vec![
                "solve",
                "--scenario",
                file.to_str().unwrap(),
                "--kaggr",
                k,
                "--quiet",
                "--summary-json",
                "-",
            ];
            sargs.extend_from_slice(&["--out", mcap.to_str().unwrap()]);
            sargs.extend_from_slice(extra);
            piped(&sargs)
        })
        .collect();
    let out = sweep.wait_with_output().unwrap();
    assert_exit_ok(&out);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("T_r,d"), "{table}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), ks.len());
    for ((k, row), solve) in ks.iter().zip(rows).zip(solves) {
        let cols: Vec<&str> = row.split(',').collect();
        let s = solve.wait_with_output().unwrap();
        assert_eq!(s.status.code(), Some(0));
        let v: serde_json::Value = serde_json::from_slice(&s.stdout).unwrap();
        let cost: f64 = cols[3].parse().unwrap();
        assert!(
            (cost - v["cost"].as_f64().unwrap()).abs() <= 1e-9 * cost.abs(),
            "k {k}: {cost} vs {}",
            v["cost"]
        );
        assert_eq!(
            cols[2].parse::<u64>().unwrap(),
            v["iterations"].as_u64().unwrap()
        );
        let t: f64 = cols[5].parse().unwrap();
        assert!((t - v["rendezvous_time_s"].as_f64().unwrap()).abs() < 1e-6);
    }
}

#[test]
fn sweep_straight_equals_solve() {
    sweep_equals_solve("straight", &["0", "0.25", "0.5", "0.75", "1"], &[]);
}

/// turn90 adds the feasibility phase to what a sweep must reproduce; its
/// two extreme indices suffice for that (the straight sweep above has all
/// five), and each turn90 solve takes seconds.
#[test]
fn sweep_turn90_equals_solve() {
    sweep_equals_solve("turn90", &["0", "1"], &[]);
}

/// Runs `rdv solve` on a scenario text (or flags) in a fresh directory and
/// checks: exit code 2, one message naming `needle`, and no file left behind.
fn bad(text: Option<&str>, extra: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<String> = vec!["solve".into(), "--quiet".into()];
    if let Some(t) = text {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, t).unwrap();
        args.push("--scenario".into());
        args.push(p.to_str().unwrap().into());
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let before = files_in(dir.path());
    let out = rdv().current_dir(dir.path()).args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    assert_eq!(files_in(dir.path()), before, "files left behind");
}

fn straight_with(from: &str, to: &str) -> String {
    let s = std::fs::read_to_string(scenarios().join("straight.toml")).unwrap();
    assert!(s.contains(from), "{from}");
    s.replacen(from, to, 1)
}

#[test]
fn thread_count_out_of_range() {
    bad(
        None,
        &["--threads", "300"],
        &["--threads", "300", "0 (one per core) to 256"],
    );
    bad(
        None,
        &["--threads", "-1"],
        &["--threads", "-1", "0 (one per core) to 256"],
    );
}

#[test]
fn any_thread_count_gives_byte_identical_logs() {
    let dir = tempfile::tempdir().unwrap();
    let mut logs = Vec::new();
    let mut summaries = Vec::new();
    for threads in ["1", "2", "3"] {
        let name = format!("t{threads}");
        let (stdout, log, mut v) = solve_logged(dir.path(), &name, &["--threads", threads]);
        let plural = if threads == "1" { "" } else { "s" };
        assert!(
            stdout.contains(&format!(" on {threads} thread{plural})")),
            "{stdout}"
        );
        logs.push(log);
        assert_eq!(v["threads"], threads.parse::<u64>().unwrap());
        let m = v.as_object_mut().unwrap();
        m.remove("threads");
        m.remove("solve_time_s");
        summaries.push(v);
    }
    assert!(logs.iter().all(|l| *l == logs[0]), "logs differ");
    assert!(
        summaries.iter().all(|v| *v == summaries[0]),
        "summaries differ"
    );
}

#[test]
fn missing_file() {
    bad(
        None,
        &["--scenario", "no/such/file.toml"],
        &["no/such/file.toml"],
    );
}

#[test]
fn toml_syntax_error_shows_line_and_column() {
    bad(
        Some(&straight_with("mass_kg = 1.56", "mass_kg = = 1.56")),
        &[],
        &["line 8, column 11"],
    );
}

#[test]
fn unknown_key() {
    bad(
        Some(&straight_with(
            "mass_kg = 1.56",
            "mass_kg = 1.56\nmas_kg = 2.0",
        )),
        &[],
        &["unknown field `mas_kg`"],
    );
}

#[test]
fn missing_key() {
    bad(
        Some(&straight_with("wing_area_m2 = 0.2589\n", "")),
        &[],
        &["missing field `wing_area_m2`"],
    );
}

#[test]
fn wrong_type() {
    bad(
        Some(&straight_with("mass_kg = 1.56", "mass_kg = \"heavy\"")),
        &[],
        &["mass_kg"],
    );
}

#[test]
fn negative_mass() {
    bad(
        Some(&straight_with("mass_kg = 1.56", "mass_kg = -1.0")),
        &[],
        &["uav.mass_kg", "-1", "> 0"],
    );
}

#[test]
fn non_finite_value() {
    bad(
        Some(&straight_with("north_m_s = -4.33", "north_m_s = nan")),
        &[],
        &["wind.north_m_s", "finite"],
    );
    bad(
        Some(&straight_with("mass_kg = 1.56", "mass_kg = inf")),
        &[],
        &["uav.mass_kg", "finite"],
    );
}

#[test]
fn huge_value() {
    bad(
        Some(&straight_with("dt_s = 0.1", "dt_s = 1e300")),
        &[],
        &["grid.dt_s", "1e300", "0 < dt <= 1 s"],
    );
}

#[test]
fn absurd_grid_is_refused_before_allocating() {
    bad(
        Some(&straight_with("tail_s = 20.0", "tail_s = 1e9")),
        &[],
        &["horizon / dt", "between 1 and 200000 steps"],
    );
}

#[test]
fn kaggr_out_of_range() {
    bad(
        None,
        &["--kaggr", "1.5"],
        &["--kaggr", "1.5", "0 <= k_aggr <= 1"],
    );
    bad(None, &["--kaggr", "nan"], &["--kaggr"]);
}

#[test]
fn zero_dt() {
    bad(None, &["--dt", "0"], &["--dt", "0 < dt <= 1 s"]);
    bad(
        Some(&straight_with("dt_s = 0.1", "dt_s = 0.0")),
        &[],
        &["grid.dt_s"],
    );
}

#[test]
fn airspeed_bounds_inverted() {
    bad(
        Some(&straight_with(
            "airspeed_max_m_s = 20.0",
            "airspeed_max_m_s = 12.0",
        )),
        &[],
        &["limits.airspeed_max_m_s", "limits.airspeed_min_m_s"],
    );
}

#[test]
fn empty_path() {
    let s = straight_with("[[ugv.path]]                  # longer than the UGV drives within any horizon\ntype = \"straight\"\nlength_m = 5000.0\n", "");
    let s = s.replacen(
        "curvature_transition_m = 10.0",
        "curvature_transition_m = 10.0\npath = []",
        1,
    );
    bad(Some(&s), &[], &["ugv.path", "at least one segment"]);
}

#[test]
fn zero_radius_arc() {
    let s = std::fs::read_to_string(scenarios().join("turn90.toml"))
        .unwrap()
        .replacen("radius_m = 35.0", "radius_m = 0.0", 1);
    bad(Some(&s), &[], &["ugv.path[1].radius_m", "> 0"]);
}

#[test]
fn unwritable_output() {
    bad(
        None,
        &["--out", "/nonexistent-dir/x.mcap"],
        &["/nonexistent-dir/x.mcap"],
    );
    bad(
        None,
        &["--summary-json", "/nonexistent-dir/s.json"],
        &["/nonexistent-dir/s.json"],
    );
}

#[test]
fn scenario_and_check_commands() {
    for name in ["straight", "turn90"] {
        let out = rdv().args(["scenario", "--name", name]).output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, &out.stdout).unwrap();
        let chk = rdv().args(["check", p.to_str().unwrap()]).output().unwrap();
        assert_exit_ok(&chk);
    }
    let out = rdv().args(["scenario", "--name", "loop"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn budget_exhausted_exits_3_with_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--quiet", "--max-iter", "2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stdout).contains("the iteration budget ran out"));
    assert!(dir.path().join("straight_k0.50.mcap").exists());
}

fn json_after_text(stdout: &str) -> serde_json::Value {
    serde_json::from_str(&stdout[stdout.find('{').unwrap()..]).unwrap()
}

#[test]
fn solve_polish_certifies_and_logs_the_certificate() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("p.mcap");
    let out = rdv()
        .args([
            "solve",
            "--kaggr",
            "0.5",
            "--polish",
            "--quiet",
            "--summary-json",
            "-",
        ])
        .arg("--out")
        .arg(&log)
        .output()
        .unwrap();
    assert_exit_ok(&out);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cert = &summary["certificate"];
    assert_eq!(cert["verdict"], "certified_local_optimum", "{cert}");
    assert!(cert["stationarity"]["relative"].as_f64().unwrap() < 1e-6);
    assert_eq!(cert["second_order"]["passed"], true);
    let polish = &summary["polish"];
    assert_eq!(polish["status"], "converged");
    let (before, after) = (
        summary["pronto_cost"].as_f64().unwrap(),
        summary["cost"].as_f64().unwrap(),
    );
    assert_eq!(after, polish["cost_after"].as_f64().unwrap());
    assert!(
        after <= before && after >= 0.995 * before,
        "{before} -> {after}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("certificate     certified local optimum"),
        "{stderr}"
    );
    // the log holds the polished trajectory and the certificate; certifying it agrees
    let insp = rdv().args(["inspect"]).arg(&log).output().unwrap();
    assert!(String::from_utf8_lossy(&insp.stdout).contains("certified_local_optimum"));
    let again = rdv()
        .arg("certify")
        .arg(&log)
        .args(["--json", "-"])
        .output()
        .unwrap();
    assert_eq!(
        again.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&again.stdout)
    );
    let c2 = json_after_text(&String::from_utf8_lossy(&again.stdout));
    assert_eq!(c2["certificate"]["cost"], cert["cost"]);
    assert_eq!(c2["certificate"]["verdict"], "certified_local_optimum");
}

#[test]
fn certify_unpolished_is_not_certified_and_turn90_is_infeasible() {
    let out = rdv().args(["certify", "--kaggr", "0.5"]).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("feasible but not certified") && text.contains("not stationary"),
        "{text}"
    );
    let out = rdv()
        .args(["certify", "--kaggr", "1", "--scenario"])
        .arg(scenarios().join("turn90.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("certificate     infeasible")
            && text.contains("airspeed_max violated by")
            && text.contains("at t = 0.10 s"),
        "{text}"
    );
}

#[test]
fn certify_rejects_what_is_not_an_rdv_log() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.mcap");
    std::fs::write(&f, b"not mcap").unwrap();
    let out = rdv().arg("certify").arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a valid rdv MCAP log"));
    let out = rdv().args(["certify", "--kaggr", "2"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--kaggr"));
}

/// README's sweep: the CSV may go into the log directory the sweep creates.
#[test]
fn sweep_writes_its_csv_into_the_log_directory_it_creates() {
    let dir = tempfile::tempdir().unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["sweep", "--out-dir", "runs", "--csv", "runs/sweep.csv"])
        .args(["--kaggr", "0.5", "--dt", "0.2", "--quiet"])
        .output()
        .unwrap();
    assert_exit_ok(&out);
    let csv = std::fs::read_to_string(dir.path().join("runs/sweep.csv")).unwrap();
    assert!(
        csv.starts_with("kaggr,status,") && csv.contains("\n0.5,converged,"),
        "{csv}"
    );
    assert!(dir.path().join("runs/straight_k0.50.mcap").is_file());
}

/// A solve that diverges (an 11 m/s tailwind along the course: the start's
/// airspeed is 7 m/s) exits 3 and reports no number computed from the
/// diverged states: no rendezvous, no dynamics gap, the time the
/// non-finite numbers start; and `certify` on its log does not find it
/// feasible. Before, it reported a landing with `e_v = -9e153 m/s` and a
/// dynamics gap of 0.
///
/// It starts from the straight flight of model.md §8, with a budget of 100
/// iterations that ends the feasibility phase: the knots then hold no
/// regulator gains, so beyond the phase's window both the open-loop
/// roll-out and the projection of the desired curve leave the finite
/// numbers (100 s in, 2026-12-24). From the default projected start, or
/// with the default budget, the same solve ends `stalled` with a finite
/// trajectory and its violations reported.
#[test]
fn a_diverged_solve_reports_nothing_computed_from_its_states() {
    let dir = tempfile::tempdir().unwrap();
    let text = straight_with("north_m_s = -4.33", "north_m_s = 7.7782")
        .replacen("east_m_s = 2.5", "east_m_s = 7.7782", 1)
        .replacen("initial = \"projected\"", "initial = \"straight\"", 1)
        .replacen("max_iterations = 3000", "max_iterations = 100", 1);
    assert!(text.contains("initial = \"straight\"") && text.contains("max_iterations = 100"));
    let (file, log) = (dir.path().join("tail.toml"), dir.path().join("tail.mcap"));
    std::fs::write(&file, text).unwrap();
    // solved anyway: the pre-check rejects it (tests/precheck.rs)
    let out = rdv()
        .args([
            "solve",
            "--quiet",
            "--no-precheck",
            "--threads",
            "1",
            "--summary-json",
            "-",
            "--scenario",
        ])
        .arg(&file)
        .arg("--out")
        .arg(&log)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["status"], "numerical_failure", "{s}");
    assert!(s["dynamics_gap"].is_null(), "{s}");
    assert!(s["rendezvous_time_s"].is_null(), "{s}");
    assert!(s["errors_at_rendezvous"].is_null(), "{s}");
    let from = s["non_finite_from_s"].as_f64().unwrap();
    assert!(from > 0.0 && from < s["horizon_s"].as_f64().unwrap(), "{s}");
    assert!(
        stderr.contains(&format!(
            "meeting    not computed: the trajectory has non-finite numbers from t = {from:.1} s"
        )),
        "{stderr}"
    );
    let out = rdv().arg("certify").arg(&log).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(4), "{text}");
}
