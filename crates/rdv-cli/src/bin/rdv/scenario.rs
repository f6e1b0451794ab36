//! `rdv scenario` and `rdv check`: print a built-in scenario file, validate one.

use rdv_cli::args::{CheckArgs, ScenarioArgs};
use rdv_cli::error::Error;
use rdv_cli::scenario_file::{builtin_text, renamed, ScenarioFile};
use std::process::ExitCode;

/// Runs `rdv scenario`: the built-in file's text, named `--as NAME` (by
/// default `NAME-copy`, so a copy's logs never take the built-in's names).
pub fn print(a: ScenarioArgs) -> Result<ExitCode, Error> {
    let text = builtin_text(&a.name)?;
    let name = a.as_name.unwrap_or_else(|| format!("{}-copy", a.name));
    out!("{}", renamed(text, &name)?);
    Ok(ExitCode::SUCCESS)
}

/// Runs `rdv check`: parsed and every value validated.
pub fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    let (f, _) = ScenarioFile::load(&a.file)?;
    f.to_core()?;
    let name = if rdv_cli::files::is_stdin(&a.file) {
        "standard input".to_string()
    } else {
        a.file.display().to_string()
    };
    outln!("{name}: valid scenario '{}'", f.name);
    Ok(ExitCode::SUCCESS)
}
