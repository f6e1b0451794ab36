//! The envelope family's benchmark (issue 22, docs/envelope.md): generates
//! `--cases` scenarios of seed `--seed`, solves each on one thread
//! (`--jobs` at a time), and prints the table: how many the pre-check
//! refused and why, how many converged, the solve times, and the failures
//! by cause. `--csv F` writes one row per case.
//!
//! `--check-only` prints each case's pre-check warnings without solving;
//! `--print N` prints case N's scenario file (and its `k_aggr`), to solve
//! with `rdv solve --scenario`.
//!
//! `--initial straight|projected` chooses the initial trajectory
//! (`solver.initial`; default `projected`).
//!
//! `--desired paper|flyable|road_limited|vehicle_limited` chooses the
//! cases' desired curve ([`DesiredCurve`]; default `vehicle_limited`;
//! runs before 2026-12-25: `paper`, then `flyable`, then `road_limited`).
//!
//! `--max-time S` sets each solve's wall-clock budget (`solver.max_time_s`,
//! default 10 s; `none` for no limit), `--max-iter N` its iteration budget
//! (`solver.max_iterations`, default the settings' 3000). With `--max-time
//! none` every status is the same on any machine and any `--jobs`: a
//! comparison of two builds then measures the solver, not the machine's
//! speed that hour.
//!
//!     cargo run --release -p rdv-cli --example family -- --seed 22 --cases 500 --jobs 2

use rdv_cli::family::{case, run, DesiredCurve, Finding, Outcome, BUDGET_S};
use rdv_cli::scenario_file::InitialTrajectory;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

struct Args {
    seed: u64,
    cases: u64,
    jobs: usize,
    dt: f64,
    csv: Option<String>,
    check_only: bool,
    print: Option<u64>,
    initial: InitialTrajectory,
    /// Each solve's wall-clock budget \[s\]; `None`: no limit.
    max_time: Option<f64>,
    max_iter: Option<usize>,
    desired: DesiredCurve,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        seed: 22,
        cases: 500,
        jobs: 2,
        dt: 0.1,
        csv: None,
        check_only: false,
        print: None,
        initial: InitialTrajectory::default(),
        max_time: Some(BUDGET_S),
        max_iter: None,
        desired: DesiredCurve::default(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "--check-only" {
            a.check_only = true;
            continue;
        }
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--seed" => a.seed = value.parse().map_err(|e| bad(&e))?,
            "--cases" => a.cases = value.parse().map_err(|e| bad(&e))?,
            "--jobs" => a.jobs = value.parse().map_err(|e| bad(&e))?,
            "--dt" => a.dt = value.parse().map_err(|e| bad(&e))?,
            "--csv" => a.csv = Some(value),
            "--print" => a.print = Some(value.parse().map_err(|e| bad(&e))?),
            "--max-time" if value == "none" => a.max_time = None,
            "--max-time" => {
                let t: f64 = value.parse().map_err(|e| bad(&e))?;
                if !(t.is_finite() && t > 0.0) {
                    return Err(format!(
                        "{flag} {value}: a positive number of seconds or none"
                    ));
                }
                a.max_time = Some(t);
            }
            "--max-iter" => {
                let n: usize = value.parse().map_err(|e| bad(&e))?;
                if n == 0 {
                    return Err(format!("{flag} {value}: at least 1"));
                }
                a.max_iter = Some(n);
            }
            "--desired" => {
                a.desired = DesiredCurve::from_name(&value).ok_or_else(|| {
                    let names: Vec<_> = DesiredCurve::ALL.iter().map(|d| d.name()).collect();
                    format!("{flag} {value}: one of {}", names.join(", "))
                })?;
            }
            // the scenario files' names for it (`solver.initial`)
            "--initial" => {
                let text =
                    serde::de::value::StrDeserializer::<serde::de::value::Error>::new(&value);
                a.initial = InitialTrajectory::deserialize(text).map_err(|e| bad(&e))?;
            }
            _ => return Err(format!("unknown flag {flag}")),
        }
    }
    Ok(a)
}

