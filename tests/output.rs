//! What the `rdv` binary prints (issue 28): progress and summaries in a
//! user's words with the solver's terms under `--verbose`, one error
//! style, help without markup, `inspect`'s verdict, sweep rows, and
//! `rdv scenario`'s renamed copies.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::run;

#[test]
fn the_summary_says_what_was_solved_when_they_meet_and_what_limited_it() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = run(dir.path(), &["solve", "--kaggr", "0.5"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    let starts: Vec<&str> = lines
        .iter()
        .map(|l| l.split_whitespace().next().unwrap_or(""))
        .collect();
    assert_eq!(
        starts,
        ["result", "meeting", "touchdown", "limits", "cost", "log"],
        "{out}"
    );
    assert!(lines[0]
        .starts_with("result     straight scenario, k_aggr = 0.5 (0 gentle, 1 aggressive): "));
    assert!(lines[0].contains("converged in 7 iterations ("));
    assert!(lines[1].contains("62.1 s after the manoeuvre starts"));
    assert!(lines[1].contains("planned to take 61.1 s"));
    assert!(lines[3].contains("every constraint met; at a limit: ground clearance for 3.1 s"));
    // the solver's terms only with --verbose
    for term in ["T_r,d", "decrement", "Converged", "t_m", "barrier"] {
        assert!(!out.contains(term), "{term} in {out}");
    }
    assert!(
        !err.contains("decrement") && !err.contains("first order"),
        "{err}"
    );
    let (code, verbose, verr) = run(dir.path(), &["solve", "--kaggr", "0.5", "--verbose"]);
    assert_eq!(code, 0);
    assert!(verbose.contains("Newton decrement") && verbose.contains("5 barrier stages"));
    assert!(
        verr.contains("decrement") && verr.contains("first order"),
        "{verr}"
    );
}

#[test]
fn progress_names_phase_and_stage_of_the_planned_stages() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, err) = run(dir.path(), &["solve", "--kaggr", "0.5"]);
    let mut lines = err.lines();
    assert!(
        lines.next().unwrap().starts_with("progress: phase"),
        "{err}"
    );
    let rest: Vec<&str> = lines.collect();
    assert_eq!(rest.len(), 7, "{err}");
    // the desired curve's projection meets every constraint from the start
    assert!(rest[0].starts_with("optimising   stage 1 of 5  iteration   1"));
    assert!(rest[0].ends_with("constraints met"), "{err}");
    assert!(rest[6].starts_with("optimising   stage 5 of 5  iteration   7"));
    assert!(rest[6].ends_with("constraints met"));
    // the feasibility phase is named when it runs (turn90 has one)
    let (_, _, turn) = run(
        dir.path(),
        &[
            "solve",
            "--scenario",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/turn90.toml"),
            "--max-iter",
            "3",
        ],
    );
    assert!(turn.contains("\nfeasibility  stage 1 of "), "{turn}");
    // a violation is named with its share of the range
    assert!(
        turn.contains("  constraints violated (worst by 121.73 % of its range)\n"),
        "{turn}"
    );
}

#[test]
fn an_unfinished_solve_says_why_in_words_with_singulars_right() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, _) = run(dir.path(), &["solve", "--max-iter", "1", "--quiet"]);
    assert_eq!(code, 3);
    assert!(
        out.contains("not converged: the iteration budget ran out after 1 iteration ("),
        "{out}"
    );
    let (_, out, _) = run(dir.path(), &["solve", "--threads", "1", "--quiet"]);
    assert!(out.contains(" on 1 thread)"), "{out}");
}

