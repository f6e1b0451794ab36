//! The documentation holds together: every `model.md §N`-style citation in
//! the code and the docs names a section that exists, no text cites the
//! specification's old home (`SPEC.md`, `shared/`), every relative link in
//! README and `docs/` points at a file that exists, and README stays a
//! front door (at most about 200 lines).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every text file under `dir` with one of `exts`, skipping build output.
fn files(dir: &Path, exts: &[&str], out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') {
                files(&p, exts, out);
            }
        } else if exts.iter().any(|e| name.ends_with(e)) {
            out.push(p);
        }
    }
}

/// The section numbers (`## N.`) of each doc in `docs/`.
fn sections() -> BTreeMap<String, Vec<u32>> {
    let mut out = BTreeMap::new();
    let mut docs = Vec::new();
    files(&root().join("docs"), &[".md"], &mut docs);
    for d in docs {
        let text = std::fs::read_to_string(&d).unwrap();
        let numbers = text
            .lines()
            .filter_map(|l| l.strip_prefix("## "))
            .filter_map(|l| l.split('.').next()?.trim().parse().ok())
            .collect();
        out.insert(
            d.file_name().unwrap().to_string_lossy().to_string(),
            numbers,
        );
    }
    out
}

fn texts() -> Vec<(PathBuf, String)> {
    let mut all = Vec::new();
    for dir in ["crates", "docs", "tests", "scripts", "bench", "scenarios"] {
        files(
            &root().join(dir),
            &[".rs", ".md", ".py", ".toml", ".pyi"],
            &mut all,
        );
    }
    all.push(root().join("README.md"));
    all.into_iter()
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect()
}

#[test]
fn every_cited_section_exists() {
    let sections = sections();
    let mut cited = 0;
    for (path, text) in texts() {
        for (i, _) in text.match_indices(".md §") {
            let start = text[..i]
                .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
                .map_or(0, |s| s + 1);
            let doc = format!("{}.md", &text[start..i]);
            let rest = &text[i + ".md §".len()..];
            let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
            let Ok(n) = digits.parse::<u32>() else {
                continue;
            };
            let Some(known) = sections.get(&doc) else {
                continue; // another project's file name
            };
            assert!(
                known.contains(&n),
                "{}: cites {doc} §{n}, which has sections {known:?}",
                path.display()
            );
            cited += 1;
        }
    }
    assert!(cited > 100, "only {cited} citations found");
}

#[test]
fn nothing_cites_the_old_specification() {
    for (path, text) in texts() {
        if path.ends_with("tests/docs.rs") {
            continue;
        }
        for needle in ["SPEC.md", "shared/"] {
            assert!(
                !text.contains(needle),
                "{} mentions {needle}",
                path.display()
            );
        }
    }
}

#[test]
fn relative_links_point_at_files_that_exist() {
    let mut docs = vec![root().join("README.md")];
    files(&root().join("docs"), &[".md"], &mut docs);
    for d in docs {
        let text = std::fs::read_to_string(&d).unwrap();
        for (i, _) in text.match_indices("](") {
            let target: String = text[i + 2..].chars().take_while(|c| *c != ')').collect();
            let target = target.split('#').next().unwrap_or("");
            if target.is_empty() || target.contains("://") {
                continue;
            }
            let p = d.parent().unwrap().join(target);
            assert!(
                p.exists(),
                "{}: link to {target}, which does not exist",
                d.display()
            );
        }
    }
}

#[test]
fn readme_is_a_front_door() {
    let lines = std::fs::read_to_string(root().join("README.md"))
        .unwrap()
        .lines()
        .count();
    assert!(lines <= 200, "README.md has {lines} lines");
}
