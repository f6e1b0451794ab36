//! End-to-end tests of `rdv campaign`: the same table on one and two jobs
//! and after an interruption and `--resume`, the replay command flying an
//! episode again to the last bit, and bad dispersion files refused with
//! the key named. A short scenario (`t_m` = 10 s) keeps the flights cheap.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::run;
use std::path::Path;

/// The straight scenario with a 10 s cruise before the manoeuvre.
fn short_scenario(dir: &Path) {
    let text = rdv_cli::scenario_file::STRAIGHT_TOML
        .replace("start_time_s = 50.0 ", "start_time_s = 10.0 ");
    assert!(text.contains("start_time_s = 10.0"));
    std::fs::write(dir.join("short.toml"), text).unwrap();
}

/// A table's rows without its wall-clock columns.
fn rows_without_timing(path: &Path) -> Vec<Vec<String>> {
    let timing = rdv_cli::campaign::episode::TIMING_COLUMNS;
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            rec.unwrap()
                .iter()
                .zip(&header)
                .filter(|(_, h)| !timing.contains(&h.as_str()))
                .map(|(c, _)| c.to_string())
                .collect()
        })
        .collect()
}

const EPISODES: &str = "20";

#[test]
fn one_job_two_jobs_and_a_resumed_run_give_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    short_scenario(d);
    let base = [
        "campaign",
        "--scenario",
        "short.toml",
        "--episodes",
        EPISODES,
        "--seed",
        "11",
    ];
    let with = |extra: &[&'static str]| [&base[..], extra].concat();
    let (code, out, err) = run(
        d,
        &with(&["--jobs", "1", "--out-dir", "one", "--keep-logs", "none"]),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("campaign        20 episodes of straight, seed 11"),
        "{out}"
    );
    let (code, _, err) = run(d, &with(&["--jobs", "2", "--out-dir", "two"]));
    assert_eq!(code, 0, "{err}");
    let one = rows_without_timing(&d.join("one/episodes.csv"));
    assert_eq!(one.len(), 20);
    let episodes: Vec<&str> = one.iter().map(|r| r[0].as_str()).collect();
    let expected: Vec<String> = (0..20).map(|i| i.to_string()).collect();
    assert_eq!(episodes, expected, "in episode order");
    assert_eq!(
        one,
        rows_without_timing(&d.join("two/episodes.csv")),
        "jobs 1 and 2"
    );
    // --keep-logs worst: the ten worst episodes flown again (their rows
    // checked to the bit) and logged
    assert_eq!(common::files_in(&d.join("two/logs")).len(), 10);

    // interrupted after a few rows, then resumed
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("rdv"))
        .current_dir(d)
        .args(with(&[
            "--jobs",
            "2",
            "--out-dir",
            "cut",
            "--keep-logs",
            "none",
            "--quiet",
        ]))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let table = d.join("cut/episodes.csv");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&table).map_or(0, |t| t.lines().count()) < 5 {
        assert!(start.elapsed().as_secs() < 300, "no rows appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let kept = rows_without_timing(&table).len();
    assert!((4..20).contains(&kept), "{kept} rows kept");
    assert!(!d.join("cut/summary.json").exists());
    let (code, _, err) = run(
        d,
        &["campaign", "--scenario", "short.toml", "--out-dir", "cut"],
    );
    assert_eq!(code, 2, "a campaign is not started over another");
    assert!(err.contains("resume it with --resume cut"), "{err}");
    let (code, out, err) = run(d, &["campaign", "--resume", "cut", "--jobs", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("20 episodes"), "{out}");
    assert_eq!(one, rows_without_timing(&table), "resumed: the same table");
    let summary = |name: &str| {
        let mut v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        for k in ["replan_median_s", "replan_max_s"] {
            v[k] = serde_json::Value::Null;
        }
        for w in v["worst"].as_array_mut().unwrap() {
            w["replay"] = serde_json::Value::Null;
        }
        v
    };
    assert_eq!(summary("one"), summary("cut"), "the summary too");

    // the worst episode's replay command flies it again to the last bit
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("two/summary.json")).unwrap())
            .unwrap();
    let replay = s["worst"][0]["replay"].as_str().unwrap();
    let episode: usize = s["worst"][0]["episode"].as_u64().unwrap() as usize;
    let mut args: Vec<&str> = replay.split(' ').skip(1).collect();
    args.extend(["--out", "replay.mcap", "--summary-json", "-"]);
    let (_, out, err) = run(d, &args);
    let sim: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {err}"));
    let header: Vec<String> = csv::Reader::from_path(d.join("two/episodes.csv"))
        .unwrap()
        .headers()
        .unwrap()
        .iter()
        .map(String::from)
        .collect();
    let row = &one[episode];
    let cell = |name: &str| row[header.iter().position(|h| h == name).unwrap()].clone();
    assert_eq!(sim["outcome"].as_str().unwrap(), cell("outcome"));
    assert_eq!(
        sim["simulation"]["seed"].as_u64().unwrap().to_string(),
        cell("seed")
    );
    match sim["touchdown"]["e_x_m"].as_f64() {
        Some(e_x) => assert_eq!(e_x.to_string(), cell("e_x_m")),
        None => assert_eq!(cell("e_x_m"), ""),
    }
}

