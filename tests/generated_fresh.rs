//! The committed `generated/` must be exactly what the generator produces now.
//!
//! `build.rs` rewrites `generated/` on every build, so comparing with the working tree would
//! always pass; this compares the generator's output with what git has committed (HEAD).

use std::path::Path;
use std::process::Command;

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git").arg("-C").arg(root).args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn committed_generated_code_is_fresh() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let Some(tracked) = git(root, &["ls-tree", "-r", "--name-only", "HEAD", "generated/"]) else {
        panic!("cannot read generated/ from git HEAD: run the tests from a git checkout with a commit");
    };
    let robots = arcgen_codegen::generate_all(&root.join("robots"), root).unwrap();
    let mut expected: Vec<String> =
        robots.iter().flat_map(|r| r.files.iter().map(|f| format!("generated/{}", f.path.display()))).collect();
    expected.sort();
    let mut committed: Vec<String> = tracked.lines().map(str::to_string).collect();
    committed.sort();
    assert_eq!(
        committed, expected,
        "the files committed under generated/ differ from what the generator produces: run `cargo build` and commit generated/"
    );
    for robot in &robots {
        for file in &robot.files {
            let path = format!("generated/{}", file.path.display());
            let at_head = git(root, &["show", &format!("HEAD:{path}")]).unwrap_or_default();
            assert!(at_head == file.contents, "{path} is stale in git: run `cargo build` and commit generated/");
        }
    }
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
