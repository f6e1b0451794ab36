//! README's onboard example is the crate root's doctest (which compiles and
//! runs it), line for line: the README cannot show code that does not build.

#![allow(clippy::unwrap_used, clippy::expect_used)]

/// The lines of the first fenced block after `opening` in `text`.
fn block<'a>(text: &'a str, opening: &str) -> Vec<&'a str> {
    let start = text.find(opening).expect("no such block") + opening.len();
    let rest = &text[start..];
    let end = rest.find("```").expect("unterminated block");
    rest[..end].lines().filter(|l| !l.is_empty()).collect()
}

#[test]
fn readme_onboard_example_is_the_crate_doctest() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("../../README.md")).unwrap();
    let lib = std::fs::read_to_string(root.join("src/lib.rs")).unwrap();
    let doc: String = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .filter(|l| !l.starts_with("# ") && *l != "#")
        .collect::<Vec<_>>()
        .join("\n");
    let from_readme = block(&readme, "```rust\n");
    let from_doc = block(&doc, "```\n");
    assert!(from_readme.len() >= 8, "{from_readme:?}");
    assert_eq!(from_readme, from_doc);
}