#[test]
fn bad_dispersion_files_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = [
        (
            "uav_height_error_m = { normal = { mean = 0.0, sd = -2.0 } }",
            "dispersions.uav_height_error_m.normal.sd = -2",
        ),
        (
            "k_aggr = { uniform = { lo = 1.0, hi = 0.0 } }",
            "dispersions.k_aggr: uniform lo = 1 > hi = 0",
        ),
        (
            "k_aggr = { lognormal = { mu = 0.0 } }",
            "unknown distribution `lognormal`",
        ),
        (
            "wind_speed = { fixed = 3.0 }",
            "unknown key dispersions.wind_speed",
        ),
    ];
    for (i, (body, message)) in cases.iter().enumerate() {
        let name = format!("bad{i}.toml");
        std::fs::write(d.join(&name), format!("[dispersions]\n{body}\n")).unwrap();
        let out_dir = format!("out{i}");
        let (code, _, err) = run(
            d,
            &["campaign", "--dispersions", &name, "--out-dir", &out_dir],
        );
        assert_eq!(code, 2, "{body}: {err}");
        assert!(err.contains(message), "{body}: {err}");
        assert!(!d.join(&out_dir).exists(), "nothing written for {body}");
    }
    let (code, _, err) = run(d, &["campaign", "--resume", "nowhere"]);
    assert_eq!(code, 2);
    assert!(err.contains("nowhere/campaign.toml"), "{err}");
    // the printed default file is a valid dispersion file
    let (code, out, _) = run(d, &["campaign", "--print-dispersions"]);
    assert_eq!(code, 0);
    assert!(rdv_cli::campaign::dispersions::Dispersions::parse(&out, "printed").is_ok());
}

/// The reference light campaign: the straight scenario and the text of
/// its dispersion file.
fn light_campaign() -> (rdv_cli::scenario_file::ScenarioFile, String) {
    reference_campaign("straight", "straight_light")
}

/// `scenarios/{scenario}.toml` and the text of
/// `scenarios/campaigns/{dispersions}.toml`.
fn reference_campaign(
    scenario: &str,
    dispersions: &str,
) -> (rdv_cli::scenario_file::ScenarioFile, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join(format!("scenarios/{scenario}.toml"));
    let (base, _) = rdv_cli::scenario_file::ScenarioFile::load(&file).unwrap();
    let file = root.join(format!("scenarios/campaigns/{dispersions}.toml"));
    (base, std::fs::read_to_string(file).unwrap())
}