/// The names of the constraints a solution violates, space-separated.
fn violated(s: &rdv_cli::solve::Solution) -> String {
    let names = rdv_core::constraints::CONSTRAINTS.iter().map(|c| c.name);
    s.report
        .stats
        .iter()
        .zip(names)
        .filter(|(st, _)| st.violated_knots > 0)
        .map(|(_, n)| n)
        .collect::<Vec<_>>()
        .join(" ")
}

/// One CSV row of a case.
fn row(o: &Outcome) -> String {
    let f = &o.case.file;
    let wind = (f.wind.north_m_s.hypot(f.wind.east_m_s), f.wind.down_m_s);
    let (finding, iterations, time, worst) = match (&o.finding, &o.solution) {
        (Finding::Rejected(kinds), _) => {
            (format!("rejected:{kinds:?}"), 0, f64::NAN, String::new())
        }
        (Finding::Solved { status, .. }, Some(s)) => (
            status.name().to_string(),
            s.outcome.iterations,
            s.solve_time,
            violated(s),
        ),
        (Finding::Solved { status, .. }, None) => {
            (status.name().to_string(), 0, f64::NAN, String::new())
        }
    };
    format!(
        "{},{},{:.4},{:.2},{:.2},{:.1},{:.2},{:.1},{},{:.2},{},{},{:.4},{},{}",
        o.case.index,
        o.case.road.name(),
        o.case.k_aggr,
        wind.0,
        wind.1,
        -f.uav_initial.down_m,
        f.ugv.speed_m_s,
        f.manoeuvre.start_time_s,
        f.ugv.path.len(),
        f.ugv.curvature_transition_m,
        finding,
        iterations,
        time,
        worst,
        warnings(o)
    )
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The checks that warned on a case, space-separated.
fn warnings(o: &Outcome) -> String {
    match &o.finding {
        Finding::Solved { warnings, .. } => {
            let names: Vec<String> = warnings.iter().map(|k| format!("{k:?}")).collect();
            names.join(" ")
        }
        Finding::Rejected(_) => String::new(),
    }
}

/// `--check-only`: each case's pre-check warnings, no solve.
fn check_only(a: &Args) {
    use rdv_core::assessment::{assess, Verdict};
    println!("case,road,warnings");
    for i in 0..a.cases {
        let Ok(c) = case(a.seed, i, a.dt, a.desired) else {
            continue;
        };
        let Ok((core, _)) = c.file.to_core() else {
            continue;
        };
        let w: Vec<String> = assess(&core, c.k_aggr)
            .checks
            .iter()
            .filter(|c| c.verdict != Verdict::Pass)
            .map(|c| format!("{:?}:{:?}", c.kind, c.verdict))
            .collect();
        println!("{i},{},{}", c.road.name(), w.join(" "));
    }
}

fn main() {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("family: {e}");
            std::process::exit(2);
        }
    };
    if a.check_only {
        check_only(&a);
        return;
    }
    if let Some(i) = a.print {
        match case(a.seed, i, a.dt, a.desired) {
            Ok(c) => println!("# k_aggr = {}\n{}", c.k_aggr, c.file.to_toml()),
            Err(e) => eprintln!("case {i}: {e}"),
        }
        return;
    }
    let next = AtomicU64::new(0);
    let results: Mutex<Vec<Outcome>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..a.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= a.cases {
                    break;
                }
                let o = case(a.seed, i, a.dt, a.desired)
                    .map(|mut c| {
                        c.file.solver.initial = a.initial;
                        c.file.solver.max_time_s = a.max_time;
                        if let Some(n) = a.max_iter {
                            c.file.solver.max_iterations = n;
                        }
                        c
                    })
                    .and_then(run);
                match o {
                    Ok(o) => {
                        eprintln!("{}", row(&o));
                        results.lock().unwrap_or_else(|e| e.into_inner()).push(o);
                    }
                    Err(e) => eprintln!("case {i}: error: {e}"),
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|o| o.case.index);
    if let Some(path) = &a.csv {
        if let Err(e) = write_csv(path, &results) {
            // the error names the path
            eprintln!("family: --csv: {e}");
            std::process::exit(1);
        }
    }
    table(&a, &results);
}

