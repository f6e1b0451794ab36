//! Closed-loop flights (issue 24): consistency without disturbances, landings
//! in light turbulence, turn90's safe outcome, crafted faults, determinism
//! and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rdv_cli::log::sim::sim_mcap_bytes;
use rdv_cli::overrides::Caller;
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::sim::config::{
    GustEntry, Level, ReplanKind, ShearKind, SimulationSection, UgvFaultEntry,
};
use rdv_cli::sim::flight::FlightOutcome;
use rdv_cli::sim::summary::SimSummary;
use rdv_cli::sim::{simulate, SimOverrides, Simulation};
use rdv_cli::summary::Timing;

fn builtin(name: &str) -> (ScenarioFile, String) {
    let (f, t) = ScenarioFile::builtin(name).unwrap();
    (f, t.to_string())
}

/// No turbulence, no shear, exact sensors and wind estimate, a UGV that
/// does what it is told.
fn calm(mut f: ScenarioFile) -> ScenarioFile {
    f.simulation = Some(SimulationSection {
        turbulence: Level::None,
        shear: ShearKind::None,
        position_noise_m: 0.0,
        velocity_noise_m_s: 0.0,
        roll_noise_deg: 0.0,
        ugv_arc_noise_m: 0.0,
        ugv_speed_noise_m_s: 0.0,
        wind_estimate_time_s: 0.0,
        ugv_lag_s: 0.0,
        ugv_accel_noise_m_s2: 0.0,
        ..SimulationSection::default()
    });
    f
}

fn fly(f: &ScenarioFile, k: f64, o: SimOverrides) -> Simulation {
    simulate(f, "", k, &o, Caller::CommandLine).unwrap()
}

/// Without disturbances the flown touchdown is the plan's: within 5 cm and
/// 0.05 s, with and without replanning.
#[test]
fn without_disturbances_the_flight_lands_where_the_plan_does() {
    let (f, _) = builtin("straight");
    let f = calm(f);
    for replan in [ReplanKind::Off, ReplanKind::RealTime] {
        let o = SimOverrides {
            replan: Some(replan),
            ..Default::default()
        };
        let sim = fly(&f, 0.5, o);
        let fl = &sim.flight;
        assert_eq!(fl.outcome, FlightOutcome::Landed, "{replan:?}");
        // the loop's first plan and what it predicted
        let planned = rdv_core::solution::rendezvous(&fl.problem, &plan_knots(&sim)).unwrap();
        let td = fl.touchdown.unwrap();
        let (dt, dx, dy) = (
            td.time - planned.time,
            td.e_x - planned.e_x,
            td.e_y - planned.e_y,
        );
        eprintln!(
            "{replan:?}: touchdown {:.3} s after the plan's, e_x {dx:+.4} m, e_y {dy:+.4} m",
            dt
        );
        assert!(
            dt.abs() < 0.05 && (dx * dx + dy * dy).sqrt() < 0.05,
            "{replan:?}: {td:?} against {planned:?}"
        );
    }
}

/// The loop's plans touch down at the scenario's `v_f` plus
/// `[onboard] final_speed_margin_m_s` (default 1.8 m/s): the desired
/// curve ends at that speed, and in calm air the UGV's speed at the flown
/// touchdown rises with the margin, by the margin to within 0.2 m/s.
#[test]
fn the_loops_plans_touch_down_at_the_final_speed_plus_its_margin() {
    let (f, _) = builtin("straight");
    let mut f = calm(f);
    let v_f = f.to_core().unwrap().0.v_f;
    let defaults = f.onboard.clone().unwrap_or_default();
    let mut speeds = vec![];
    for margin in [Some(0.0), Some(1.0), None] {
        let mut onboard = defaults.clone();
        if let Some(m) = margin {
            onboard.final_speed_margin_m_s = m;
        }
        let margin = onboard.final_speed_margin_m_s;
        f.onboard = Some(onboard);
        let sim = fly(&f, 0.5, SimOverrides::default());
        let fl = &sim.flight;
        assert_eq!(fl.problem.descent.spec.v_f, v_f + margin);
        assert_eq!(fl.outcome, FlightOutcome::Landed, "{margin}");
        // the touchdown's time is after t_m, the samples' from the start;
        // the flight ends at the touchdown
        let t = fl.touchdown.unwrap().time + fl.problem.descent.spec.t_m;
        let s = fl.samples.iter().rfind(|s| s.t <= t).unwrap();
        assert!(
            t - s.t < 0.1,
            "last sample {} s before the touchdown",
            t - s.t
        );
        speeds.push((margin, s.x[rdv_core::model::state::VG]));
    }
    eprintln!("margin, UGV speed at touchdown [m/s]: {speeds:?}");
    assert_eq!(speeds[2].0, rdv_cli::sim::config::FINAL_SPEED_MARGIN);
    assert_eq!(speeds[2].0, 1.8);
    let (m0, v0) = speeds[0];
    for &(m, v) in &speeds[1..] {
        assert!(((v - v0) - (m - m0)).abs() < 0.2, "{speeds:?}");
    }
}

