//! `rdv solve`: solve a scenario at one `k_aggr`, log it, print its summary.

use crate::outputs::RunOutputs;
use crate::progress::Progress;
use rdv_cli::args::SolveArgs;
use rdv_cli::budget::Budget;
use rdv_cli::error::Error;
use rdv_cli::files::Output;
use rdv_cli::log::write_mcap;
use rdv_cli::overrides::{check_kaggr, check_threads, Caller, Overrides, Precheck};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::solve::{build_problem, default_file_name, solve_scenario, Solution};
use rdv_cli::summary::{converged, Summary, Timing};
use rdv_cli::text::{offline_text, summary_text, Detail};
use rdv_core::pronto::Status;
use std::process::ExitCode;

/// Runs `rdv solve`: every input and output checked before the solve.
pub fn run(a: SolveArgs) -> Result<ExitCode, Error> {
    // --max-time bounds the solve, the polish, the certificate and the log
    let budget = Budget::start(a.max_time);
    let caller = Caller::CommandLine;
    let k = check_kaggr(a.kaggr, caller)?;
    let threads = check_threads(a.threads, caller)?;
    let (file, text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
    let outputs = RunOutputs::check(
        a.out,
        default_file_name(&file.name, k),
        a.scenario.as_deref(),
        &text,
        a.summary_json.as_deref(),
    )?;
    let (out, summary_out) = (outputs.log, outputs.summary);
    let mut overrides = Overrides {
        dt: a.dt,
        max_iterations: a.max_iter,
        max_time: a.max_time,
        threads: Some(threads),
        precheck: if a.no_precheck {
            Precheck::Skip
        } else {
            Precheck::Enforce
        },
    };
    overrides.check(caller)?;
    // the solver's share of the budget leaves the log its writing time
    let knots = build_problem(&file, k, &overrides, caller)?.1.knots();
    overrides.max_time = budget.solver_limit(knots);
    let offline = a.polish || a.certify;
    // fail before the solve if the tools are not built in
    #[cfg(not(feature = "certify"))]
    if offline {
        return Err(crate::without_certify());
    }
    let (_, settings) = file.to_core()?;
    let mut progress = Progress::from_flags(a.quiet, a.verbose).sink(&settings, "");
    let sol = solve_scenario(&file, &text, k, &overrides, caller, &mut |r| progress.on(r));
    progress.finish();
    let mut sol = sol?;
    let mut skipped = String::new();
    if offline {
        let left = || budget.left_before_log(knots);
        skipped = polish_and_certify(&mut sol, a.polish, &left);
    }
    if sol.outcome.status == Status::TimeLimit {
        skipped += &budget_text(&budget, knots);
    }
    write_mcap(&sol, &out)?;
    let summary = Summary::of(&sol, Timing::Include);
    let pretty = serde_json::to_string_pretty(&summary.to_value())
        .map_err(|e| Error::Internal(e.to_string()))?;
    if let Some(o) = &summary_out {
        o.write(&pretty)?;
    }
    let detail = if a.verbose {
        Detail::Verbose
    } else {
        Detail::Plain
    };
    let report = format!(
        "{}{}{skipped}log        {}\n",
        summary_text(&summary, detail),
        offline_text(&sol),
        out.display()
    );
    // the summary JSON on standard output keeps it parseable: the report goes to stderr
    if summary_out.as_ref().is_some_and(Output::is_stdout) {
        err!("{report}");
    } else {
        out!("{report}");
    }
    Ok(crate::finished(converged(&sol.outcome.status)))
}

/// How the `--max-time` budget was shared, for a solve it stopped.
fn budget_text(budget: &Budget, knots: usize) -> String {
    let (Some(total), Some(solver)) = (budget.total(), budget.solver_limit(knots)) else {
        return String::new();
    };
    let log = Budget::log_write_time(knots);
    if log >= total {
        format!(
            "budget     --max-time {total} s is less than the {log:.1} s the log of {knots} knots is predicted to take to write: the solve stopped after its first search direction\n"
        )
    } else {
        format!(
            "budget     --max-time {total} s: {solver:.2} s for the solve, {log:.2} s kept for writing the log of {knots} knots\n"
        )
    }
}

/// Polishes (with `polish`) and certifies a solution within the time
/// `left()` of the command's budget \[s\]; returns what was not made for
/// lack of time, in words.
#[cfg(feature = "certify")]
fn polish_and_certify(sol: &mut Solution, polish: bool, left: &dyn Fn() -> f64) -> String {
    use rdv_cli::certify::CertifyOptions;
    use rdv_cli::polish::PolishOptions;
    let spent = |what: &str| format!("{what:15} not made: the --max-time budget was spent\n");
    if polish && left() <= 0.0 {
        return spent("polish") + &spent("certificate");
    }
    if polish {
        let defaults = PolishOptions::default();
        let options = PolishOptions {
            max_time_s: defaults.max_time_s.min(left()),
            ..defaults
        };
        sol.polish(&options);
    }
    if left() <= 0.0 {
        return spent("certificate");
    }
    sol.certify(&CertifyOptions::default());
    String::new()
}

#[cfg(not(feature = "certify"))]
fn polish_and_certify(_sol: &mut Solution, _polish: bool, _left: &dyn Fn() -> f64) -> String {
    String::new()
}
