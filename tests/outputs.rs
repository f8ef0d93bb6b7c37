//! What the commands write and read, as an attacker or a careless user would try it: special
//! files and symlinks as outputs, bad output paths found before the run, every output written
//! even when one fails, parent folders created, endless input files refused at a cap, and
//! schedules that respect their budget and limits.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn arcgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_arcgen")).args(args).output().expect("arcgen runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arcgen-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const ROBOT_STG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/robot.stg");

#[test]
fn special_files_are_never_replaced() {
    for args in [
        vec!["schedule", "--stg", ROBOT_STG, "--gantt", "/dev/null"],
        vec!["simulate", "--duration", "0.01", "--save-estimates", "/dev/null"],
        vec!["simulate", "--duration", "0.01", "--csv", "/dev/null"],
        vec!["export", "--out", "/dev/null"],
    ] {
        let out = arcgen(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            stderr(&out).contains("/dev/null") && stderr(&out).contains("not a regular file"),
            "{args:?}: {}",
            stderr(&out)
        );
    }
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device_like());
}

/// `is_char_device` without importing the Unix extension trait at every use.
trait CharDevice {
    fn is_char_device_like(&self) -> bool;
}

impl CharDevice for std::fs::FileType {
    fn is_char_device_like(&self) -> bool {
        use std::os::unix::fs::FileTypeExt;
        self.is_char_device()
    }
}

#[test]
fn a_symlinked_output_is_written_through_and_stays_a_link() {
    let dir = temp_dir("link");
    let (real, link) = (dir.join("real.json"), dir.join("link.json"));
    std::fs::write(&real, "old").unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let out = arcgen(&["simulate", "--duration", "0.02", "--save-estimates", s(&link)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link is still a link");
    assert!(std::fs::read_to_string(&real).unwrap().contains("arcgen-estimates"), "its target got the estimates");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_output_paths_fail_before_the_run_and_good_ones_get_their_folders() {
    let dir = temp_dir("paths");
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    // Two bad paths: both reported, at once, before any simulating (a 10⁵ s run would take hours).
    let out = arcgen(&[
        "simulate",
        "--duration",
        "100000",
        "--plot",
        s(&file.join("plots")),
        "--csv",
        s(&file.join("run.csv")),
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("cannot write plots there") && err.contains("cannot write the CSV file"), "{err}");
    // The README's example in a fresh clone: out/ does not exist yet.
    let out_dir = dir.join("out");
    let out = arcgen(&["simulate", "--duration", "0.05", "--plot", s(&out_dir), "--csv", s(&out_dir.join("run.csv"))]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(out_dir.join("run.csv").is_file() && out_dir.join("lyapunov.png").is_file());
    let nested = dir.join("x/y/est.json");
    let out = arcgen(&["simulate", "--duration", "0.02", "--save-estimates", s(&nested)]);
    assert!(out.status.success() && nested.is_file(), "{}", stderr(&out));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn endless_input_files_are_refused_at_the_cap() {
    for args in [
        vec!["schedule", "--stg", "/dev/zero"],
        vec!["dynamics", "--robot", "/dev/zero.toml"],
        vec!["simulate", "--duration", "0.01", "--load-estimates", "/dev/zero"],
        vec!["schedule", "--costs", "/dev/zero"],
    ] {
        let out = arcgen(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = stderr(&out);
        assert!(
            err.contains("/dev/zero") && (err.contains("larger than") || err.contains("No such file")),
            "{args:?}: {err}"
        );
    }
    let out = arcgen(&["dynamics", "--robot", "/dev/zero"]);
    assert!(stderr(&out).contains("larger than 64 MiB"), "{}", stderr(&out));
}

#[test]
fn schedules_respect_the_budget_and_the_processor_limit() {
    let dir = temp_dir("stg");
    let n = 100_000;
    let mut stg = format!("{n}\n0 1 0\n");
    for i in 1..n {
        stg.push_str(&format!("{i} 1 1 {}\n", i - 1));
    }
    let chain = dir.join("chain.stg");
    std::fs::write(&chain, stg).unwrap();
    let started = std::time::Instant::now();
    let out = arcgen(&["schedule", "--stg", s(&chain), "--procs", "4", "--budget-ms", "300", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    // Generous: it used to run for minutes; parsing and printing 10⁵ tasks take their share.
    assert!(started.elapsed().as_secs_f64() < 20.0, "took {:?}", started.elapsed());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["length"], n, "one processor runs the chain");
    for procs in ["0", "65537", "18446744073709551615"] {
        let out = arcgen(&["schedule", "--stg", ROBOT_STG, "--procs", procs]);
        assert!(!out.status.success());
        assert!(stderr(&out).contains("--procs must be between 1 and 65536"), "{procs}: {}", stderr(&out));
    }
    let out = arcgen(&["schedule", "--stg", ROBOT_STG, "--procs", "10000", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["length"], 569, "enough processors reach the critical path");
    std::fs::remove_dir_all(&dir).unwrap();
}
