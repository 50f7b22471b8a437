//! The documents a newcomer reads stay true to the code: the key reference is the key table,
//! the README's first commands are the ones CI runs, and relative links lead somewhere.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// docs/guide/keys.md is `esail keys --markdown`: a key added, removed or reworded in
/// src/case/keys.rs without regenerating the page fails here.
#[test]
fn the_key_reference_is_the_key_table() {
    let committed = read("docs/guide/keys.md");
    let generated = esail::case::keys_markdown();
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or(
                committed.lines().count().min(generated.lines().count()),
                |i| i,
            )
            + 1;
        panic!(
            "docs/guide/keys.md differs from the key table (first at line {line}); regenerate it: \
             cargo run --release -- keys --markdown > docs/guide/keys.md"
        );
    }
}

/// The README's first code block is exactly the two commands a newcomer types, and CI runs
/// the test command it gives.
#[test]
fn the_readme_starts_with_the_two_commands() {
    let readme = read("README.md");
    let block: Vec<&str> = readme
        .split("```")
        .nth(1)
        .expect("README.md has a code block")
        .lines()
        .skip(1) // the fence's language tag
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('#').next().unwrap_or_default().trim())
        .collect();
    assert_eq!(
        block,
        ["cargo run --release -- run --case A", "cargo test"],
        "README.md's first code block"
    );
    assert!(
        read(".ci/run")
            .lines()
            .any(|l| l.trim_start().starts_with("cargo test")),
        ".ci/run runs the README's test command"
    );
    let lines = readme.lines().count();
    assert!(lines <= 150, "README.md has {lines} lines; at most 150");
    let lines = read("BENCHMARKS.md").lines().count();
    assert!(lines <= 400, "BENCHMARKS.md has {lines} lines; at most 400");
}

/// Every relative Markdown link in the README, BENCHMARKS.md and the guide names a file
/// that exists (anchors and web addresses are not checked).
#[test]
fn relative_links_lead_to_files() {
    let mut pages = vec![PathBuf::from("README.md"), PathBuf::from("BENCHMARKS.md")];
    for entry in std::fs::read_dir(root().join("docs/guide")).expect("docs/guide") {
        let path = entry.expect("a directory entry").path();
        if path.extension().is_some_and(|e| e == "md") {
            pages.push(path.strip_prefix(root()).expect("under the root").into());
        }
    }
    let mut broken = Vec::new();
    for page in &pages {
        let text = read(page.to_str().expect("a UTF-8 path"));
        let dir = page.parent().unwrap_or(Path::new(""));
        for (i, _) in text.match_indices("](") {
            let rest = &text[i + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = rest[..end].split('#').next().unwrap_or_default();
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            if !root().join(dir).join(target).exists() {
                broken.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "links to missing files: {broken:?}");
}
