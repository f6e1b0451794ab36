//! `rdv sweep`: solve at several `k_aggr` and print the comparison table.

use crate::progress::Progress;
use rdv_cli::args::SweepArgs;
use rdv_cli::error::Error;
use rdv_cli::files::{check_distinct, check_writable, write_atomic};
use rdv_cli::log::guard::check_replaceable;
use rdv_cli::log::write_mcap;
use rdv_cli::overrides::{check_kaggr, check_threads, Caller, Overrides};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::solve::{default_file_name, solve_scenario};
use rdv_cli::summary::converged;
use rdv_cli::sweep::SweepRow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs `rdv sweep`: a table row per `k_aggr`, a log per run with
/// `--out-dir`, the table as CSV with `--csv`.
pub fn run(a: SweepArgs) -> Result<ExitCode, Error> {
    let caller = Caller::CommandLine;
    for k in &a.kaggr {
        check_kaggr(*k, caller)?;
    }
    let threads = check_threads(a.threads, caller)?;
    let (file, text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
    // the log directory first: the CSV may go into it
    if let Some(d) = &a.out_dir {
        std::fs::create_dir_all(d).map_err(|e| Error::Io {
            path: d.display().to_string(),
            message: e.to_string(),
        })?;
    }
    if let Some(p) = &a.csv {
        check_writable(p)?;
    }
    // one log per value, and default names never replace another
    // scenario's logs: all checked before the first solve
    let logs: Vec<PathBuf> = match &a.out_dir {
        Some(d) => a
            .kaggr
            .iter()
            .map(|k| d.join(default_file_name(&file.name, *k)))
            .collect(),
        None => Vec::new(),
    };
    for (i, log) in logs.iter().enumerate() {
        if logs.get(..i).unwrap_or(&[]).contains(log) {
            return Err(Error::Usage(format!(
                "--kaggr lists k_aggr = {} twice (or two values with one log name, {})",
                a.kaggr.get(i).copied().unwrap_or(f64::NAN),
                log.display()
            )));
        }
        check_writable(log)?;
        check_replaceable(log, &text)?;
    }
    let inputs: Vec<(&str, &Path)> = a
        .scenario
        .iter()
        .map(|p| ("--scenario", p.as_path()))
        .collect();
    let mut outputs: Vec<(&str, &Path)> = a.csv.iter().map(|p| ("--csv", p.as_path())).collect();
    outputs.extend(logs.iter().map(|p| ("a log of --out-dir", p.as_path())));
    check_distinct(&inputs, &outputs)?;
    let overrides = Overrides {
        dt: a.dt,
        threads: Some(threads),
        ..Overrides::default()
    };
    let (_, settings) = file.to_core()?;
    // the rows are the progress: per-iteration lines only with --verbose
    let progress = match Progress::from_flags(a.quiet, a.verbose) {
        Progress::Shown => Progress::LiveOnly,
        other => other,
    };
    let mut csv = vec![SweepRow::CSV_HEADER.to_string()];
    outln!("{}", SweepRow::table_header());
    let mut all_converged = true;
    for k in a.kaggr {
        if progress == Progress::Verbose {
            errln!("k_aggr = {k}");
        }
        let mut sink = progress.sink(&settings, &format!("k_aggr = {k}: "));
        let sol = solve_scenario(&file, &text, k, &overrides, caller, &mut |r| sink.on(r));
        sink.finish();
        let sol = sol?;
        all_converged &= converged(&sol.outcome.status);
        if let Some(d) = &a.out_dir {
            write_mcap(&sol, &d.join(sol.default_file_name()))?;
        }
        let row = SweepRow::of(&sol);
        csv.push(row.csv());
        outln!("{}", row.table_row());
    }
    if let Some(p) = &a.csv {
        write_atomic(p, (csv.join("\n") + "\n").as_bytes())?;
    }
    Ok(crate::finished(all_converged))
}
