//! `rdv scenario` and `rdv check`: print a built-in scenario file, validate one.

use rdv_cli::args::{CheckArgs, ScenarioArgs};
use rdv_cli::error::Error;
use rdv_cli::overrides::{check_kaggr, Caller};
use rdv_cli::precheck::{describe, refuse_failed};
use rdv_cli::scenario_file::{builtin_text, renamed, ScenarioFile};
use rdv_core::assessment::{assess, Verdict};
use rdv_core::problem::Problem;
use std::process::ExitCode;

/// Runs `rdv scenario`: the built-in file's text, named `--as NAME` (by
/// default `NAME-copy`, so a copy's logs never take the built-in's names).
pub fn print(a: ScenarioArgs) -> Result<ExitCode, Error> {
    let text = builtin_text(&a.name)?;
    let name = a.as_name.unwrap_or_else(|| format!("{}-copy", a.name));
    out!("{}", renamed(text, &name)?);
    Ok(ExitCode::SUCCESS)
}

/// Runs `rdv check`: parsed, every value validated, and the feasibility
/// pre-check made at `--kaggr` (each check's line printed; a failed one
/// exits 2 with its reasons).
pub fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    let (f, _) = ScenarioFile::load(&a.file)?;
    let k = check_kaggr(a.kaggr, Caller::CommandLine)?;
    let (core, _) = f.to_core()?;
    Problem::new(&core, k).map_err(Error::from_core)?;
    let name = if rdv_cli::files::is_stdin(&a.file) {
        "standard input".to_string()
    } else {
        a.file.display().to_string()
    };
    let assessment = assess(&core, k);
    let mut lines = String::new();
    for c in &assessment.checks {
        let mark = match c.verdict {
            Verdict::Pass => "ok     ",
            Verdict::Warning => "warning",
            Verdict::Fail => "FAIL   ",
        };
        lines += &format!("  {mark} {}\n", describe(&core, k, c));
    }
    outln!(
        "{name}: valid scenario '{}'; feasibility pre-check at k_aggr = {k} (docs/feasibility.md):\n{}",
        f.name,
        lines.trim_end()
    );
    refuse_failed(&core, &f.name, k, &assessment)?;
    Ok(ExitCode::SUCCESS)
}
