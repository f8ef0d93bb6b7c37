//! `arcgen schedule` from the outside: robot.stg's known figures, the robot presets, Gantt
//! output and bad arguments.

use std::process::Command;

fn schedule(args: &[&str]) -> (serde_json::Value, bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_arcgen")).arg("schedule").args(args).output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v = serde_json::from_str(&stdout).unwrap_or(serde_json::Value::Null);
    (v, out.status.success(), String::from_utf8(out.stderr).unwrap())
}

const STG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/robot.stg");

#[test]
fn robot_stg_optimum_for_two_processors() {
    let (v, ok, err) = schedule(&["--stg", STG, "--procs", "2", "--json"]);
    assert!(ok, "{err}");
    assert_eq!((v["tasks"].as_u64(), v["total"].as_u64(), v["cp"].as_u64()), (Some(90), Some(2483), Some(569)));
    assert_eq!(v["length"].as_u64(), Some(1242));
    assert_eq!(v["optimal"].as_bool(), Some(true));
    let assigned: usize = v["assignment"].as_array().unwrap().iter().map(|p| p.as_array().unwrap().len()).sum();
    assert_eq!(assigned, 90, "every task is assigned once");
}

#[test]
fn robot_presets_schedule_on_two_to_four_processors() {
    for (grain, tasks, original) in [("coarse", 38, Some(2.65)), ("fine", 65, Some(4.34)), ("50", 50, None)] {
        for m in ["2", "3", "4"] {
            let (v, ok, err) = schedule(&["--grain", grain, "--procs", m, "--budget-ms", "200", "--json"]);
            assert!(ok, "{grain} m={m}: {err}");
            assert_eq!(v["tasks"].as_u64(), Some(tasks), "{grain}: a task count");
            let (total, cp, op_cp) =
                (v["total"].as_u64().unwrap(), v["cp"].as_u64().unwrap(), v["op_cp"].as_u64().unwrap());
            assert!(0 < op_cp && op_cp < cp, "{grain}: operation-level critical path {op_cp}, task graph's {cp}");
            assert!((v["parallelism"].as_f64().unwrap() - total as f64 / cp as f64).abs() < 1e-9);
            assert!(v["cut_scalars"].as_u64().unwrap() > 0, "{grain}: tasks hand scalars over");
            let theirs = v["original_parallelism"].as_f64();
            assert_eq!(theirs.is_some(), original.is_some(), "{grain}: the original's figure");
            assert!(theirs.zip(original).is_none_or(|(a, b)| (a - b).abs() < 0.01), "{grain}: {theirs:?}");
            let (len, lb, cp) =
                (v["length"].as_u64().unwrap(), v["lower_bound"].as_u64().unwrap(), v["cp"].as_u64().unwrap());
            assert!(cp <= lb && lb <= len, "{grain} m={m}: cp {cp}, bound {lb}, length {len}");
            assert!(len <= v["cpmisf_length"].as_u64().unwrap(), "DF/IHS never loses to its first leaf");
        }
    }
}

#[test]
fn gantt_chart_is_written() {
    let path = std::env::temp_dir().join(format!("arcgen-gantt-{}.svg", std::process::id()));
    let (json, ok, err) = schedule(&["--procs", "2", "--gantt", path.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let length = json["length"].as_u64().unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("P1"), "not a two-processor chart");
    for text in [
        "time (operations, estimated)",
        "upward pass",
        "regressor columns f and updates ȧ",
        "downward pass",
        &format!("length {length}"),
    ] {
        assert!(svg.contains(text), "the chart has no `{text}`: an axis unit, a legend entry, the makespan");
    }
    std::fs::remove_file(path).unwrap();
}

#[test]
fn bad_arguments_are_explained() {
    let (_, ok, err) = schedule(&["--comm", "5"]);
    assert!(!ok && err.contains("expected LATENCY,PER_SCALAR"), "{err}");
    let (_, ok, err) = schedule(&["--grain", "medium"]);
    assert!(!ok && err.contains("--grain `medium`"), "{err}");
    let (_, ok, err) = schedule(&["--grain", "0"]);
    assert!(!ok && err.contains("number of tasks must be between 1"), "{err}");
    let (_, ok, err) = schedule(&["--stg", "/nonexistent.stg"]);
    assert!(!ok && err.contains("/nonexistent.stg"), "{err}");
}

#[test]
fn measured_costs_from_calibrate_feed_the_scheduler() {
    let file = std::env::temp_dir().join(format!("arcgen-cal-{}.json", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_arcgen"))
        .args(["calibrate", "--grain", "coarse", "--out", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (v, ok, err) =
        schedule(&["--grain", "coarse", "--costs", file.to_str().unwrap(), "--budget-ms", "200", "--json"]);
    assert!(ok, "{err}");
    assert!(v["source"].as_str().unwrap().contains("measured costs"), "{v}");
    assert!(v["comm"]["latency"].as_u64().unwrap() > 0, "the measured hand-off becomes the communication model");
    assert!(v["length"].as_u64().unwrap() >= v["lower_bound"].as_u64().unwrap());
    let (_, ok, err) = schedule(&["--grain", "40", "--costs", file.to_str().unwrap()]);
    assert!(!ok && err.contains("--costs needs a generated grain"), "{err}");
    std::fs::remove_file(file).unwrap();
}