/// `base` with its `[onboard] final_speed_margin_m_s` set to `margin`.
fn with_margin(
    mut base: rdv_cli::scenario_file::ScenarioFile,
    margin: f64,
) -> rdv_cli::scenario_file::ScenarioFile {
    let mut onboard = base.onboard.clone().unwrap_or_default();
    onboard.final_speed_margin_m_s = margin;
    base.onboard = Some(onboard);
    base
}

/// `text`, a reference dispersion file (whose replans take the default
/// eight steps), with `replan_steps` fixed at `steps`.
fn with_replan_steps(text: &str, steps: usize) -> String {
    let default = "replan_steps           = { fixed = 8 }";
    assert!(text.contains(default));
    text.replace(
        default,
        &format!("replan_steps           = {{ fixed = {steps} }}"),
    )
}

/// The straight scenario and the reference moderate dispersions.
fn moderate_campaign() -> (
    rdv_cli::scenario_file::ScenarioFile,
    rdv_cli::campaign::dispersions::Dispersions,
) {
    let (base, text) = reference_campaign("straight", "straight_moderate");
    let d = rdv_cli::campaign::dispersions::Dispersions::parse(&text, "straight_moderate.toml");
    (base, d.unwrap())
}

/// Moderate episodes 2, 14 and 18 (seed 1) miss when the loop's plans
/// touch down at the scenario's `v_f`, 13.8 m/s (on speed, sink rate, and
/// the ground in a go-around): near the deck the turbulence takes the
/// airspeed under the 11.7 m/s at which the lift coefficient's bound holds
/// the weight, and the UAV sinks. With the default margin of 1.8 m/s they
/// land (docs/campaign.md, "An approach speed margin").
#[test]
fn moderate_episodes_that_missed_at_the_scenarios_final_speed_land_with_the_margin() {
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, d) = moderate_campaign();
    let bare = with_margin(base.clone(), 0.0);
    for episode in [2, 14, 18] {
        let (row, _) = fly(&bare, &d, 1, episode).unwrap();
        assert_eq!(row.outcome, Outcome::Missed, "{episode}: {}", row.reason);
        let (row, _) = fly(&base, &d, 1, episode).unwrap();
        assert_eq!(row.outcome, Outcome::Landed, "{episode}: {}", row.reason);
    }
}

/// Episodes 2, 127 and 186 of the reference moderate campaign (seed 1)
/// aborted after three failed replans 9 to 12 s into the flight: each
/// replan kept the gains the first plan's linearisation gave, and about the
/// replanned landing they no longer stabilised the projection of the start,
/// which left the finite numbers 70 to 110 s ahead. Each replan now
/// computes its own; they fly every replan (docs/campaign.md, "Replans
/// compute their own gains").
#[test]
fn moderate_episodes_that_failed_three_replans_fly_every_replan() {
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, d) = moderate_campaign();
    for episode in [2, 127, 186] {
        let (row, _) = fly(&base, &d, 1, episode).unwrap();
        assert_eq!(row.replans[1], 0, "{episode}: failed replans");
        assert_ne!(row.outcome, Outcome::Aborted, "{episode}: {}", row.reason);
        assert!(row.replans[0] > 100, "{episode}: {:?}", row.replans);
    }
}

/// Episodes 1 and 85 of the reference light campaign (seed 1) abort after
/// three failed replans with one real-time Newton step per replan, and
/// land with the default of eight (three until "Eight replan steps" in
/// docs/campaign.md; they landed with three too; "Replans compute
/// their own gains"; until then it was episodes 5 and 19, which land with
/// one step now).
#[test]
fn the_default_replan_steps_land_episodes_one_step_aborted() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, text) = light_campaign();
    let one_step = with_replan_steps(&text, 1);
    let default = Dispersions::parse(&text, "straight_light.toml").unwrap();
    let one = Dispersions::parse(&one_step, "one step").unwrap();
    for episode in [1, 85] {
        let (row, _) = fly(&base, &one, 1, episode).unwrap();
        assert_eq!(row.outcome, Outcome::Aborted, "{episode}: {}", row.reason);
        assert_eq!(row.reason, "3 replans in a row failed");
        let (row, _) = fly(&base, &default, 1, episode).unwrap();
        assert_eq!(row.outcome, Outcome::Landed, "{episode}: {}", row.reason);
    }
}

