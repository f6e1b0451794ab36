//! The `rdv` command line (see README.md).
//!
//! Exit codes: 0 converged (`certify`: certified local optimum); 3 finished
//! without convergence (output still written; `certify`: feasible but not
//! certified); 4 (`certify`) infeasible; 2 bad input; 1 internal error.

use clap::{Parser, Subcommand};
#[cfg(feature = "certify")]
use rdv_cli::certify::{CertifyOptions, Verdict};
use rdv_cli::error::Error;
use rdv_cli::log::{read_mcap, write_atomic, write_mcap};
#[cfg(feature = "certify")]
use rdv_cli::polish::PolishOptions;
#[cfg(feature = "certify")]
use rdv_cli::run::{certify_trajectory, logged_trajectory};
use rdv_cli::run::{check_threads, format_k, solve_scenario, Overrides, Solution};
use rdv_cli::scenario_file::{ScenarioFile, STRAIGHT_TOML, TURN90_TOML};
#[cfg(feature = "certify")]
use rdv_cli::summary::{certificate_text, polish_text};
use rdv_cli::summary::{converged, human_summary, summary_json};
use rdv_core::pronto::IterationRecord;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "rdv",
    version,
    about = "Optimal UAV-UGV rendezvous trajectories (PRONTO with relaxed barrier)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scenario for one aggressiveness index and log the solution to MCAP.
    Solve {
        /// Scenario file (TOML); default: the built-in straight-line scenario.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Aggressiveness index in [0, 1].
        #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
        kaggr: f64,
        /// Time step \[s\] (overrides the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        dt: Option<f64>,
        /// Output MCAP file; default `SCENARIO_kK.mcap` (for example `straight_k0.50.mcap`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the summary JSON to FILE, or to standard output with `-`.
        #[arg(long)]
        summary_json: Option<String>,
        /// Iteration budget.
        #[arg(long)]
        max_iter: Option<usize>,
        /// Wall-clock budget \[s\].
        #[arg(long, allow_negative_numbers = true)]
        max_time: Option<f64>,
        /// Threads for the solver's per-knot work; 0: one per core. The
        /// solution is the same to the last bit on any number.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        threads: i64,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Polish the solution by SQP on the hard-constrained problem (clarabel)
        /// and certify the result; the log and summary hold the polished trajectory.
        #[arg(long)]
        polish: bool,
        /// Certify the solution (KKT and second-order check); implied by --polish.
        #[arg(long)]
        certify: bool,
    },
    /// Certify a trajectory for the hard-constrained problem: feasibility, KKT
    /// conditions with fitted multipliers, second-order check (KKT inertia).
    Certify {
        /// An MCAP log written by rdv (its scenario, k_aggr and dt are used);
        /// without it, the scenario is solved first.
        file: Option<PathBuf>,
        /// Scenario file (TOML) to solve when no log is given; default: the built-in straight-line scenario.
        #[arg(long, conflicts_with = "file")]
        scenario: Option<PathBuf>,
        /// Aggressiveness index in [0, 1] when no log is given.
        #[arg(
            long,
            default_value_t = 0.5,
            allow_negative_numbers = true,
            conflicts_with = "file"
        )]
        kaggr: f64,
        /// Time step \[s\] when no log is given.
        #[arg(long, allow_negative_numbers = true, conflicts_with = "file")]
        dt: Option<f64>,
        /// Polish by SQP first and certify the polished trajectory.
        #[arg(long)]
        polish: bool,
        /// Write the certificate JSON to FILE, or to standard output with `-`.
        #[arg(long)]
        json: Option<String>,
    },
    /// Solve for several aggressiveness indices and print the paper's comparison table.
    Sweep {
        /// Scenario file (TOML); default: the built-in straight-line scenario.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Comma-separated aggressiveness indices.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0,0.25,0.5,0.75,1",
            allow_negative_numbers = true
        )]
        kaggr: Vec<f64>,
        /// Write the table as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write one MCAP log per run into this directory.
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Time step \[s\].
        #[arg(long, allow_negative_numbers = true)]
        dt: Option<f64>,
        /// Threads for the solver's per-knot work; 0: one per core.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        threads: i64,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Verify an MCAP log written by rdv and print its summary and channels.
    Inspect {
        /// The MCAP file.
        file: PathBuf,
    },
    /// Print a complete scenario file to start from.
    Scenario {
        /// Built-in scenario.
        #[arg(long, default_value = "straight")]
        name: String,
    },
    /// Validate a scenario file.
    Check {
        /// The scenario file.
        file: PathBuf,
    },
}

