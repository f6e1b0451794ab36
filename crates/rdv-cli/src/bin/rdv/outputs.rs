//! The outputs of a run that logs (`rdv solve`, `rdv simulate`): the log
//! under its given or default name and the optional summary JSON, every
//! check made before any work.

use rdv_cli::error::Error;
use rdv_cli::files::{check_distinct, check_writable, Output};
use rdv_cli::log::guard::check_replaceable;
use std::path::{Path, PathBuf};

/// A run's checked outputs.
pub struct RunOutputs {
    /// The MCAP log.
    pub log: PathBuf,
    /// The summary JSON (`--summary-json FILE|-`), if asked for.
    pub summary: Option<Output>,
}

impl RunOutputs {
    /// The log at `out` or, without it, at `default_name` (which never
    /// replaces a log of another scenario: [`check_replaceable`]), and the
    /// summary at `summary_json`; both writable, neither the scenario file
    /// `scenario` nor each other.
    pub fn check(
        out: Option<PathBuf>,
        default_name: String,
        scenario: Option<&Path>,
        scenario_text: &str,
        summary_json: Option<&str>,
    ) -> Result<Self, Error> {
        let log = match out {
            Some(out) => out,
            None => {
                let log = PathBuf::from(default_name);
                check_replaceable(&log, scenario_text)?;
                log
            }
        };
        check_writable(&log)?;
        let summary = summary_json.map(Output::parse);
        if let Some(o) = &summary {
            o.check()?;
        }
        let inputs: Vec<(&str, &Path)> = scenario.map(|p| ("--scenario", p)).into_iter().collect();
        let mut outputs = vec![("--out", log.as_path())];
        outputs.extend(
            summary
                .iter()
                .filter_map(Output::path)
                .map(|p| ("--summary-json", p)),
        );
        check_distinct(&inputs, &outputs)?;
        Ok(Self { log, summary })
    }
}
