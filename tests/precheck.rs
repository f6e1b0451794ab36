//! The feasibility pre-check end to end (issue 22): the scenarios that used
//! to fail only by solving (or to "converge" on a violation) are each
//! explained before solving, by `rdv check` and `rdv solve`, with exit 2
//! and nothing written; a solve made anyway (`--no-precheck`) reports the
//! truthful status; and a road that passes it converges.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use std::path::Path;

fn rdv() -> Command {
    Command::cargo_bin("rdv").unwrap()
}

fn straight_with(edits: &[(&str, &str)]) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/straight.toml");
    let mut s = std::fs::read_to_string(path).unwrap();
    for (from, to) in edits {
        assert!(s.contains(from), "{from}");
        s = s.replacen(from, to, 1);
    }
    s
}

const ROAD: &str = "[[ugv.path]]                  # longer than the UGV drives within any horizon
type = \"straight\"
length_m = 5000.0
";

/// The straight scenario on a road of `arcs` arcs of 1 deg, radius 100 m,
/// after a straight of `lead_in` m (none if 0), with 1 m transitions.
fn arcs(arcs: usize, lead_in: f64) -> String {
    let mut road = String::new();
    if lead_in > 0.0 {
        road += &format!("[[ugv.path]]\ntype = \"straight\"\nlength_m = {lead_in}\n\n");
    }
    for _ in 0..arcs {
        road += "[[ugv.path]]\ntype = \"arc\"\nradius_m = 100.0\nangle_deg = 1.0\n\n";
    }
    road += "[[ugv.path]]\ntype = \"straight\"\nlength_m = 5000.0\n";
    straight_with(&[
        (ROAD, &road),
        (
            "curvature_transition_m = 10.0",
            "curvature_transition_m = 1.0",
        ),
    ])
}

/// An 11 m/s tailwind along the 45-degree course: 7 m/s of air at the start.
fn tailwind() -> String {
    straight_with(&[
        ("north_m_s = -4.33", "north_m_s = 7.7782"),
        ("east_m_s = 2.5", "east_m_s = 7.7782"),
    ])
}

/// `rdv check` of `text` exits 0; returns the directory holding it as
/// `s.toml` and the check's report.
fn accepted(text: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), text).unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["check", "s.toml"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    (dir, stdout)
}

/// `rdv check` and `rdv solve` of `text` both exit 2 with every phrase of
/// `says` in the message, and the solve writes nothing.
fn rejected(text: &str, says: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, text).unwrap();
    let out = rdv().arg("check").arg(&file).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(stdout.contains("FAIL"), "{stdout}");
    let out = rdv()
        .current_dir(dir.path())
        .args([
            "solve",
            "--quiet",
            "--scenario",
            "s.toml",
            "--out",
            "s.mcap",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("fails the feasibility pre-check"),
        "{stderr}"
    );
    for s in says {
        assert!(stderr.contains(s), "{s}: {stderr}");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "only the scenario: {left:?}");
}

#[test]
fn an_eleven_metre_tailwind_is_rejected_at_the_start_and_at_the_touchdown() {
    rejected(
        &tailwind(),
        &[
            "start airspeed is 7.0 m/s, below the stall speed 11.4 m/s",
            "uav_initial.ground_speed_m_s between 23.0 and 31.0 m/s",
            "manoeuvre.final_speed_m_s = 13.8 gives an airspeed of 2.8 m/s",
        ],
    );
}

#[test]
fn a_horizon_short_of_the_rendezvous_is_rejected_with_the_horizon_it_needs() {
    rejected(
        &straight_with(&[("tail_s = 20.0", "horizon_s = 60.0")]),
        &[
            "the horizon 60.0 s ends before the predicted rendezvous",
            "set grid.horizon_s at least 116.1 s",
        ],
    );
}

#[test]
fn a_start_below_the_stall_speed_is_rejected() {
    rejected(
        &straight_with(&[("ground_speed_m_s = 18.0", "ground_speed_m_s = 5.0")]),
        &["start airspeed is 7.9 m/s, below the stall speed 11.4 m/s"],
    );
}

#[test]
fn a_500_metre_start_height_is_rejected_at_k_half_and_names_the_descent_distance() {
    rejected(
        &straight_with(&[("down_m = -50.0", "down_m = -500.0")]),
        &[
            "steeper than limits.flight_path_min_deg = -6.0",
            "manoeuvre.descent_distance_max_m at least",
        ],
    );
}

