//! The README's library example is the crate's example `examples/plan.rs` (which the crate
//! docs run as a doctest): the two never drift apart.

use std::path::Path;

/// The code of `examples/plan.rs` without its opening module doc.
fn example() -> String {
    let text = include_str!("../examples/plan.rs");
    let code = text.lines().skip_while(|l| l.starts_with("//!"));
    let code: Vec<&str> = code.skip_while(|l| l.is_empty()).collect();
    code.join("\n") + "\n"
}

/// The first `rust` block after the README's "As a library" heading.
fn readme_snippet(readme: &str) -> Option<String> {
    let section = &readme[readme.find("### As a library")?..];
    let start = section.find("```rust\n")? + "```rust\n".len();
    let end = start + section[start..].find("```\n")?;
    Some(section[start..end].to_string())
}

#[test]
fn the_readme_shows_the_example_that_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if !root.join("Cargo.toml").is_file() {
        // A packaged crate: no workspace README to compare with.
        return;
    }
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let snippet = readme_snippet(&readme).expect("README: no rust block under `As a library`");
    assert_eq!(snippet, example(), "README and examples/plan.rs differ");
    let body = snippet.lines().filter(|l| l.starts_with("    ")).count();
    let imports = snippet.lines().filter(|l| l.starts_with("use ")).count();
    assert!(body <= 9 && imports == 2, "{body} lines, {imports} imports");
}
