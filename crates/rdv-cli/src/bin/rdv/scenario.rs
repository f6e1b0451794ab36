//! `rdv scenario` and `rdv check`: print a built-in scenario file, validate one.

use crate::args::{CheckArgs, ScenarioArgs};
use rdv_cli::error::Error;
use rdv_cli::scenario_file::{builtin_text, ScenarioFile};
use std::process::ExitCode;

/// Runs `rdv scenario`: the built-in file's text.
pub fn print(a: ScenarioArgs) -> Result<ExitCode, Error> {
    print!("{}", builtin_text(&a.name)?);
    Ok(ExitCode::SUCCESS)
}

/// Runs `rdv check`: parsed and every value validated.
pub fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    let (f, _) = ScenarioFile::load(&a.file)?;
    f.to_core()?;
    println!("{}: valid scenario '{}'", a.file.display(), f.name);
    Ok(ExitCode::SUCCESS)
}
