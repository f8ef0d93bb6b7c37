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

fn arcgen_bytes(args: &[&str], stdin: &[u8]) -> (String, String, bool) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("arcgen runs");
    child.stdin.take().unwrap().write_all(stdin).unwrap();
    let out = child.wait_with_output().unwrap();
    (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap(), out.status.success())
}

#[test]
fn dynamics_reports_invalid_utf8_arrays_and_overflow_by_line_and_goes_on() {
    let good = br#"{"q":[0,0],"qd":[0,0],"qdd":[0,0]}"#;
    let mut input = Vec::new();
    for line in [
        &good[..],
        b"{\"q\":[0,0],\"qd\":[0,0],\"qdd\":[0,\xc3]}",
        b"[[0,0],[0,0],[0,0]]",
        br#"{"q":[0,0],"qd":[1e200,1e200],"qdd":[0,0]}"#,
        b"\"q\"",
        &good[..],
    ] {
        input.extend_from_slice(line);
        input.push(b'\n');
    }
    for engine in ["reference", "generated"] {
        let (out, err, ok) = arcgen_bytes(&["dynamics", "--robot", "planar2", "--engine", engine], &input);
        assert!(!ok, "{engine}: bad lines make the exit status non-zero");
        assert_eq!(out.lines().count(), 2, "{engine}: the good lines before and after are answered: {out}");
        assert!(!out.contains("null"), "{engine}: no non-finite torque is printed: {out}");
        assert!(err.contains("stdin:2: not UTF-8 (byte 32 "), "{engine}: {err}");
        assert!(
            err.contains("stdin:3: expected an object {\"q\":[..],\"qd\":[..],\"qdd\":[..]}, found an array"),
            "{err}"
        );
        assert!(err.contains("stdin:4: `tau[0]` (joint `joint1`) is "), "{engine}: {err}");
        assert!(err.contains("τ is not finite for these inputs"), "{engine}: {err}");
        assert!(err.contains("stdin:5: expected an object") && err.contains("found a string"), "{err}");
        assert_eq!(err.lines().count(), 4, "{engine}: one message per bad line: {err}");
    }
}

