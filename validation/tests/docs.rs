//! The method documentation covers every registered method: `docs/methods.md`
//! names each one (in backticks) that `registry::methods()` lists, so a method
//! added to a family's table cannot go undocumented.

use stickslip_solvers::registry;

#[test]
fn every_registered_method_is_documented() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/methods.md");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let missing: Vec<&str> =
        registry::methods().map(|m| m.name).filter(|n| !text.contains(&format!("`{n}`"))).collect();
    assert!(missing.is_empty(), "not in docs/methods.md: {missing:?}");
}