/// The first plan's knots, rebuilt from its logged path: the flight keeps
/// its problem; re-solving it gives the same plan (the solver is deterministic).
fn plan_knots(sim: &Simulation) -> Vec<rdv_core::pronto::Knot> {
    let p = sim.flight.problem;
    let mut knots = vec![rdv_core::pronto::Knot::default(); p.knots()];
    let mut ws = rdv_core::pronto::Workspace::new(&mut knots, &mut []);
    let (_, settings) = sim.scenario.to_core().unwrap();
    let out = rdv_core::pronto::solve(&p, &settings, &mut ws, &mut rdv_core::pronto::Silent);
    assert_eq!(out.status, sim.flight.first_plan.status);
    knots
}

/// Straight `k_aggr = 0.5` in light turbulence, seeds 1 to 20, real-time
/// replans of one Newton step every second: every flight lands.
#[test]
fn straight_in_light_turbulence_lands_on_seeds_1_to_20() {
    let (f, _) = builtin("straight");
    let worst = std::sync::Mutex::new((0.0f64, 0u64));
    std::thread::scope(|s| {
        for half in [0u64, 1] {
            let (f, worst) = (&f, &worst);
            s.spawn(move || {
                for seed in (1..=20).filter(|s| s % 2 == half) {
                    let o = SimOverrides {
                        turbulence: Some(Level::Light),
                        seed: Some(seed),
                        ..Default::default()
                    };
                    let fl = fly(f, 0.5, o).flight;
                    assert_eq!(
                        fl.outcome,
                        FlightOutcome::Landed,
                        "seed {seed}: {:?} {:?}",
                        fl.outcome,
                        fl.touchdown
                    );
                    let td = fl.touchdown.unwrap();
                    let e = (td.e_x * td.e_x + td.e_y * td.e_y).sqrt();
                    let mut w = worst.lock().unwrap();
                    if e > w.0 {
                        *w = (e, seed);
                    }
                }
            });
        }
    });
    let (e, seed) = *worst.lock().unwrap();
    eprintln!("largest touchdown position error {e:.3} m (seed {seed})");
    assert!(e <= 0.5);
}

/// The start of campaign episode 1 (`rdv campaign --seed 1`, straight,
/// light dispersions), with a tolerance below what round-off lets the
/// decrement reach (1e-30): the loop's first solve, with its own weights,
/// ends `stalled` at its last stage with a Newton decrement far inside
/// `max_relative_decrement` of its merit, so the loop engages and flies it
/// without disturbances to a touchdown instead of refusing to start
/// (docs/campaign-history.md). Until 2026-12-24 that start stalled at the
/// default tolerance; it converges since the docking constraint is scaled
/// by its bound.
#[test]
fn a_first_plan_that_stalls_near_its_optimum_is_flown() {
    let (f, _) = builtin("straight");
    let mut f = calm(f);
    f.solver.tolerance = 1e-30;
    let a = &mut f.uav_initial;
    (a.north_m, a.east_m, a.down_m) = (-8.228312, 5.431471, -49.65812);
    (a.ground_speed_m_s, a.course_deg) = (18.922966, 46.736262);
    f.ugv.speed_m_s = 17.398309;
    let sim = fly(&f, 0.5, SimOverrides::default());
    let fl = &sim.flight;
    let first = &fl.first_plan;
    assert_eq!(first.status, rdv_core::pronto::Status::Stalled);
    let merit = (first.cost + first.barrier).abs();
    assert!(first.decrement < 0.5 * merit, "{first:?}");
    assert_eq!(fl.outcome, FlightOutcome::Landed, "{:?}", fl.touchdown);
}