fn load(path: &Option<PathBuf>) -> Result<(ScenarioFile, String), Error> {
    match path {
        None => Ok((
            ScenarioFile::builtin("straight")?,
            STRAIGHT_TOML.to_string(),
        )),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })?;
            Ok((ScenarioFile::parse(&text, &p.display().to_string())?, text))
        }
    }
}

fn check_kaggr(k: f64) -> Result<(), Error> {
    if k.is_finite() && (0.0..=1.0).contains(&k) {
        Ok(())
    } else {
        Err(Error::input("--kaggr", k, "0 <= k_aggr <= 1"))
    }
}

/// Fails early, before any solve, if `path` cannot be written.
fn check_writable(path: &Path) -> Result<(), Error> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Error::Io {
            path: path.display().to_string(),
            message: format!("directory {} does not exist", dir.display()),
        });
    }
    let probe = dir.join(format!(".rdv-write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: format!("cannot write here: {e}"),
    })?;
    let _ = std::fs::remove_file(&probe);
    if path.is_dir() {
        return Err(Error::Io {
            path: path.display().to_string(),
            message: "is a directory".to_string(),
        });
    }
    Ok(())
}

/// Progress output: a live line on a terminal, plain lines otherwise.
fn progress_sink(quiet: bool) -> Box<dyn FnMut(&IterationRecord)> {
    if quiet {
        return Box::new(|_| {});
    }
    let line = |r: &IterationRecord| {
        format!(
            "phase {} stage {:2} it {:4}  cost {:12.6}  decrement {:9.2e}  step {:5.3}  worst violation {:9.2e}{}",
            r.phase,
            r.stage,
            r.iteration,
            r.cost,
            r.decrement,
            r.step,
            r.worst_violation,
            if r.first_order { "  (first order)" } else { "" }
        )
    };
    if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new_spinner();
        Box::new(move |r| {
            bar.set_message(line(r));
            bar.tick();
        })
    } else {
        Box::new(move |r| eprintln!("{}", line(r)))
    }
}

fn solve_one(
    file: &ScenarioFile,
    text: &str,
    k: f64,
    overrides: &Overrides,
    quiet: bool,
) -> Result<Solution, Error> {
    let mut progress = progress_sink(quiet);
    solve_scenario(file, text, k, overrides, &mut *progress)
}

#[cfg(feature = "certify")]
fn certify_command(
    file: Option<PathBuf>,
    scenario: Option<PathBuf>,
    kaggr: f64,
    dt: Option<f64>,
    polish: bool,
    json: Option<String>,
) -> Result<ExitCode, Error> {
    let json_file = json.as_deref().filter(|p| *p != "-").map(PathBuf::from);
    if let Some(p) = &json_file {
        check_writable(p)?;
    }
    let (problem, trajectory, pronto) = match &file {
        Some(path) => {
            let log = read_mcap(path)?;
            let (problem, trajectory) = logged_trajectory(path, &log)?;
            (problem, trajectory, None)
        }
        None => {
            check_kaggr(kaggr)?;
            let (f, text) = load(&scenario)?;
            let overrides = Overrides {
                dt,
                ..Overrides::default()
            };
            let sol = solve_one(&f, &text, kaggr, &overrides, true)?;
            let t = sol.trajectory();
            (sol.problem, t, Some(sol.outcome))
        }
    };
    if let Some(o) = pronto {
        println!(
            "solved          {} in {} iterations, cost {:.9}",
            o.status.name(),
            o.iterations,
            o.cost
        );
    }
    let mut out = serde_json::Map::new();
    let (trajectory, report) = if polish {
        let (t, report) = rdv_cli::polish::polish(&problem, &trajectory, &PolishOptions::default());
        print!("{}", polish_text(&report));
        out.insert("polish".into(), serde_json::json!(report));
        (t, Some(report))
    } else {
        (trajectory, None)
    };
    let (cert, relaxed) = certify_trajectory(
        &problem,
        &trajectory,
        report.as_ref(),
        &CertifyOptions::default(),
    );
    print!("{}", certificate_text(&cert));
    out.insert("certificate".into(), serde_json::json!(cert));
    if let Some(r) = &relaxed {
        print!("{}", certificate_text(r));
        out.insert("certificate_relaxed".into(), serde_json::json!(r));
    }
    let pretty = serde_json::to_string_pretty(&serde_json::Value::Object(out))
        .map_err(|e| Error::Internal(e.to_string()))?;
    match (json.as_deref(), &json_file) {
        (Some("-"), _) => println!("{pretty}"),
        (_, Some(p)) => write_atomic(p, pretty.as_bytes())?,
        _ => {}
    }
    Ok(match cert.verdict {
        Verdict::CertifiedLocalOptimum => ExitCode::SUCCESS,
        Verdict::FeasibleNotCertified => ExitCode::from(3),
        Verdict::Infeasible => ExitCode::from(4),
    })
}

