//! Scenario files (issue 4): the shipped files equal the core's presets (to
//! the bit), and
//! random mutations of a valid file never crash the tools: each either
//! solves or is rejected with a named error.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use rdv_cli::overrides::{Caller, Overrides};
use rdv_cli::scenario_file::{ScenarioFile, STRAIGHT_TOML, TURN90_TOML};
use rdv_cli::solve::solve_scenario;
use rdv_cli::Error;
use rdv_core::pronto::Settings;
use rdv_core::scenario::Scenario;

#[test]
fn shipped_files_equal_the_core_presets() {
    for (text, preset) in [
        (STRAIGHT_TOML, Scenario::straight()),
        (TURN90_TOML, Scenario::turn90()),
    ] {
        let (sc, settings) = ScenarioFile::parse(text, "test")
            .unwrap()
            .to_core()
            .unwrap();
        assert_eq!(settings, Settings::default());
        assert_eq!(sc, preset);
    }
    // the TOML round trip keeps every value
    let f = ScenarioFile::parse(STRAIGHT_TOML, "test").unwrap();
    assert_eq!(ScenarioFile::parse(&f.to_toml(), "again").unwrap(), f);
}

/// One random edit of a scenario text.
fn mutate(text: &str, op: usize, line: usize, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    if lines.is_empty() {
        return String::new();
    }
    let i = line % lines.len();
    match op % 6 {
        0 => {
            lines.remove(i);
        }
        1 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        2 => {
            // retype or replace the value of a key
            if let Some((k, _)) = lines[i].split_once('=') {
                lines[i] = format!("{k}= {value}");
            }
        }
        3 => {
            // perturb a number
            if let Some((k, v)) = lines[i].split_once('=') {
                let v = v.split('#').next().unwrap_or("").trim();
                if let Ok(x) = v.parse::<f64>() {
                    lines[i] = format!("{k}= {}", x * -3.7 + 1e-3);
                }
            }
        }
        4 => {
            let cut: String = lines.join("\n").chars().take(i * 7).collect();
            return cut;
        }
        _ => {
            lines.insert(i, format!("extra_key = {value}"));
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_scenarios_solve_or_fail_with_a_named_error(
        op in 0usize..6,
        line in 0usize..200,
        value in prop_oneof![
            Just("nan".to_string()), Just("inf".to_string()), Just("-inf".to_string()), Just("1e308".to_string()),
            Just("-1e308".to_string()), Just("\"text\"".to_string()), Just("[1, 2]".to_string()), Just("0".to_string()),
            Just("-5".to_string()), Just("true".to_string()), Just("{ a = 1 }".to_string())
        ],
        turn in any::<bool>(),
    ) {
        let base = if turn { TURN90_TOML } else { STRAIGHT_TOML };
        let text = mutate(base, op, line, &value);
        let result = ScenarioFile::parse(&text, "mutated").and_then(|f| {
            // a tiny budget: this checks robustness, not convergence
            let o = Overrides { max_iterations: Some(2), ..Overrides::default() };
            solve_scenario(&f, &text, 0.5, &o, Caller::CommandLine, &mut |_| {})
        });
        match result {
            Ok(sol) => {
                // whatever the status, a returned trajectory satisfies the dynamics
                if !matches!(sol.outcome.status, rdv_core::pronto::Status::NumericalFailure { .. }) {
                    prop_assert!(sol.dynamics_gap < 1e-9, "gap {:e} ({:?})", sol.dynamics_gap, sol.outcome.status);
                }
            }
            Err(e) => {
                prop_assert_eq!(e.exit_code(), 2, "{}", e);
                let msg = e.to_string();
                prop_assert!(!msg.is_empty());
                if let Error::Input { field, .. } = &e {
                    prop_assert!(!field.is_empty());
                }
            }
        }
    }
}

#[test]
fn the_glide_airspeed_key_defaults_to_v_max_and_is_checked_against_the_limits() {
    let mut f = ScenarioFile::parse(STRAIGHT_TOML, "test").unwrap();
    assert_eq!(f.manoeuvre.glide_airspeed_m_s, None);
    let (sc, _) = f.to_core().unwrap();
    assert_eq!(sc.glide_airspeed, f.limits.airspeed_max_m_s);
    f.manoeuvre.glide_airspeed_m_s = Some(13.8);
    let text = f.to_toml();
    assert!(text.contains("glide_airspeed_m_s = 13.8"), "{text}");
    let back = ScenarioFile::parse(&text, "again").unwrap();
    assert_eq!(back.to_core().unwrap().0.glide_airspeed, 13.8);
    for bad in [25.0, 5.0, f64::NAN] {
        f.manoeuvre.glide_airspeed_m_s = Some(bad);
        let e = f.to_core().unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        assert!(msg.contains("manoeuvre.glide_airspeed_m_s"), "{msg}");
        assert!(msg.contains("airspeed_max"), "{msg}");
    }
}

#[test]
fn the_desired_speed_key_defaults_to_the_descent_and_names_its_refusals() {
    use rdv_core::scenario::DesiredSpeed;
    let mut f = ScenarioFile::parse(STRAIGHT_TOML, "test").unwrap();
    assert_eq!(f.manoeuvre.desired_speed, DesiredSpeed::Descent);
    assert!(!f.to_toml().contains("desired_speed"));
    assert_eq!(f.to_core().unwrap().0.desired_speed, DesiredSpeed::Descent);
    // the file spells each rule by its core name, and reads it back
    for d in DesiredSpeed::ALL.into_iter().skip(1) {
        f.manoeuvre.desired_speed = d;
        let text = f.to_toml();
        let key = format!("desired_speed = \"{}\"", d.name());
        assert!(text.contains(&key), "{text}");
        let back = ScenarioFile::parse(&text, "again").unwrap();
        assert_eq!(back.to_core().unwrap().0.desired_speed, d);
    }
    f.manoeuvre.desired_speed = DesiredSpeed::RoadLimited;
    let text = f.to_toml();
    assert!(text.contains("desired_speed = \"road_limited\""), "{text}");
    let back = ScenarioFile::parse(&text, "again").unwrap();
    assert_eq!(
        back.to_core().unwrap().0.desired_speed,
        DesiredSpeed::RoadLimited
    );
    let led = ScenarioFile::parse(&text.replace("road_limited", "vehicle_limited"), "led");
    assert_eq!(
        led.unwrap().to_core().unwrap().0.desired_speed,
        DesiredSpeed::VehicleLimited
    );
    let e = ScenarioFile::parse(&text.replace("road_limited", "fast"), "bad").unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(
        msg.contains("desired_speed")
            && msg.contains("road_limited")
            && msg.contains("vehicle_limited"),
        "{msg}"
    );
    // the road-limited curve is integrated over 1024 s
    let long = text.replace("tail_s = 20.0", "horizon_s = 1500.0");
    assert!(long.contains("horizon_s = 1500.0"), "{long}");
    let e = ScenarioFile::parse(&long, "long")
        .unwrap()
        .to_core()
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("grid.horizon_s") && msg.contains("1024 s"),
        "{msg}"
    );
}