/// turn90 in light turbulence, seeds 1 to 5: to touchdown or a safe abort,
/// and the outcome says which and why.
#[test]
fn turn90_in_light_turbulence_lands_or_aborts_safely() {
    let (f, _) = builtin("turn90");
    std::thread::scope(|s| {
        for half in [0u64, 1] {
            let f = &f;
            s.spawn(move || {
                for seed in (1..=5).filter(|s| s % 2 == half) {
                    let o = SimOverrides {
                        turbulence: Some(Level::Light),
                        seed: Some(seed),
                        ..Default::default()
                    };
                    let fl = fly(f, 0.5, o).flight;
                    eprintln!(
                        "turn90 seed {seed}: {} ({})",
                        fl.outcome.name(),
                        fl.outcome.reason()
                    );
                    assert!(
                        matches!(
                            fl.outcome,
                            FlightOutcome::Landed | FlightOutcome::Aborted(_)
                        ),
                        "seed {seed}: {:?}",
                        fl.outcome
                    );
                    assert!(!fl.outcome.reason().is_empty() || fl.outcome == FlightOutcome::Landed);
                }
            });
        }
    });
}

/// The time the first plan passes `height` \[m\] on its descent.
fn time_at_height(sim: &Simulation, height: f64) -> f64 {
    let p = &sim.flight.problem;
    let path = &sim.flight.first_path;
    let k = path.iter().position(|q| -q[2] <= height).unwrap();
    p.time(k)
}

/// Crafted faults end in a landing or an abort, never a miss: the UGV
/// braking 1 m/s^2 harder than commanded for 5 s on final, and a 1-cosine
/// gust of 3 m/s at 10 m height (head-on, then from above).
#[test]
fn crafted_faults_land_or_abort() {
    let (f, _) = builtin("straight");
    let base = fly(
        &f,
        0.5,
        SimOverrides {
            turbulence: Some(Level::None),
            ..Default::default()
        },
    );
    let t_final = time_at_height(&base, 10.0);
    let mut cases = Vec::new();
    let mut braking = f.clone();
    braking.simulation = Some(SimulationSection {
        ugv_fault: vec![UgvFaultEntry {
            start_s: t_final - 3.0,
            duration_s: 5.0,
            accel_m_s2: -1.0,
        }],
        ..SimulationSection::default()
    });
    cases.push(("braking", braking));
    for (name, gust) in [
        (
            "head gust",
            [
                -3.0 * std::f64::consts::FRAC_1_SQRT_2,
                -3.0 * std::f64::consts::FRAC_1_SQRT_2,
                0.0,
            ],
        ),
        ("downdraft", [0.0, 0.0, 3.0]),
    ] {
        let mut g = f.clone();
        g.simulation = Some(SimulationSection {
            gust: vec![GustEntry {
                start_s: t_final,
                length_m: 40.0,
                north_m_s: gust[0],
                east_m_s: gust[1],
                down_m_s: gust[2],
            }],
            ..SimulationSection::default()
        });
        cases.push((name, g));
    }
    for (name, file) in &cases {
        let fl = fly(file, 0.5, SimOverrides::default()).flight;
        eprintln!(
            "{name}: {} ({}) {:?}",
            fl.outcome.name(),
            fl.outcome.reason(),
            fl.touchdown
        );
        assert!(
            matches!(
                fl.outcome,
                FlightOutcome::Landed | FlightOutcome::Aborted(_)
            ),
            "{name}: {:?}",
            fl.outcome
        );
    }
}

