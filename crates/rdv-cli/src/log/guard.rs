//! Whether a log under a default name may be replaced: a run replaces an
//! earlier log of the same scenario (the same file text), never a log of
//! another scenario that happens to share the name, nor a file that is
//! not an rdv log ([`check_replaceable`]).

use super::read::read_mcap;
use super::sim_read::{log_kind, read_sim_mcap, LogKind};
use crate::error::Error;
use std::path::Path;

/// Checks that writing a log of the scenario whose text is `scenario_text`
/// to the default-named `path` replaces nothing else: `path` is absent, or
/// an rdv log of this very scenario file.
pub fn check_replaceable(path: &Path, scenario_text: &str) -> Result<(), Error> {
    if !path.exists() {
        return Ok(());
    }
    let refuse = |what: &str| {
        Err(Error::Usage(format!(
            "{} exists and holds {what}: not replaced (name the output with --out, or move that file)",
            path.display()
        )))
    };
    let attached = match log_kind(path) {
        Ok(LogKind::Solve) => read_mcap(path).map(|l| l.scenario_text),
        Ok(LogKind::Simulation) => read_sim_mcap(path).map(|l| l.scenario_text),
        Err(e) => Err(e),
    };
    match attached {
        Ok(text) if text == scenario_text => Ok(()),
        Ok(_) => refuse("a log of another scenario of the same name"),
        Err(_) => refuse("something other than an rdv log"),
    }
}