/// The CSV, written atomically (`files::write_atomic`): never half-written.
fn write_csv(path: &str, results: &[Outcome]) -> Result<(), rdv_cli::Error> {
    let mut text = String::from("case,road,k_aggr,wind_m_s,wind_down_m_s,height_m,ugv_speed_m_s,t_m_s,segments,transition_m,finding,iterations,solve_time_s,violated,warnings\n");
    for o in results {
        text.push_str(&row(o));
        text.push('\n');
    }
    rdv_cli::files::write_atomic(std::path::Path::new(path), text.as_bytes())
}

fn table(a: &Args, results: &[Outcome]) {
    let mut rejected: BTreeMap<String, usize> = BTreeMap::new();
    let mut status: BTreeMap<(String, &str), usize> = BTreeMap::new();
    let mut times = Vec::new();
    let mut solved = 0;
    let mut converged = 0;
    // (cases, converged) without a warning, and with each kind of warning
    let mut by_warning: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for o in results {
        match &o.finding {
            Finding::Rejected(kinds) => {
                for k in kinds {
                    *rejected.entry(format!("{k:?}")).or_default() += 1;
                }
            }
            Finding::Solved { status: st, .. } => {
                solved += 1;
                if st.name() == "converged" {
                    converged += 1;
                }
                *status
                    .entry((st.name().to_string(), o.case.road.name()))
                    .or_default() += 1;
                let ok = usize::from(st.name() == "converged");
                let w = warnings(o);
                let kinds: Vec<&str> = if w.is_empty() {
                    vec!["none"]
                } else {
                    w.split(' ').collect()
                };
                for k in kinds {
                    let e = by_warning.entry(k.to_string()).or_default();
                    e.0 += 1;
                    e.1 += ok;
                }
                if let Some(s) = &o.solution {
                    times.push(s.solve_time);
                }
            }
        }
    }
    times.sort_by(f64::total_cmp);
    let refused = results.len() - solved;
    let budget = a
        .max_time
        .map_or("no time limit".to_string(), |t| format!("{t} s"));
    let iterations = a
        .max_iter
        .map_or(String::new(), |n| format!(", {n} iterations"));
    println!(
        "family seed {}, {} cases, {} desired curve, dt = {} s, one thread a solve, {} jobs, budget {budget}{iterations}",
        a.seed,
        results.len(),
        a.desired.name(),
        a.dt,
        a.jobs
    );
    println!();
    println!("| | cases |\n|---|---|");
    println!("| refused by the pre-check | {refused} |");
    for (k, n) in &rejected {
        println!("| - failed check {k} | {n} |");
    }
    println!("| solved | {solved} |");
    println!(
        "| converged | {converged} ({:.1} % of solved) |",
        100.0 * converged as f64 / solved.max(1) as f64
    );
    println!();
    println!("| status | road | cases |\n|---|---|---|");
    for ((s, road), n) in &status {
        println!("| {s} | {road} | {n} |");
    }
    println!();
    println!("| pre-check warning | solved | converged |\n|---|---|---|");
    for (k, (n, c)) in &by_warning {
        println!(
            "| {k} | {n} | {c} ({:.1} %) |",
            100.0 * *c as f64 / (*n).max(1) as f64
        );
    }
    println!();
    println!(
        "solve time [s]: median {:.3}, 95th percentile {:.3}, max {:.3}",
        percentile(&times, 50.0),
        percentile(&times, 95.0),
        times.last().copied().unwrap_or(f64::NAN)
    );
}
