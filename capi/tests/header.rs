//! The checked-in `include/arcgen.h` is what cbindgen makes of `src/` with `cbindgen.toml`.
//!
//! After changing an exported function, a constant or a doc comment, regenerate it with
//!
//! ```sh
//! cargo test -p arcgen-c --test header -- --ignored
//! ```
//!
//! and commit the header with the change.

use std::path::{Path, PathBuf};

const REGENERATE: &str = "cargo test -p arcgen-c --test header -- --ignored";

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    crate_dir().join("include").join("arcgen.h")
}

/// The header as cbindgen generates it now, in memory (no `cargo metadata`: the crate's own
/// sources only, following `mod` declarations from `src/lib.rs`).
fn generate(dir: &Path) -> String {
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("capi/cbindgen.toml parses");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src").join("lib.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("the header is UTF-8")
}

#[test]
fn the_checked_in_header_is_current() {
    let fresh = generate(&crate_dir());
    let path = header_path();
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != fresh {
        let line = committed.lines().zip(fresh.lines()).position(|(a, b)| a != b).map_or_else(
            || format!("{} lines checked in, {} generated", committed.lines().count(), fresh.lines().count()),
            |i| format!("first difference at line {}", i + 1),
        );
        panic!("{} is stale ({line}); regenerate it with\n\n    {REGENERATE}\n\nand commit it", path.display());
    }
}

/// The header without its comments (the documentation may name Rust items; declarations not).
fn declarations(header: &str) -> String {
    let mut out = String::new();
    let mut rest = header;
    while let Some(start) = rest.find("/*") {
        out.push_str(&rest[..start]);
        rest = rest[start..].split_once("*/").map_or("", |(_, after)| after);
    }
    out.push_str(rest);
    out.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_header_exposes_no_rust_type() {
    let header = generate(&crate_dir());
    let code = declarations(&header);
    assert!(code.contains("typedef struct arcgen_controller arcgen_controller;"), "{code}");
    assert!(code.contains("typedef enum arcgen_status {"), "{code}");
    assert!(code.contains("ARCGEN_ERROR_NULL = -1,"), "{code}");
    for rust in ["Arcgen", "Failure", "BuiltRobot", "usize", "uintptr_t", "f64", "c_int", "c_char", "Option", "Box"] {
        assert!(!code.contains(rust), "a declaration of the header names the Rust item `{rust}`:\n{code}");
    }
    for guard in ["#ifndef ARCGEN_H", "#define ARCGEN_H", "#ifdef __cplusplus", "extern \"C\" {"] {
        assert!(header.contains(guard), "the header lacks `{guard}`");
    }
}

/// Rewrites `include/arcgen.h` (the regeneration command; ignored so that tests only check).
#[test]
#[ignore = "rewrites include/arcgen.h; run it after changing the API"]
fn regenerate_header() {
    let fresh = generate(&crate_dir());
    let path = header_path();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, fresh).unwrap();
    println!("wrote {}", path.display());
}
