//! Whether a log under a default name may be replaced: a run replaces an
//! earlier log of the same scenario (the same file text), never a log of
//! another scenario that happens to share the name, nor a file that is
//! not an rdv log ([`check_replaceable`]).

use super::container::Container;
use super::open::LogKind;
use crate::error::Error;
use crate::files::read_bytes;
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
    // one read of the file; only its container and attachment matter here
    let bytes = read_bytes(path)?;
    let container = Container::parse(&bytes);
    let attached = container
        .as_ref()
        .ok()
        .filter(|c| LogKind::of(c).is_ok())
        .map(|c| c.attachment("scenario.toml"));
    match attached {
        Some(Some(text)) if text == scenario_text.as_bytes() => Ok(()),
        Some(_) => refuse("a log of another scenario of the same name"),
        None => refuse("something other than an rdv log"),
    }
}