/// An episode whose first plan is not flown is a safe abort, and its row
/// reports that solve's status and the iterations it took, not 0. Light
/// episode 1 (seed 1) with a tolerance below what round-off lets the
/// decrement reach (1e-30) stalls at its last stage; with
/// `max_relative_decrement` at 1e-30 too, that stall is not near enough
/// its optimum to be flown. (Real episodes did this until 2026-12-24:
/// light 53, then turn90 light 1; both converge now.)
#[test]
fn a_first_plan_not_flown_reports_its_status_and_iterations() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (mut base, text) = light_campaign();
    base.solver.tolerance = 1e-30;
    let mut onboard = base.onboard.clone().unwrap_or_default();
    onboard.max_relative_decrement = 1e-30;
    base.onboard = Some(onboard);
    let d = Dispersions::parse(&text, "straight_light.toml").unwrap();
    let (row, sim) = fly(&base, &d, 1, 1).unwrap();
    assert_eq!(row.outcome, Outcome::Aborted);
    assert_eq!(
        row.reason,
        "the first plan did not converge (stalled): not engaged"
    );
    assert_eq!(row.first_plan.0, "stalled");
    // rows before 2026-12-24 said 0
    assert!(row.first_plan.1 >= 5, "{:?}", row.first_plan);
    assert!(sim.is_none());
}

/// Light episodes 53 and 964 (seed 1) start above the airspeed limit. The
/// feasibility phase once let the least violation lean on inputs beyond
/// their limits (in 964 the roll rate at the start, 0.66 rad/s over), and
/// the state bounds moved to it could not be met with lawful inputs: the
/// first plans ended `stalled` and `infeasible`, and the episodes aborted
/// before engaging. Their first plans now converge and the episodes fly.
#[test]
fn first_plans_that_start_above_the_airspeed_limit_converge() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::fly;
    let (base, text) = light_campaign();
    let d = Dispersions::parse(&text, "straight_light.toml").unwrap();
    for episode in [53, 964] {
        let (row, sim) = fly(&base, &d, 1, episode).unwrap();
        assert_eq!(row.first_plan.0, "converged", "{episode}: {}", row.reason);
        assert!(sim.is_some(), "{episode}: {}", row.reason);
    }
}

/// Light episode 13 (seed 1) meets a gust in its last two seconds that
/// puts the UAV below the plan, and a replan below 2 m takes that sink as
/// its start. Committed at 0.5 m (the default until 2026-12-24) it misses:
/// it touched down sinking too fast until replans computed their own
/// gains; then its plan predicted a miss below 2 m and the go-around from
/// there touched the ground; with eight replan steps it touches down
/// sinking too fast again. Committed at the default 2 m,
/// the tracking flies the plan in force to touchdown and it lands
/// (docs/campaign.md, "No replans below the commit height"). Both with the
/// plans at the scenario's own final speed (margin 0): the default margin
/// lands the episode at either commit height.
#[test]
fn below_the_commit_height_the_plan_in_force_is_flown_to_touchdown() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, text) = light_campaign();
    let base = with_margin(base, 0.0);
    let d = Dispersions::parse(&text, "straight_light.toml").unwrap();
    let mut low = base.clone();
    let mut onboard = low.onboard.clone().unwrap_or_default();
    assert_eq!(onboard.commit_height_m, 2.0);
    onboard.commit_height_m = 0.5;
    low.onboard = Some(onboard);
    let (row, _) = fly(&low, &d, 1, 13).unwrap();
    assert_eq!(row.outcome, Outcome::Missed, "{}", row.reason);
    assert_eq!(row.reason, "touched down outside the sink rate tolerance");
    let (row, _) = fly(&base, &d, 1, 13).unwrap();
    assert_eq!(row.outcome, Outcome::Landed, "{}", row.reason);
    let sink = row.touchdown.map(|t| t[5]);
    assert!(sink.is_some_and(|s| s < 1.0), "sink rate {sink:?} m/s");
}