/// The road of 31 one-degree arcs from the start asks 3.24 m/s^2 at the
/// UGV's first knot: rejected. Solved anyway, it no longer "converges"
/// with a decrement of 4e21 and six constraints violated: it is
/// `infeasible`, exit 3.
#[test]
fn a_road_of_31_arcs_from_the_start_is_rejected_and_solved_anyway_is_infeasible() {
    let text = arcs(31, 0.0);
    rejected(
        &text,
        &[
            "ugv.path[0]: the UGV starts on a curve",
            "start at most 17.3 m/s",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), &text).unwrap();
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--quiet", "--no-precheck", "--summary-json", "-"])
        .args(["--scenario", "s.toml", "--out", "s.mcap"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["status"], "infeasible", "{s}");
    assert_eq!(s["converged"], false);
    assert!(!s["violations"].as_array().unwrap().is_empty(), "{s}");
    assert!(
        stderr.contains("not converged to a feasible trajectory"),
        "{stderr}"
    );
}

/// The same 30 arcs after 100 m of straight pass the pre-check (a warning:
/// the UGV must slow below the planned 18 m/s) and converge with every
/// constraint met.
#[test]
fn the_same_arcs_after_a_straight_converge_with_every_constraint_met() {
    let (dir, stdout) = accepted(&arcs(30, 100.0));
    assert!(
        stdout.contains("warning ugv.path[1]: at the planned speed"),
        "{stdout}"
    );
    let out = rdv()
        .current_dir(dir.path())
        .args(["solve", "--quiet", "--summary-json", "-"])
        .args(["--scenario", "s.toml", "--out", "s.mcap"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["status"], "converged", "{s}");
    assert!(s["violations"].as_array().unwrap().is_empty(), "{s}");
    assert!(s["newton_decrement"].as_f64().unwrap() < 1e-6, "{s}");
}

#[test]
fn check_prints_every_check_and_the_paper_scenarios_pass() {
    // turn90: its start, its cruise and the desired curve's first knot
    // (one 22.5 m/s into the headwind), and its turn at the planned speed
    for (name, warnings) in [("straight", 0), ("turn90", 4)] {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"));
        let out = rdv().arg("check").arg(&path).output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{stdout}");
        assert_eq!(
            stdout.matches("\n  ok      ").count() + stdout.matches("\n  warning ").count(),
            rdv_core::assessment::CHECKS,
            "{stdout}"
        );
        assert_eq!(stdout.matches("\n  warning ").count(), warnings, "{stdout}");
    }
}

/// The envelope family's case 181 as first generated (242 m, `s_f` 2775 m,
/// 0.6 m/s of sinking air, `k_aggr` 0.97): the pre-check used to count the
/// sinking air as carrying the UAV
/// down and passed its descent (-2.41 deg of air-mass path against a
/// -3.31 deg glide), yet its optimum glides at zero thrust in S-turns for
/// 205 s. model.md §2 keeps no air-mass sink: the solves with the vertical
/// wind at +0.6, 0 and -0.6 m/s all do (docs/envelope.md). The check now
/// warns in every one.
#[test]
fn a_descent_steeper_than_the_models_glide_warns_whatever_the_vertical_wind() {
    use rdv_core::assessment::{assess, CheckKind, Verdict};
    let mut case =
        rdv_cli::family::case(22, 181, 0.1, rdv_cli::family::DesiredCurve::Paper).unwrap();
    case.file.manoeuvre.descent_distance_max_m = 2774.7269949326114;
    for down in [case.file.wind.down_m_s, 0.0, -case.file.wind.down_m_s] {
        let mut file = case.file.clone();
        file.wind.down_m_s = down;
        let (core, _) = file.to_core().unwrap();
        let a = assess(&core, case.k_aggr);
        assert!(a.passed(), "{down}: {a:?}");
        let c = a
            .checks
            .iter()
            .find(|c| c.kind == CheckKind::DescentInWind)
            .unwrap();
        assert_eq!(c.verdict, Verdict::Warning, "{down}: {c:?}");
        // -4.51 deg asked over the ground, -3.31 deg of glide at 15.2 m/s
        assert!((c.value.to_degrees() + 4.51).abs() < 0.01, "{c:?}");
        assert!((c.allowed[0].to_degrees() + 3.31).abs() < 0.05, "{c:?}");
    }
}

/// A 5.5 m/s headwind: the scenario's own touchdown (13.8 m/s, airspeed
/// 19.3 m/s) passes, so `rdv check` and `rdv solve` accept it, but the
/// onboard loop's plans touch down 1.8 m/s faster (airspeed 21.1 m/s,
/// over 20), and `rdv simulate` refuses it, exit 2, naming both keys
/// and writing nothing.
#[test]
fn simulate_checks_the_loops_touchdown_speed_with_its_margin() {
    let text = straight_with(&[
        ("north_m_s = -4.33", "north_m_s = -3.8891"),
        ("east_m_s = 2.5", "east_m_s = -3.8891"),
    ]);
    let (dir, _) = accepted(&text);
    let out = rdv()
        .current_dir(dir.path())
        .args(["simulate", "--scenario", "s.toml", "--out", "s.mcap"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for says in [
        "fails the feasibility pre-check",
        "manoeuvre.final_speed_m_s = 15.6",
        "(13.8 m/s in the file) plus [onboard] final_speed_margin_m_s (1.8 m/s)",
    ] {
        assert!(stderr.contains(says), "{says}: {stderr}");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "only the scenario: {left:?}");
}
