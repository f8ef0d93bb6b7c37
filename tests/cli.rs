//! The `arcgen` binary from the outside: `dynamics` and `inspect`.

use std::io::Write;
use std::process::{Command, Stdio};

use arcgen_controller::sample::{rng, uniform};

fn arcgen(args: &[&str], stdin: &str) -> (String, String, bool) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("arcgen runs");
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap(), out.status.success())
}

fn taus(stdout: &str) -> Vec<Vec<f64>> {
    stdout
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["tau"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
        })
        .collect()
}

#[test]
fn dynamics_generated_engine_matches_reference() {
    for robot in ["puma560", "stanford", "planar2"] {
        let n = if robot == "planar2" { 2 } else { 6 };
        let mut r = rng(21);
        let queries: String = (0..100)
            .map(|_| {
                let (q, qd, qdd) = (uniform(&mut r, n, 3.0), uniform(&mut r, n, 2.0), uniform(&mut r, n, 4.0));
                format!("{}\n", serde_json::json!({"q": q, "qd": qd, "qdd": qdd}))
            })
            .collect();
        let (reference, _, ok1) = arcgen(&["dynamics", "--robot", robot, "--engine", "reference"], &queries);
        let (generated, _, ok2) = arcgen(&["dynamics", "--robot", robot, "--engine", "generated"], &queries);
        assert!(ok1 && ok2);
        let (a, b) = (taus(&reference), taus(&generated));
        assert_eq!(a.len(), 100);
        for (x, y) in a.iter().zip(&b) {
            assert!(arcgen_controller::sample::rel_err(y, x) < 1e-12, "{robot}: {x:?} vs {y:?}");
        }
    }
}

#[test]
fn dynamics_reports_bad_lines_and_carries_on() {
    let good = r#"{"q":[0,0],"qd":[0,0],"qdd":[0,0]}"#;
    let input = format!("{good}\nnot json\n{{\"q\":[0],\"qd\":[0,0],\"qdd\":[0,0]}}\n{good}\n");
    let (out, err, ok) = arcgen(&["dynamics", "--robot", "planar2"], &input);
    assert!(!ok, "bad lines must make the exit status non-zero");
    assert_eq!(out.lines().count(), 2, "good lines are still answered: {out}");
    assert!(err.contains("stdin:2:"), "{err}");
    assert!(err.contains("stdin:3: `q` has 1 entries, robot `planar2` has 2 joints"), "{err}");
}

#[test]
fn dynamics_rejects_bad_robot_file_clearly() {
    let dir = std::env::temp_dir().join(format!("arcgen-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, "name = \"bad\"\ngravity = [0.0, 0.0, -9.81]\nlinks = []\n").unwrap();
    let (_, err, ok) = arcgen(&["dynamics", "--robot", file.to_str().unwrap()], "");
    assert!(!ok);
    assert!(err.contains("bad.toml:3:9: links: a robot needs at least one link"), "{err}");
    let (_, err, ok) = arcgen(&["dynamics", "--robot", "nosuchrobot"], "");
    assert!(!ok && err.contains("no built-in robot `nosuchrobot`"), "{err}");
}

#[test]
fn inspect_prints_a_quantity_down_to_the_inputs() {
    let (out, _, ok) = arcgen(&["inspect", "--robot", "planar2", "tau_2"], "");
    assert!(ok);
    assert!(out.contains("let tau2 = "), "{out}");
    assert!(out.contains("// inputs: ") && out.contains("q2") && out.contains("kd2"), "{out}");
    let (out, _, ok) = arcgen(&["inspect", "f_2^7"], "");
    assert!(ok && out.contains("let f2_7_"), "{out}");
    let (_, err, ok) = arcgen(&["inspect", "tau_9"], "");
    assert!(!ok && err.contains("no quantity or scalar `tau_9`"), "{err}");
}