/// Runs `arcgen args` with its standard output a pipe that is closed after `read` bytes (0:
/// before the command writes anything) and returns its exit status and standard error.
fn with_early_closed_stdout(args: &[&str], stdin: &[u8], read: usize) -> (bool, String) {
    use std::io::Read;
    let mut child = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("arcgen runs");
    let mut stdout = child.stdout.take().unwrap();
    let mut stdin_pipe = child.stdin.take().unwrap();
    let input = stdin.to_vec();
    // The command may stop reading once its output is gone: writing its input can then fail.
    let feeder = std::thread::spawn(move || {
        let _ = stdin_pipe.write_all(&input);
    });
    let mut buf = vec![0u8; read];
    stdout.read_exact(&mut buf).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn every_printing_command_exits_quietly_when_the_reader_closes_the_pipe() {
    let dir = std::env::temp_dir().join(format!("arcgen-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cal = dir.join("cal.json");
    let line = "{\"q\":[0,0],\"qd\":[0,0],\"qdd\":[0,0]}\n".repeat(20_000);
    let commands: [(&[&str], &[u8]); 7] = [
        (&["bench", "--robot", "planar2", "--cycles", "200", "--max-workers", "2"], b""),
        (&["schedule", "--grain", "coarse", "--procs", "2", "--budget-ms", "100"], b""),
        (&["calibrate", "--robot", "planar2", "--grain", "coarse", "--out", cal.to_str().unwrap()], b""),
        (&["simulate", "--robot", "planar2", "--duration", "0.05"], b""),
        (&["inspect", "--robot", "puma560"], b""),
        (&["dynamics", "--robot", "planar2"], line.as_bytes()),
        (&["export", "--robot", "puma560"], b""),
    ];
    for (args, stdin) in commands {
        // Closed before the first write, and after the first few bytes (the big outputs go on).
        let reads: &[usize] = if args[0] == "bench" || args[0] == "calibrate" { &[0] } else { &[0, 8] };
        for &read in reads {
            let (ok, stderr) = with_early_closed_stdout(args, stdin, read);
            assert!(!stderr.contains("panicked"), "{args:?} after {read} bytes: {stderr}");
            assert!(ok && stderr.is_empty(), "{args:?} after {read} bytes must exit 0 quietly: {stderr}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn negative_and_zero_numbers_reach_the_real_validation() {
    let runs: [(&[&str], &str); 9] = [
        (&["simulate", "--payload-mass", "-1"], "payload mass must be finite and ≥ 0, not -1"),
        (&["simulate", "--duration", "-1"], "duration must be positive and finite, not -1"),
        (&["simulate", "--lambda", "-2.5"], "lambda must be positive and finite, not -2.5"),
        (&["simulate", "--substeps", "-3"], "-3 is out of range: expected a whole number ≥ 1"),
        (&["simulate", "--record-every", "5"], "--record-every sets the interval of the --csv and --plot"),
        (&["bench", "--cycles", "-5"], "-5 is out of range: expected a whole number from 1 to"),
        (&["bench", "--cycles", "0"], "'--cycles <CYCLES>': 0 is out of range"),
        (&["bench", "--max-workers", "0"], "0 is out of range: expected a whole number from 1 to 16"),
        (&["bench", "--wait", "spin", "--spins", "10"], "--spins applies to --wait yield and --wait park"),
    ];
    for (args, message) in runs {
        let (_, err, ok) = arcgen(args, "");
        assert!(!ok, "{args:?} must fail");
        assert!(err.starts_with("error: ") && err.contains(message), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    let more: [(&[&str], &str); 4] = [
        (&["bench", "--cycles", "20000000"], "at most 10000000 cycles are timed per configuration"),
        (&["bench", "--period-us", "0"], "0 is out of range"),
        (&["schedule", "--comm", "-1,2"], "latency `-1`: -1 is out of range"),
        (&["calibrate", "--grain", "fine", "--grain", "fine"], "--grain `fine` is given twice"),
    ];
    for (args, message) in more {
        let (_, err, ok) = arcgen(args, "");
        assert!(!ok && err.contains(message), "{args:?}: {err}");
    }
}

#[test]
fn schedule_text_names_algorithms_bounds_and_tasks_in_words() {
    // Eight processors: the coarse cut's parallelism (above 4) makes the critical path bind.
    let (out, err, ok) = arcgen(&["schedule", "--grain", "coarse", "--procs", "8"], "");
    assert!(ok, "{err}");
    // The robot's numbers change with the generator; the wording is what is checked here.
    let cp = out.split("critical path ").nth(1).and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next()).unwrap();
    assert!(out.contains(&format!("lower bound {cp}, from the critical path")), "{out}");
    assert!(
        out.contains(&format!("DF/IHS length {cp}: proved optimal: it reaches the lower bound (the critical path)")),
        "{out}"
    );
    assert!(
        out.contains(&format!("P0 (busy {cp}, ")) && out.contains("tau_1") && out.contains(" (0)"),
        "task names in the lists: {out}"
    );
    let stg = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/robot.stg");
    let (out, err, ok) = arcgen(&["schedule", "--stg", stg, "--procs", "3"], "");
    assert!(ok, "{err}");
    assert!(out.contains("lower bound 843, from the load-density bound"), "{out}");
    assert!(out.contains("(the load-density bound)"), "{out}");
    let (out, _, ok) = arcgen(&["schedule", "--stg", stg, "--procs", "3", "--algo", "cpmisf"], "");
    assert!(ok && out.contains("CP/MISF length 847: not proved optimal"), "{out}");
    for debug in ["Dfihs", "Cpmisf", "ProvedLowerBound", "Exhausted", "TimeBudget", "NodeBudget"] {
        assert!(!out.contains(debug), "Rust names in the text: {out}");
    }
    let (json, _, ok) = arcgen(&["schedule", "--grain", "coarse", "--procs", "8", "--json"], "");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(ok && v["stop"] == "ProvedLowerBound" && v["algo"] == "dfihs" && v["bound"] == "critical_path", "{v}");
}
