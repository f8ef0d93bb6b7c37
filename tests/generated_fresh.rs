//! The committed `generated/` must be exactly what the generator produces now.
//!
//! `build.rs` rewrites `generated/` on every build, so comparing with the working tree would
//! always pass; `arcgen_codegen::stale_files` compares the generator's output with what git has
//! committed (HEAD), the same check a user's crate can run on a committed output folder.

use std::path::Path;

#[test]
fn committed_generated_code_is_fresh() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let robots = arcgen_codegen::generate_all(&root.join("robots"), root).unwrap();
    let stale = arcgen_codegen::stale_files(root, "generated", &robots)
        .unwrap_or_else(|e| panic!("cannot compare generated/ with git HEAD ({e}): run the tests from a git checkout"));
    assert!(stale.is_empty(), "stale in git: {stale:?}; run `cargo build` and commit generated/");
}

#[test]
fn generation_is_deterministic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let a = arcgen_codegen::generate_all(&root.join("robots"), root).unwrap();
    let b = arcgen_codegen::generate_all(&root.join("robots"), root).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.files, y.files, "{}: two runs of the generator differ", x.name);
    }
}
