//! The fuzz targets' seed corpus and every crash they found, run as
//! ordinary tests (issue 23): each file under `fuzz/corpus/TARGET/` goes
//! through the same body as `cargo fuzz run TARGET` (fuzz/bodies.rs), and
//! must return without a panic. `scripts/fuzz` runs the targets themselves.

#![allow(clippy::unwrap_used)]

#[path = "../fuzz/bodies.rs"]
mod bodies;

use std::path::PathBuf;

/// The corpus files of `target`, sorted (at least one).
fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no corpus in {}", dir.display());
    files
}

/// Runs `body` on every corpus file of `target`.
fn run_corpus(target: &str, body: fn(&[u8])) {
    for path in corpus(target) {
        body(&std::fs::read(&path).unwrap());
    }
}

#[test]
fn scenario_corpus_parses_without_a_panic() {
    run_corpus("scenario", bodies::scenario);
}

#[test]
fn log_corpus_reads_without_a_panic() {
    run_corpus("log", bodies::log);
}

#[test]
fn flags_corpus_parses_without_a_panic() {
    run_corpus("flags", bodies::flags);
}

#[test]
fn mavlink_corpus_reads_without_a_panic() {
    run_corpus("mavlink", bodies::mavlink);
}