#[cfg(not(feature = "certify"))]
fn certify_command(
    _file: Option<PathBuf>,
    _scenario: Option<PathBuf>,
    _kaggr: f64,
    _dt: Option<f64>,
    _polish: bool,
    _json: Option<String>,
) -> Result<ExitCode, Error> {
    Err(without_certify())
}

/// Polishes (with `polish`) and certifies a solution.
#[cfg(feature = "certify")]
fn offline(sol: &mut Solution, polish: bool) -> Result<(), Error> {
    if polish {
        sol.polish(&PolishOptions::default());
    }
    sol.certify(&CertifyOptions::default());
    Ok(())
}

#[cfg(not(feature = "certify"))]
fn offline(_sol: &mut Solution, _polish: bool) -> Result<(), Error> {
    Err(without_certify())
}

#[cfg(not(feature = "certify"))]
fn without_certify() -> Error {
    Error::Usage(
        "this rdv was built without the certify feature (the offline certificate and polish)"
            .to_string(),
    )
}

fn run(cli: Cli) -> Result<ExitCode, Error> {
    match cli.command {
        Command::Solve {
            scenario,
            kaggr,
            dt,
            out,
            summary_json: summary_path,
            max_iter,
            max_time,
            threads,
            quiet,
            polish,
            certify,
        } => {
            check_kaggr(kaggr)?;
            let threads = check_threads(threads)?;
            let (file, text) = load(&scenario)?;
            let out = out.unwrap_or_else(|| {
                PathBuf::from(format!("{}_k{}.mcap", file.name, format_k(kaggr)))
            });
            check_writable(&out)?;
            let summary_file = summary_path
                .as_deref()
                .filter(|p| *p != "-")
                .map(PathBuf::from);
            if let Some(p) = &summary_file {
                check_writable(p)?;
            }
            if let Some(t) = max_time {
                if !(t.is_finite() && t > 0.0) {
                    return Err(Error::input("--max-time", t, "a finite number > 0"));
                }
            }
            if max_iter == Some(0) {
                return Err(Error::input("--max-iter", 0.0, "at least 1"));
            }
            let overrides = Overrides {
                dt,
                max_iterations: max_iter,
                max_time,
                threads: Some(threads),
            };
            // fail before the solve if the tools are not built in
            #[cfg(not(feature = "certify"))]
            if polish || certify {
                return Err(without_certify());
            }
            let mut sol = solve_one(&file, &text, kaggr, &overrides, quiet)?;
            if polish || certify {
                offline(&mut sol, polish)?;
            }
            write_mcap(&sol, &out)?;
            let summary = summary_json(&sol, true);
            let pretty = serde_json::to_string_pretty(&summary)
                .map_err(|e| Error::Internal(e.to_string()))?;
            match (summary_path.as_deref(), &summary_file) {
                (Some("-"), _) => println!("{pretty}"),
                (_, Some(p)) => write_atomic(p, pretty.as_bytes())?,
                _ => {}
            }
            if summary_path.as_deref() == Some("-") {
                eprint!("{}", human_summary(&sol));
                eprintln!("log             {}", out.display());
            } else {
                print!("{}", human_summary(&sol));
                println!("log             {}", out.display());
            }
            Ok(if converged(&sol.outcome.status) {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            })
        }
        Command::Sweep {
            scenario,
            kaggr,
            csv,
            out_dir,
            dt,
            threads,
            quiet,
        } => {
            for k in &kaggr {
                check_kaggr(*k)?;
            }
            let threads = check_threads(threads)?;
            let (file, text) = load(&scenario)?;
            if let Some(p) = &csv {
                check_writable(p)?;
            }
            if let Some(d) = &out_dir {
                std::fs::create_dir_all(d).map_err(|e| Error::Io {
                    path: d.display().to_string(),
                    message: e.to_string(),
                })?;
            }
            let overrides = Overrides {
                dt,
                threads: Some(threads),
                ..Overrides::default()
            };
            let header = "kaggr,status,iterations,cost,predicted_rendezvous_time_s,rendezvous_time_s,e_x_m,e_y_m,e_chi_deg,e_v_mps,worst_violation_scaled,solve_time_s";
            let mut rows = vec![header.to_string()];
            println!(
                "{:>6} {:>10} {:>6} {:>12} {:>10} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9}",
                "k_aggr",
                "status",
                "iter",
                "cost",
                "T_r,d [s]",
                "T_r [s]",
                "e_x [m]",
                "e_y [m]",
                "e_chi[deg]",
                "e_v[m/s]",
                "time [s]"
            );
            let mut all_converged = true;
            for k in kaggr {
                let sol = solve_one(&file, &text, k, &overrides, quiet)?;
                all_converged &= converged(&sol.outcome.status);
                if let Some(d) = &out_dir {
                    write_mcap(&sol, &d.join(sol.default_file_name()))?;
                }
                let r = sol.rendezvous;
                let f = |v: Option<f64>| v.map(|v| format!("{v:.6}")).unwrap_or_default();
                let worst = sol
                    .report
                    .stats
                    .iter()
                    .map(|s| s.worst_scaled)
                    .fold(f64::NEG_INFINITY, f64::max);
                rows.push(format!(
                    "{},{},{},{:.9},{:.6},{},{},{},{},{},{:.3e},{:.3}",
                    k,
                    sol.outcome.status.name(),
                    sol.outcome.iterations,
                    sol.outcome.cost,
                    sol.problem.descent.rendezvous_time,
                    f(r.map(|r| r.time)),
                    f(r.map(|r| r.e_x)),
                    f(r.map(|r| r.e_y)),
                    f(r.map(|r| r.e_chi.to_degrees())),
                    f(r.map(|r| r.e_v)),
                    worst,
                    sol.solve_time
                ));
                let g = |v: Option<f64>, p: usize| {
                    v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into())
                };
                println!(
                    "{:>6} {:>10} {:>6} {:>12.5} {:>10.3} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9.2}",
                    k,
                    sol.outcome.status.name(),
                    sol.outcome.iterations,
                    sol.outcome.cost,
                    sol.problem.descent.rendezvous_time,
                    g(r.map(|r| r.time), 3),
                    g(r.map(|r| r.e_x), 2),
                    g(r.map(|r| r.e_y), 2),
                    g(r.map(|r| r.e_chi.to_degrees()), 3),
                    g(r.map(|r| r.e_v), 3),
                    sol.solve_time
                );
            }
            if let Some(p) = &csv {
                write_atomic(p, (rows.join("\n") + "\n").as_bytes())?;
            }
            Ok(if all_converged {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            })
        }
        Command::Certify {
            file,
            scenario,
            kaggr,
            dt,
            polish,
            json,
        } => certify_command(file, scenario, kaggr, dt, polish, json),
        Command::Inspect { file } => {
            let log = read_mcap(&file)?;
            println!("file      {}", file.display());
            println!(
                "summary   {}",
                serde_json::to_string_pretty(&log.summary).unwrap_or_default()
            );
            println!("channels");
            for (topic, count) in &log.counts {
                let schema = log.schemas.get(topic).map(String::as_str).unwrap_or("-");
                println!("  {topic:14} {schema:24} {count} messages");
            }
            println!("knots     {}", log.t.len());
            println!(
                "attachment scenario.toml: {} bytes",
                log.scenario_text.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario { name } => {
            let text = match name.as_str() {
                "straight" => STRAIGHT_TOML,
                "turn90" => TURN90_TOML,
                other => {
                    return Err(Error::Usage(format!(
                        "unknown scenario '{other}': allowed straight, turn90"
                    )))
                }
            };
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { file } => {
            let f = ScenarioFile::load(&file)?;
            f.to_core()?;
            println!("{}: valid scenario '{}'", file.display(), f.name);
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rdv: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
