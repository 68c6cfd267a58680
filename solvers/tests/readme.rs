//! The README's library example is `examples/quickstart.rs`, word for word, in the
//! repository README and in this crate's README; the crate docs include the file
//! itself. So the example a new user copies is the one the test suite compiles
//! against this crate as an outside user would (as an example target and as a
//! doctest) and runs (`cargo test` runs the quickstart example as a program).

/// The first fenced `rust` block after `heading` in `text`.
fn rust_block_after(text: &str, heading: &str) -> String {
    let start = text.find(heading).unwrap_or_else(|| panic!("no '{heading}' section"));
    let rest = &text[start..];
    let open = rest.find("```rust\n").expect("a rust code block") + "```rust\n".len();
    let close = rest[open..].find("```").expect("a closed code block");
    rest[open..open + close].to_string()
}

#[test]
fn readme_examples_are_the_quickstart() {
    let quickstart = include_str!("../examples/quickstart.rs");
    let crate_readme = include_str!("../README.md");
    assert_eq!(rust_block_after(crate_readme, "## Example"), quickstart, "solvers/README.md");
    // The repository README lies outside the published crate: read it where it exists.
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    match std::fs::read_to_string(root) {
        Ok(text) => assert_eq!(rust_block_after(&text, "## Use as a library"), quickstart, "README.md"),
        Err(e) => eprintln!("skipped the repository README ({root}: {e}): not in a checkout"),
    }
}