#[test]
fn command_line_errors_have_one_style() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["solve", "--kagr", "2"][..],
        &["solve", "--kaggr", "2"],
        &["solve", "--max-iter", "1.5"],
        &["frobnicate"],
        &["check"],
    ] {
        let (code, _, err) = run(dir.path(), args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.starts_with("rdv: error: "), "{args:?}: {err}");
        assert!(
            !err.lines().any(|l| l.starts_with("error:")),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn help_has_no_markup_escapes() {
    let dir = tempfile::tempdir().unwrap();
    for cmd in [
        "solve", "certify", "sweep", "simulate", "inspect", "scenario", "check",
    ] {
        let (code, out, _) = run(dir.path(), &[cmd, "--help"]);
        assert_eq!(code, 0);
        assert!(!out.contains('\\'), "{cmd}: {out}");
    }
}

#[test]
fn inspect_gives_a_verdict_the_summary_in_words_and_the_whole_stored_summary() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, _) = run(dir.path(), &["solve", "--quiet", "--out", "a.mcap"]);
    assert_eq!(code, 0);
    let (code, out, err) = run(dir.path(), &["inspect", "a.mcap"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("verdict    valid: a solve's log written by rdv ("));
    assert!(out.contains("1 attached)") || out.contains("1 file attached)"));
    assert!(out.contains("converged in 7 iterations\n"), "{out}");
    assert!(
        out.contains("/scene") && out.contains(" 1 message\n"),
        "{out}"
    );
    assert!(!out.contains("1 messages"));
    let json_start = out.find("\n{").unwrap();
    let stored: serde_json::Value = serde_json::from_str(&out[json_start..]).unwrap();
    assert_eq!(stored["iterations"], 7);
    assert!(stored.get("solve_time_s").is_none());
    assert!(out.contains("wall-clock times and threads are not"));
}

#[test]
fn sweep_prints_a_row_per_run_and_no_iteration_lines_unless_verbose() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = run(dir.path(), &["sweep", "--kaggr", "0.5,1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 3, "{out}");
    assert!(out.lines().nth(1).unwrap().trim_start().starts_with("0.5"));
    assert!(err.is_empty(), "{err}");
    let (_, _, verr) = run(dir.path(), &["sweep", "--kaggr", "0.5,1", "--verbose"]);
    let headed: Vec<&str> = verr
        .lines()
        .filter(|l| l.starts_with("k_aggr = "))
        .collect();
    assert_eq!(headed, ["k_aggr = 0.5", "k_aggr = 1"], "{verr}");
}

#[test]
fn a_scenario_copy_is_renamed_so_its_logs_never_replace_the_builtin_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (code, copy, _) = run(dir.path(), &["scenario", "--name", "turn90"]);
    assert_eq!(code, 0);
    assert!(copy.contains("\nname = \"turn90-copy\"\n"), "{copy}");
    std::fs::write(dir.path().join("my.toml"), &copy).unwrap();
    let (code, out, err) = run(dir.path(), &["check", "my.toml"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("valid scenario 'turn90-copy'"));
    let (_, mine, _) = run(dir.path(), &["scenario", "--as", "mine"]);
    assert!(mine.contains("\nname = \"mine\"\n"));
    // every other line is the built-in's
    let builtin = include_str!("../scenarios/straight.toml");
    let differing = builtin.lines().zip(mine.lines()).filter(|(a, b)| a != b);
    assert_eq!(differing.count(), 1);
    for bad in ["../x", ".hidden", "", "a b", "/abs"] {
        let (code, out, err) = run(dir.path(), &["scenario", "--as", bad]);
        assert_eq!(code, 2, "{bad}");
        assert!(
            out.is_empty() && err.contains("invalid scenario name"),
            "{err}"
        );
    }
}

#[test]
fn a_default_log_name_never_replaces_another_scenarios_log() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, _) = run(dir.path(), &["solve", "--quiet"]);
    assert_eq!(code, 0);
    let log = dir.path().join("straight_k0.50.mcap");
    let before = std::fs::read(&log).unwrap();
    // the same scenario again replaces its own log
    let (code, _, err) = run(dir.path(), &["solve", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    // another scenario that kept the name `straight` does not
    let builtin = include_str!("../scenarios/straight.toml");
    let other = builtin.replace("thrust_max_n = 2.0", "thrust_max_n = 3.0");
    assert_ne!(other, builtin);
    std::fs::write(dir.path().join("other.toml"), other).unwrap();
    for args in [
        &["solve", "--quiet", "--scenario", "other.toml"][..],
        &[
            "sweep",
            "--quiet",
            "--scenario",
            "other.toml",
            "--out-dir",
            ".",
        ],
    ] {
        let (code, out, err) = run(dir.path(), args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("holds a log of another scenario of the same name"),
            "{err}"
        );
        assert!(!out.contains("converged"), "refused before solving: {out}");
    }
    assert_eq!(std::fs::read(&log).unwrap(), before);
    // nor a file that is not an rdv log
    std::fs::write(dir.path().join("straight_k1.00.mcap"), b"my notes").unwrap();
    let (code, _, err) = run(dir.path(), &["solve", "--quiet", "--kaggr", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("something other than an rdv log"), "{err}");
    // an explicit --out is the user's choice
    let (code, _, err) = run(
        dir.path(),
        &[
            "solve",
            "--quiet",
            "--scenario",
            "other.toml",
            "--out",
            "straight_k0.50.mcap",
        ],
    );
    assert_eq!(code, 0, "{err}");
}

#[test]
fn flag_errors_name_the_value_and_the_allowed_range() {
    let dir = tempfile::tempdir().unwrap();
    for (args, says) in [
        (
            &["solve", "--kaggr", "-inf"][..],
            "rdv: error: invalid --kaggr = -inf: allowed 0 <= k_aggr <= 1",
        ),
        (
            &["solve", "--max-iter", "1.5"],
            "rdv: error: invalid value '1.5' for '--max-iter <MAX_ITER>': allowed a whole number >= 1",
        ),
        (
            &["solve", "--threads", "99999999999"],
            "rdv: error: invalid --threads = 99999999999: allowed 0 (one per core) to 256",
        ),
        (
            &["solve", "--threads", "two"],
            "rdv: error: invalid value 'two' for '--threads <THREADS>': allowed a whole number from 0 (one per core) to 256",
        ),
        (
            &["simulate", "--seed", "-3"],
            "rdv: error: invalid value '-3' for '--seed <SEED>': allowed a whole number from 0 to 18446744073709551615",
        ),
    ] {
        let (code, _, err) = run(dir.path(), args);
        assert_eq!(code, 2, "{args:?}");
        assert_eq!(err.lines().next().unwrap_or(""), says, "{args:?}: {err}");
    }
}
