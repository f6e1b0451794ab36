//! Helpers shared by the end-to-end tests of the `rdv` binary.

#![allow(clippy::unwrap_used)]

use std::path::Path;

/// The names in `dir`, sorted.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
