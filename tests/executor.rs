//! The executor on the generated task graphs: bit for bit the fused kernel, for every preset,
//! schedule (CP/MISF and DF/IHS, communication-oblivious and -aware, random valid ones, every
//! split of the whole-link cut) and
//! worker count, over thousands of cycles with changing inputs; and the `calibrate` and
//! `bench` commands from the outside. Run it optimised too: `cargo test --release --test executor`.
//! Owns only these tests; the hand-built-table tests are in `controller/tests/executor.rs`.

use std::process::Command;

use arcgen::robots::{BUILT, BuiltRobot};
use arcgen_controller::executor::{Calibration, Config, Executor, Pin, Wait, false_sharing};
use arcgen_controller::law::{LawInput, LawOutput};
use arcgen_controller::sample::{Rng, control_stream, law_input, rng};
use arcgen_controller::schedule::{Budget, CommModel, Schedule, Slot, cp_misf, df_ihs, from_lists};
use arcgen_controller::taskgraph::GeneratedGraph;
use rand::RngExt;

/// A communication model in the generator's cost unit (operations): a hand-off costs about
/// as much as a small task.
const AWARE: CommModel = CommModel { latency: 60, per_scalar: 2 };

/// Every task on a random processor, each processor's tasks in a random topological order.
fn random_schedule(graph: &GeneratedGraph, m: usize, r: &mut Rng) -> Schedule {
    let n = graph.tasks.len();
    let mut missing: Vec<usize> = graph.tasks.iter().map(|t| t.preds.len()).collect();
    let mut ready: Vec<usize> = (0..n).filter(|&t| missing[t] == 0).collect();
    let mut slots = Vec::with_capacity(n);
    while !ready.is_empty() {
        let t = ready.swap_remove(r.random_range(0..ready.len()));
        let start = slots.len() as u64;
        slots.push(Slot { task: t, proc: r.random_range(0..m), start, finish: start });
        for (s, task) in graph.tasks.iter().enumerate() {
            if task.preds.iter().any(|&(p, _)| p as usize == t) {
                missing[s] -= 1;
                if missing[s] == 0 {
                    ready.push(s);
                }
            }
        }
    }
    Schedule { procs: m, length: n as u64, slots }
}

/// The schedules every graph is run with, named.
fn schedules(graph: &GeneratedGraph, max_m: usize, r: &mut Rng) -> Vec<(String, Schedule)> {
    let tg = graph.task_graph();
    let mut out = vec![("M=1 cp_misf".to_string(), cp_misf(&tg, 1, &CommModel::none()))];
    for m in 2..=max_m {
        for (cname, comm) in [("oblivious", CommModel::none()), ("aware", AWARE)] {
            let list = cp_misf(&tg, m, &comm);
            let search = df_ihs(&tg, m, &comm, Budget::nodes(20_000)).schedule;
            for (sname, s) in [("cp_misf", list), ("df_ihs", search)] {
                s.validate(&tg, &comm).unwrap_or_else(|e| panic!("{} {sname} M={m}: {e}", graph.preset));
                out.push((format!("M={m} {sname} {cname}"), s));
            }
        }
        out.push((format!("M={m} random"), random_schedule(graph, m, r)));
    }
    // The whole-link cut: every split of the chain between two workers, and one into three.
    let at = graph.link_splits();
    let three = match at[..] {
        [first, .., last] if max_m >= 3 => Some(vec![first, last]),
        _ => None,
    };
    for starts in at.iter().map(|&j| vec![j]).chain(three) {
        let lists = graph.link_lists(&starts).unwrap_or_else(|| panic!("links {starts:?}: no lists"));
        let s = from_lists(&tg, &lists, &AWARE).unwrap_or_else(|| panic!("links {starts:?} deadlock"));
        s.validate(&tg, &AWARE).unwrap_or_else(|e| panic!("links {starts:?}: {e}"));
        out.push((format!("links split after {starts:?}"), s));
    }
    out
}

