//! The example outputs in README.md and docs/ are the program's (issue 28):
//! each block between `<!-- example: rdv ARGS -->` and `<!-- /example -->`
//! is what `rdv ARGS` prints on standard output in a fresh directory,
//! indented four spaces, wall-clock times aside (`(0.12 s on 2 threads)`,
//! and with `example(time-column)` a table's last column). The test fails
//! when a block differs; `scripts/readme-examples` rewrites the blocks
//! (`RDV_WRITE_EXAMPLES=1`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use assert_cmd::Command;
use std::path::{Path, PathBuf};

const END: &str = "<!-- /example -->";

/// One example block: its file, command and the lines between the markers.
struct Example {
    args: Vec<String>,
    time_column: bool,
    /// Line range of the block's body (between the markers) in the file.
    body: std::ops::Range<usize>,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The files that may hold examples.
fn files() -> Vec<PathBuf> {
    let mut v = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v
}

fn examples(lines: &[&str]) -> Vec<Example> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim();
        let head = l
            .strip_prefix("<!-- example")
            .and_then(|r| r.strip_suffix("-->"));
        if let Some(head) = head {
            let (attrs, command) = head.split_once(':').expect("example: rdv ARGS");
            let args: Vec<String> = command.split_whitespace().map(String::from).collect();
            assert_eq!(args.first().map(String::as_str), Some("rdv"), "{l}");
            let end = (i + 1..lines.len())
                .find(|&j| lines[j].trim() == END)
                .unwrap_or_else(|| panic!("no {END} after {l}"));
            out.push(Example {
                args: args[1..].to_vec(),
                time_column: attrs.trim() == "(time-column)",
                body: i + 1..end,
            });
            i = end;
        }
        i += 1;
    }
    out
}

/// What `rdv args` prints, as an indented Markdown code block (with the
/// blank lines that set it off).
fn output(args: &[String]) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::cargo_bin("rdv")
        .unwrap()
        .current_dir(dir.path())
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{args:?}"
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut v = vec![String::new()];
    v.extend(
        text.lines()
            .map(|l| format!("    {l}").trim_end().to_string()),
    );
    v.push(String::new());
    v
}

/// A line with its wall-clock parts replaced by `*`.
fn masked(line: &str, time_column: bool) -> String {
    let mut s = line.to_string();
    if let Some(open) = s.find(" s on ") {
        if let Some(start) = s[..open].rfind('(') {
            if let Some(close) = s[open..].find(')') {
                s.replace_range(start..open + close + 1, "(* s on * threads)");
            }
        }
    }
    if time_column && !s.trim().is_empty() {
        if let Some(cut) = s.trim_end().rfind(' ') {
            s.truncate(cut);
            s = format!("{} *", s.trim_end());
        }
    }
    s
}

#[test]
fn example_outputs_in_the_docs_are_the_programs() {
    let write = std::env::var_os("RDV_WRITE_EXAMPLES").is_some();
    let mut found = 0;
    for file in files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let blocks = examples(&lines);
        if blocks.is_empty() {
            continue;
        }
        found += blocks.len();
        let mut rewritten: Vec<String> = Vec::new();
        let mut next = 0;
        for ex in &blocks {
            let actual = output(&ex.args);
            rewritten.extend(lines[next..ex.body.start].iter().map(|l| l.to_string()));
            if !write {
                let shown: Vec<String> = lines[ex.body.clone()]
                    .iter()
                    .map(|l| masked(l, ex.time_column))
                    .collect();
                let fresh: Vec<String> = actual.iter().map(|l| masked(l, ex.time_column)).collect();
                assert_eq!(
                    shown,
                    fresh,
                    "{}: the example of `rdv {}` differs from the program's output; run scripts/readme-examples",
                    file.display(),
                    ex.args.join(" ")
                );
            }
            rewritten.extend(actual);
            next = ex.body.end;
        }
        rewritten.extend(lines[next..].iter().map(|l| l.to_string()));
        if write {
            std::fs::write(&file, rewritten.join("\n") + "\n").unwrap();
        }
    }
    assert!(
        found >= 2,
        "the README's solve and docs/cli.md's sweep examples"
    );
}

#[test]
fn masking_hides_only_wall_clock_parts() {
    assert_eq!(
        masked("x: converged in 9 iterations (0.12 s on 2 threads)", false),
        "x: converged in 9 iterations (* s on * threads)"
    );
    assert_eq!(
        masked("x (1.5 s on 1 thread), more", false),
        "x (* s on * threads), more"
    );
    assert_eq!(
        masked("   0.5  converged  9   0.19", true),
        "   0.5  converged  9 *"
    );
    assert_eq!(
        masked("meeting 62.1 s after", false),
        "meeting 62.1 s after"
    );
}