/// The same inputs and seed give the same log bytes, on one solver thread or two.
#[test]
fn identical_flights_give_identical_logs() {
    let (f, text) = builtin("straight");
    let run = |threads| {
        let o = SimOverrides {
            turbulence: Some(Level::Light),
            seed: Some(7),
            threads: Some(threads),
            ..Default::default()
        };
        let sim = simulate(&f, &text, 0.5, &o, Caller::CommandLine).unwrap();
        sim_mcap_bytes(&sim, Timing::Exclude).unwrap()
    };
    let a = run(1);
    assert!(a == run(1), "two runs differ");
    assert!(a == run(2), "one thread and two differ");
    let other = {
        let o = SimOverrides {
            turbulence: Some(Level::Light),
            seed: Some(8),
            ..Default::default()
        };
        sim_mcap_bytes(
            &simulate(&f, &text, 0.5, &o, Caller::CommandLine).unwrap(),
            Timing::Exclude,
        )
        .unwrap()
    };
    assert!(a != other, "another seed gives another flight");
}

/// The scenario in effect (the log's `simulation.toml`, printed from the
/// summary's settings) flies the same flight again with no overrides, and
/// holds exactly the settings the summary reports.
#[test]
fn the_scenario_in_effect_flies_the_same_flight_again() {
    let (f, text) = builtin("straight");
    let o = SimOverrides {
        turbulence: Some(Level::Moderate),
        seed: Some(5),
        replan_steps: Some(2),
        replan_period: Some(2.0),
        ..Default::default()
    };
    let first = simulate(&f, &text, 0.25, &o, Caller::CommandLine).unwrap();
    let again_text = first.scenario_in_effect().unwrap();
    assert!(again_text.contains("--kaggr 0.25"), "{again_text}");
    let again_file = ScenarioFile::parse(&again_text, "in effect").unwrap();
    let again = simulate(
        &again_file,
        &again_text,
        0.25,
        &SimOverrides::default(),
        Caller::CommandLine,
    )
    .unwrap();
    assert_eq!(again.flight.samples, first.flight.samples);
    assert_eq!(again.flight.outcome, first.flight.outcome);
    assert_eq!(again.flight.touchdown, first.flight.touchdown);
    let summary = |s: &Simulation| {
        let v = SimSummary::of(s, Timing::Exclude).to_value();
        (
            v["simulation"].clone(),
            v["onboard"].clone(),
            v["tolerances"].clone(),
        )
    };
    assert_eq!(summary(&again), summary(&first));
    assert_eq!(again_file.simulation.as_ref(), Some(&first.section));
    assert_eq!(again_file.onboard.as_ref(), Some(&first.onboard));
}

/// Bad `[simulation]`, `[onboard]` and `[touchdown]` keys are refused, named.
#[test]
fn bad_simulation_keys_are_named() {
    let (_, text) = builtin("straight");
    for (extra, needle) in [
        (
            "[simulation]\nturbulance = \"light\"\n",
            "unknown field `turbulance`",
        ),
        (
            "[simulation]\nturbulence = \"gale\"\n",
            "unknown variant `gale`",
        ),
        (
            "[simulation]\nposition_noise_m = -1.0\n",
            "simulation.position_noise_m",
        ),
        ("[simulation]\nstep_s = 0.5\n", "simulation.step_s"),
        (
            "[onboard]\nreplan_period_s = 0.15\n",
            "onboard.replan_period_s",
        ),
        (
            "[onboard]\nposition_weight = 0.0\n",
            "onboard.position_weight",
        ),
        (
            "[onboard]\ncommit_height_m = 5.0\n",
            "onboard.commit_height_m",
        ),
        (
            "[onboard]\nfinal_speed_margin_m_s = -0.5\n",
            "onboard.final_speed_margin_m_s",
        ),
        (
            "[onboard]\nfinal_speed_margin_m_s = nan\n",
            "onboard.final_speed_margin_m_s",
        ),
        ("[touchdown]\ne_x_m = -0.5\n", "touchdown.e_x_m"),
        (
            "[[simulation.gust]]\nstart_s = 1.0\nlength_m = 0.0\n",
            "simulation.gust[0].length_m",
        ),
    ] {
        let full = format!("{text}\n{extra}");
        let err = ScenarioFile::parse(&full, "test")
            .and_then(|f| {
                simulate(
                    &f,
                    &full,
                    0.5,
                    &SimOverrides::default(),
                    Caller::CommandLine,
                )
                .map(|_| ())
            })
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{extra}: {err}");
    }
}