/// Runs every schedule of every preset of `built` for `cycles` cycles and compares each
/// cycle's output bits with the fused kernel's. Runs of 50 cycles alternate between inputs
/// that change everywhere and a control stream whose gains hold still (the arena then keeps
/// those slots from earlier cycles).
fn bit_for_bit(built: &BuiltRobot, cycles: usize, max_m: usize, wait: Wait) {
    let robot = built.robot().unwrap();
    let mut r = rng(11);
    let stream = control_stream(&mut r, &robot, cycles);
    let inputs: Vec<LawInput> = stream
        .into_iter()
        .enumerate()
        .map(|(c, s)| if c / 50 % 2 == 0 { law_input(&mut r, &robot) } else { s })
        .collect();
    let fused: Vec<LawOutput> = inputs
        .iter()
        .map(|i| {
            let mut o = LawOutput::zeros(robot.dof());
            built.step(i, &mut o).unwrap();
            o
        })
        .collect();
    let mut out = LawOutput::zeros(robot.dof());
    for graph in built.graphs {
        for (name, s) in schedules(graph, max_m, &mut r) {
            let config = Config { wait, pin: Pin::Helpers, deadline: None };
            let mut ex = Executor::new(graph, &s, config).unwrap_or_else(|e| panic!("{} {name}: {e}", graph.preset));
            for (c, (input, want)) in inputs.iter().zip(&fused).enumerate() {
                ex.step(input, &mut out).unwrap();
                let same = out.as_slice().iter().zip(want.as_slice()).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{} {} {name}: cycle {c} differs from the fused kernel", built.name, graph.preset);
            }
        }
    }
}

/// On a split of the chain between workers, only the two chains cross: the helper waits once
/// for the upward chain and the caller once for the downward chain.
#[test]
fn link_splits_hand_over_only_the_two_chains() {
    for built in BUILT {
        let graph = built.graphs.iter().find(|g| g.preset == "links").expect("every robot has the links cut");
        assert!(graph.link_lists(&[0]).is_none() && graph.link_lists(&[graph.dof]).is_none());
        // A split inside a segment has no lists; every link of a short chain is a segment.
        let splits = graph.link_splits();
        for j in 1..graph.dof {
            assert_eq!(graph.link_lists(&[j]).is_some(), splits.contains(&j), "{} split after link {j}", built.name);
        }
        assert_eq!(splits.len() == graph.dof - 1, graph.dof <= 8, "{}: splits {splits:?}", built.name);
        let tg = graph.task_graph();
        for &j in &splits {
            let lists = graph.link_lists(&[j]).unwrap();
            // Each worker computes its links' angles first: a helper's while the upward
            // chain is still coming.
            for list in &lists {
                let trig: Vec<bool> = list.iter().map(|&t| graph.tasks[t].name.starts_with("trig_")).collect();
                assert!(trig.windows(2).all(|w| w[0] || !w[1]), "{} split after link {j}: {list:?}", built.name);
            }
            let s = from_lists(&tg, &lists, &CommModel::none()).unwrap();
            let config = Config { wait: Wait::Spin, pin: Pin::None, deadline: None };
            let ex = Executor::new(graph, &s, config).unwrap();
            // One when the helper's downward step feeds nothing below (a tip link whose τ
            // alone is left after its local force).
            assert!((1..=2).contains(&ex.handoffs()), "{} split after link {j}: {}", built.name, ex.handoffs());
        }
    }
}

/// Each worker of a whole-link split has its inputs, outputs, estimates and hand-overs in
/// 128-byte blocks of its own: no block is written by two threads in a cycle, or pulled by
/// one for values the other did not change; with and without resident estimates. (The check
/// itself is tested on a table laid out in law order, where it finds both kinds.)
#[test]
fn whole_link_splits_share_no_cache_line() {
    for built in BUILT {
        let graph = built.graphs.iter().find(|g| g.preset == "links").expect("every robot has the links cut");
        let tg = graph.task_graph();
        let one = from_lists(&tg, &[(0..graph.tasks.len()).collect()], &CommModel::none()).unwrap();
        let splits = graph
            .link_splits()
            .into_iter()
            .map(|j| from_lists(&tg, &graph.link_lists(&[j]).unwrap(), &CommModel::none()).unwrap());
        for (i, s) in std::iter::once(one).chain(splits).enumerate() {
            for resident in [false, true] {
                let shared = false_sharing(graph, &s, resident).unwrap();
                assert_eq!(shared, [], "{} split {i} (resident: {resident})", built.name);
            }
        }
    }
}