/// turn90 light episode 2 (seed 1) aborts with three real-time Newton
/// steps a replan: after the UGV's 35 m turn, tighter than the UAV's, each
/// replan is far from its optimum (decrements of 900 to 3e6) and flies the
/// error out to 10 to 20 m, and three replans in a row fail. With the
/// default of eight it lands (docs/campaign.md, "Eight replan steps").
/// Episode 11 also aborted with three (a predicted lateral miss) until
/// slow full steps took Newton's full curvature (solver.md §3): its first
/// plan changed, and it lands with three as well.
#[test]
fn a_turn90_episode_that_aborted_with_three_replan_steps_lands_with_eight() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, text) = reference_campaign("turn90", "turn90_light");
    let three = with_replan_steps(&text, 3);
    assert_ne!(three, text);
    let eight = Dispersions::parse(&text, "turn90_light.toml").unwrap();
    let three = Dispersions::parse(&three, "three steps").unwrap();
    let (row, _) = fly(&base, &three, 1, 2).unwrap();
    assert_eq!(row.outcome, Outcome::Aborted, "{}", row.reason);
    assert_eq!(row.reason, "3 replans in a row failed");
    let (row, _) = fly(&base, &eight, 1, 2).unwrap();
    assert_eq!(row.outcome, Outcome::Landed, "{}", row.reason);
}

/// turn90 light episodes 36 and 56 (seed 1): the first plan stalls in
/// the last barrier stage with a barrier of 1.1e4 and 1.3e4 on a cost of
/// 450, from violations of 1.0 % of a constraint's range at `delta` 4e-7.
/// Judged by its barrier alone it was no plan and the loop never engaged;
/// it keeps every violation within `SLIGHT_VIOLATION` and is flown
/// (docs/campaign.md, "Slight violations flown").
#[test]
fn turn90_first_plans_stalled_on_slight_violations_engage_the_loop() {
    use rdv_cli::campaign::dispersions::Dispersions;
    use rdv_cli::campaign::episode::{fly, Outcome};
    let (base, text) = reference_campaign("turn90", "turn90_light");
    let d = Dispersions::parse(&text, "turn90_light.toml").unwrap();
    for episode in [36, 56] {
        let (row, sim) = fly(&base, &d, 1, episode).unwrap();
        assert_eq!(row.first_plan.0, "stalled", "{episode}");
        assert!(sim.is_some(), "{episode}: {}", row.reason);
        assert_eq!(row.outcome, Outcome::Landed, "{episode}: {}", row.reason);
    }
}

/// The reference dispersion files are what `rdv campaign
/// --print-dispersions` prints for their scenario (the moderate one with
/// its turbulence level), so a changed default reaches them.
#[test]
fn the_reference_dispersion_files_are_the_printed_defaults() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (scenario, dispersions) in [
        ("straight", "straight_light"),
        ("straight", "straight_moderate"),
        ("turn90", "turn90_light"),
    ] {
        let file = format!("scenarios/{scenario}.toml");
        let (code, printed, err) = run(
            &root,
            &["campaign", "--print-dispersions", "--scenario", &file],
        );
        assert_eq!(code, 0, "{err}");
        let (_, shipped) = reference_campaign(scenario, dispersions);
        let printed = if dispersions.ends_with("moderate") {
            printed.replace(
                "turbulence             = { fixed = \"light\" }                      #",
                "turbulence             = { fixed = \"moderate\" }                    #",
            )
        } else {
            printed
        };
        assert_eq!(printed, shipped, "{dispersions}");
    }
}