#[test]
fn puma560_is_bit_for_bit_the_fused_kernel_for_every_preset_schedule_and_worker_count() {
    let puma = arcgen::robots::by_name("puma560").unwrap();
    bit_for_bit(puma, 10_000, 3, Wait::SpinThenYield { spins: 256 });
}

#[test]
fn every_robot_and_wait_policy_is_bit_for_bit_the_fused_kernel() {
    for (k, built) in BUILT.iter().enumerate() {
        let wait = [Wait::Spin, Wait::SpinThenYield { spins: 64 }, Wait::SpinThenPark { spins: 64 }][k % 3];
        bit_for_bit(built, 1_000, 2, wait);
    }
}

fn arcgen(args: &[&str]) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_arcgen")).args(args).output().expect("arcgen runs");
    let (stdout, stderr) = (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap());
    assert!(out.status.success(), "arcgen {args:?} failed: {stderr}");
    (stdout, stderr)
}

#[test]
fn calibrate_writes_a_calibration_the_graphs_accept() {
    let dir = std::env::temp_dir().join(format!("arcgen-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("planar2.json");
    let (stdout, _) = arcgen(&["calibrate", "--robot", "planar2", "--out", file.to_str().unwrap()]);
    assert!(stdout.contains("hand-off"), "{stdout}");
    let cal = Calibration::read(&file).unwrap();
    assert!(cal.kernel_ns.is_some_and(|k| k > 0.0), "the kernel's time: {:?}", cal.kernel_ns);
    let built = arcgen::robots::by_name("planar2").unwrap();
    for graph in built.graphs {
        assert_eq!(cal.task_costs_ps(graph).unwrap().len(), graph.tasks.len());
        // A time with the update for exactly the tasks that host one.
        let p = cal.preset(graph).unwrap();
        for (t, spec) in p.tasks.iter().zip(graph.tasks) {
            assert_eq!(t.resident_ns.is_some(), !spec.updates.is_empty(), "{} {}", graph.preset, t.name);
        }
        assert!(p.resident_io_ns.is_some_and(|t| t > 0.0), "{p:?}");
    }
    assert!(stdout.contains("estimates resident: the "), "{stdout}");
    let only = dir.join("fine.json");
    arcgen(&["calibrate", "--robot", "planar2", "--grain", "fine", "--out", only.to_str().unwrap()]);
    let cal = Calibration::read(&only).unwrap();
    assert_eq!(cal.presets.iter().map(|p| p.preset.as_str()).collect::<Vec<_>>(), ["fine"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_reports_every_configuration_and_an_auto_choice_in_json() {
    let (stdout, _) = arcgen(&["bench", "--robot", "planar2", "--json", "--auto", "--cycles", "2000"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for key in ["robot", "generated_ns", "reference_ns", "ratio", "ops_generated", "ops_naive"] {
        assert!(v.get(key).is_some(), "missing `{key}`: {v}");
    }
    let configs = v["executor"]["configs"].as_array().unwrap();
    assert!(configs.iter().any(|c| c["name"] == "kernel"), "{v}");
    assert!(configs.iter().any(|c| c["workers"] == 1 && c["preset"] == "fine"), "{v}");
    // The whole-link cut with resident estimates, on one worker and split, and the serial
    // controller they compare with.
    let resident: Vec<_> = configs.iter().filter(|c| c["kind"] == "resident").collect();
    assert!(resident.len() == 2 && resident.iter().all(|c| c["preset"] == "links"), "{v}");
    assert!(v["executor"]["serial_controller"]["median_ns"].as_f64().is_some_and(|x| x > 0.0), "{v}");
    for c in configs {
        for key in ["median_ns", "p99_ns", "p999_ns", "max_ns"] {
            assert!(c["latency"][key].as_f64().is_some_and(|x| x > 0.0), "{key} in {c}");
        }
    }
    let auto = &v["executor"]["auto"];
    assert!(auto["choice"].is_string() && auto["reason"].is_string(), "{v}");
    // The model runs on each round's own calibration: on one worker it adds up the task times,
    // which that calibration scales to its serial cycle, so a one-worker prediction without
    // resident estimates is the median over the rounds of the preset's serial cycle (to the
    // picosecond each task's cost is rounded to).
    let rounds = v["executor"]["round_calibrations"].as_array().unwrap();
    assert_eq!(rounds.len(), 5, "one calibration a round: {v}");
    assert!(configs[1..].iter().all(|c| c["predicted_ns"].as_f64().is_some_and(|p| p > 0.0)), "{v}");
    let built = arcgen::robots::by_name("planar2").unwrap();
    for c in configs[1..].iter().filter(|c| c["workers"] == 1 && c["kind"] == "executor") {
        let preset = c["preset"].as_str().unwrap();
        let (mut cycles, io): (Vec<f64>, Vec<f64>) = rounds
            .iter()
            .map(|r| {
                let p = r["presets"].as_array().unwrap().iter().find(|p| p["preset"] == preset).unwrap();
                (p["serial_cycle_ns"].as_f64().unwrap(), p["io_ns"].as_f64().unwrap())
            })
            .unzip();
        // A round whose scatter and gather alone measured at least its serial cycle (a slow
        // spell of the VM in between) has no in-context scale: the model then adds up the
        // isolated task times (`PresetTimes::context_factor`), which the JSON does not carry.
        if cycles.iter().zip(&io).any(|(cycle, io)| io >= cycle) {
            continue;
        }
        cycles.sort_by(f64::total_cmp);
        let tasks = built.graph(preset).unwrap().tasks.len() as f64;
        // The predictions stand next to samples, which include the clock reads.
        let predicted = c["predicted_ns"].as_f64().unwrap() - v["executor"]["clock_ns"].as_f64().unwrap();
        assert!(
            (predicted - cycles[2]).abs() <= 1e-3 * tasks + 1e-9 * cycles[2],
            "{predicted} against {cycles:?} (scatter and gather {io:?}): {c}"
        );
    }
}

#[test]
fn bench_profile_accounts_for_each_worker_next_to_the_model() {
    let (stdout, _) =
        arcgen(&["bench", "--robot", "planar2", "--json", "--profile", "--cycles", "1000", "--max-workers", "2"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let configs = v["executor"]["configs"].as_array().unwrap();
    assert!(configs[0]["profile"].is_null(), "the kernel has no profile: {}", configs[0]);
    // Every preset's task count, from its one-worker row.
    let mut tasks = std::collections::HashMap::new();
    for c in &configs[1..] {
        let (m, p) = (&c["profile"]["measured"], &c["profile"]["predicted"]);
        assert_eq!(m["cycles"], 200, "one round's cycles (1000 over 5 rounds): {c}");
        let workers = m["workers"].as_array().unwrap();
        assert_eq!(workers.len() as u64, c["workers"].as_u64().unwrap(), "{c}");
        assert_eq!(p["workers"].as_array().unwrap().len(), workers.len(), "{c}");
        let n: u64 = workers.iter().map(|w| w["tasks"].as_u64().unwrap()).sum();
        assert_eq!(*tasks.entry(c["preset"].to_string()).or_insert(n), n, "every task placed once: {c}");
        let f = |x: &serde_json::Value| x.as_f64().unwrap();
        let caller = f(&m["scatter_ns"])
            + f(&workers[0]["run_ns"])
            + f(&workers[0]["wait_ns"])
            + f(&m["join_ns"])
            + f(&m["gather_ns"]);
        assert!(caller <= f(&m["cycle_ns"]) * (1.0 + 1e-9), "the caller's parts fit in its cycle: {c}");
        assert!(f(&workers[0]["run_ns"]) > 0.0 && f(&p["workers"][0]["run_ns"]) > 0.0, "{c}");
    }
    let (stdout, _) = arcgen(&["bench", "--robot", "planar2", "--profile", "--cycles", "500", "--max-workers", "2"]);
    assert!(stdout.contains("where each cycle goes") && stdout.contains("M=2 links 1-1 | 2-2"), "{stdout}");
}

#[test]
fn bench_keeps_the_whole_link_split_it_measures_fastest() {
    let (stdout, _) = arcgen(&["bench", "--robot", "puma560", "--json", "--cycles", "1000", "--max-workers", "2"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let sweeps = v["executor"]["split_sweeps"].as_array().unwrap();
    let groups: Vec<_> = sweeps.iter().map(|s| (s["preset"].as_str().unwrap(), s["group"].as_str().unwrap())).collect();
    assert_eq!(groups, [("links", "split"), ("links", "resident split")], "{v}");
    let names: Vec<&str> =
        v["executor"]["configs"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    for s in sweeps {
        let c = s["candidates"].as_array().unwrap();
        // The PUMA 560's chain splits after each of its first five links.
        assert_eq!(c.len(), 5, "{s}");
        assert_eq!(s["cycles"], 5 * (1000 / 5 / 4), "{s}");
        let lowest = |key: &str| {
            let best = c.iter().map(|x| x[key].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
            c.iter().find(|x| x[key].as_f64().unwrap() == best).unwrap()["name"].clone()
        };
        assert_eq!(s["chosen"], lowest("best_round_ns"), "{s}");
        assert_eq!(s["model"], lowest("predicted_ns"), "{s}");
        // Only the kept split is timed in the rounds.
        for x in c {
            let rows = names.iter().filter(|n| **n == x["name"].as_str().unwrap()).count();
            assert_eq!(rows, usize::from(x["name"] == s["chosen"]), "{x} in {names:?}");
        }
    }
}

#[test]
fn bench_text_names_the_wait_policy_in_words() {
    let (stdout, _) = arcgen(&["bench", "--robot", "planar2", "--cycles", "500", "--max-workers", "2"]);
    assert!(stdout.contains("workers wait: spin 4096 then yield"), "{stdout}");
    assert!(!stdout.contains("SpinThen"), "Rust names in the text: {stdout}");
    let (stdout, _) = arcgen(&[
        "bench",
        "--robot",
        "planar2",
        "--cycles",
        "300",
        "--max-workers",
        "2",
        "--wait",
        "park",
        "--spins",
        "8",
    ]);
    assert!(stdout.contains("workers wait: spin 8 then park"), "{stdout}");
}

#[test]
fn bench_verify_runs_every_configuration_bit_for_bit() {
    let (stdout, _) = arcgen(&["bench", "--robot", "planar2", "--verify", "--cycles", "400", "--max-workers", "2"]);
    // Three presets: M = 1 once each; M = 2 oblivious and aware under three wait policies each,
    // and the whole-link split (planar2 has one) under each policy; the whole-link cut with
    // resident estimates on one worker, and split, under each policy.
    assert!(stdout.contains("all 28 configurations are bit for bit the fused kernel (with resident estimates: the serial controller's cycle): 11200 cycles checked"), "{stdout}");
    assert!(stdout.contains("M=1 links resident") && stdout.contains("M=2 links resident 1-1 | 2-2"), "{stdout}");
    for wait in ["spin ", "spin 4096 then yield", "spin 4096 then park"] {
        assert!(stdout.contains(wait), "{wait} missing: {stdout}");
    }
    let (stdout, _) =
        arcgen(&["bench", "--robot", "planar2", "--verify", "--cycles", "120", "--max-workers", "3", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // Three presets at M = 1; at M = 2 and 3, two comm models, three presets, three waits; the
    // whole-link split at M = 2 under three waits; resident, at M = 1, and split under three.
    assert_eq!(v["configurations"], 3 + 2 * 2 * 3 * 3 + 3 + 1 + 3, "{v}");
    assert_eq!(v["mismatches"], 0, "{v}");
    for c in v["configs"].as_array().unwrap() {
        assert!(c["cycles"] == 120 && c["mismatches"] == 0 && c["first_mismatch"].is_null(), "{c}");
    }
}
