//! Where the emitted code loads and stores: every value read from the inputs (or, in a task,
//! from the arena) is loaded right before the first statement that reads it, and every output
//! (or handed-over value) is stored right after the statement that completes it. LLVM keeps
//! that order, and the values would otherwise be spilled across the body.

use std::collections::HashSet;

use arcgen_codegen::emit::kernel_file;
use arcgen_codegen::emit_tasks::tasks_file;
use arcgen_codegen::kernel::SymbolicLaw;
use arcgen_codegen::partition::{PRESETS, Partition};
use arcgen_controller::model::Robot;

const ROBOTS: [&str; 3] = ["puma560", "stanford", "planar2"];

fn law(name: &str) -> SymbolicLaw {
    let robot = Robot::from_file(format!("{}/../robots/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    SymbolicLaw::trace(&robot)
}

/// A tasks file's map of the law's entries to slots, its `IoRun::new(law, slot, len)` runs.
fn io_map(text: &str) -> Vec<[usize; 3]> {
    text.split("IoRun::new(")
        .skip(1)
        .map(|r| {
            let mut nums = r[..r.find(')').unwrap()].split(',').map(|f| f.trim().parse().unwrap());
            std::array::from_fn(|_| nums.next().unwrap())
        })
        .collect()
}

/// The slot of the law's entry `law` (inputs ‖ outputs) in `io_map`'s runs.
fn slot_of(io: &[[usize; 3]], law: usize) -> Option<usize> {
    io.iter().find(|r| (r[0]..r[0] + r[2]).contains(&law)).map(|r| r[1] + law - r[0])
}

/// The statements of the function body that starts at `signature` (up to its closing brace),
/// each flattened onto one line, comments dropped.
fn statements(text: &str, signature: &str) -> Vec<String> {
    let start = text.find(signature).unwrap_or_else(|| panic!("no `{signature}`"));
    let body = &text[start..];
    let body = &body[body.find('{').expect("a body") + 1..body.find("\n}\n").expect("the body's end")];
    let code: Vec<&str> = body.lines().filter(|l| !l.trim_start().starts_with("//")).collect();
    // A block's closing brace ends a statement too (a host task's `if let Some(u) = update { .. }`).
    code.join("\n")
        .replace("}\n", "};\n")
        .split(";\n")
        .map(|s| s.split_whitespace().collect::<Vec<_>>().join(" "))
        .filter(|s| !s.is_empty() && s != "}")
        .collect()
}

/// The identifiers in `text`.
fn identifiers(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .filter(|w| w.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_'))
        .map(str::to_string)
        .collect()
}

/// The identifiers a statement reads (its right-hand side, after the first ` = `).
fn reads(statement: &str) -> Vec<String> {
    identifiers(statement.split_once(" = ").map_or(statement, |(_, r)| r))
}

/// The names a `let` binds (one, or several for `let [a, b] = …`).
fn bound(statement: &str) -> Vec<String> {
    statement
        .strip_prefix("let ")
        .and_then(|s| s.split_once(" = "))
        .map_or_else(Vec::new, |(names, _)| identifiers(names))
}

/// Checks one body. `load` tells the statements that load a value; `store` gives, for a
/// statement that stores, the expression it stores. Every load must be read by the first
/// statement after its group of loads, and each value loaded once. Every store of a computed
/// value must come right after the statement that computes the last of what it stores (other
/// stores and loads in between aside).
fn check_order(what: &str, body: &[String], load: impl Fn(&str) -> bool, store: impl Fn(&str) -> Option<String>) {
    let defined: HashSet<String> = body.iter().flat_map(|s| bound(s)).collect();
    let mut loaded = HashSet::new();
    let (mut loads, mut stores) = (0, 0);
    for (i, statement) in body.iter().enumerate() {
        if load(statement) {
            let name = bound(statement).pop().expect("a load binds a name");
            assert!(loaded.insert(name.clone()), "{what}: `{name}` loaded twice");
            let user = body[i..].iter().find(|s| !load(s)).unwrap_or_else(|| panic!("{what}: loads at the end"));
            assert!(reads(user).contains(&name), "{what}: `{statement}` is not read by the next statement `{user}`");
            loads += 1;
        } else if let Some(value) = store(statement) {
            let computed: Vec<String> =
                identifiers(&value).into_iter().filter(|n| defined.contains(n) && !loaded.contains(n)).collect();
            if computed.is_empty() {
                continue;
            }
            let previous = body[..i].iter().rev().find(|s| !load(s) && store(s).is_none()).expect("a computation");
            assert!(
                bound(previous).iter().any(|n| computed.contains(n)),
                "{what}: `{statement}` is not right after what it stores is computed (`{previous}`)"
            );
            stores += 1;
        }
    }
    assert!(loads > 0 && stores > 0, "{what}: nothing checked ({loads} loads, {stores} stores)");
}

#[test]
fn the_kernel_loads_each_input_just_before_its_first_use_and_stores_each_output_when_known() {
    for name in ROBOTS {
        let law = law(name);
        let text = kernel_file(&law, "robots/test.toml");
        let body = statements(&text, "fn law<");
        check_order(
            name,
            &body,
            |s| s.contains("= L::load(cpu, input["),
            |s| s.starts_with("out[").then(|| s.split_once(" = ").map_or("", |(_, v)| v).to_string()),
        );
    }
}

#[test]
fn tasks_load_each_value_just_before_its_first_use_and_store_it_when_known() {
    for name in ROBOTS {
        let law = law(name);
        for grain in PRESETS {
            let part = Partition::new(&law, grain);
            let text = tasks_file(&law, &part, "robots/test.toml");
            for t in 0..part.tasks.len() {
                let body = statements(&text, &format!("fn task_{t}_body<"));
                check_order(
                    &format!("{name} {} task {t}", grain.name),
                    &body,
                    |s| s.contains("= L::load(cpu, a.read("),
                    |s| s.strip_prefix("a.write(").map(|rest| rest.split_once(", ").map_or("", |(_, v)| v).to_string()),
                );
            }
        }
    }
}

#[test]
fn the_kernel_puts_a_scheduling_boundary_at_the_start_of_every_section() {
    for name in ROBOTS {
        let law = law(name);
        let text = kernel_file(&law, "robots/test.toml");
        let lines: Vec<&str> = text.lines().map(str::trim).collect();
        let sections: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].starts_with("// link ")).collect();
        assert!(sections.len() >= 2 * law.robot.dof(), "{name}: {} link sections", sections.len());
        for i in sections {
            assert_eq!(
                lines[i + 1],
                "arcgen_controller::lane::section_boundary();",
                "{name}: section `{}` starts without a boundary",
                lines[i]
            );
        }
    }
}

#[test]
fn the_batched_kernel_alone_runs_in_a_32_byte_aligned_frame() {
    for name in ROBOTS {
        let text = kernel_file(&law(name), "robots/test.toml");
        let first = |f: &str| statements(&text, &format!("fn {f}("))[0].clone();
        assert_eq!(first("step4_fma"), "arcgen_controller::lane::align_frame()", "{name}");
        // The scalar builds spill 8-byte values, which 16-byte frames already align.
        for f in ["step_fma", "step_plain_avx2"] {
            assert!(!first(f).contains("align_frame"), "{name}: {f}");
        }
    }
}

#[test]
fn a_host_task_updates_its_links_between_storing_their_rates_and_loading_their_estimates() {
    // arm12's segments are two links long: each `cols` task hosts two links.
    for name in ROBOTS.into_iter().chain(["arm12"]) {
        let law = law(name);
        let (n, nin) = (law.robot.dof(), law.layout().input_len());
        for grain in PRESETS {
            let part = Partition::new(&law, grain);
            let text = tasks_file(&law, &part, "robots/test.toml");
            let io = io_map(&text);
            assert_eq!(io.iter().map(|r| r[2]).sum::<usize>(), nin + 11 * n, "{name}: the map covers the law");
            let slot_of = |law: usize| slot_of(&io, law);
            let ten = |law: usize| slot_of(law).unwrap()..slot_of(law).unwrap() + 10;
            let mut hosted = Vec::new();
            for t in 0..part.tasks.len() {
                // (prettyplease breaks a long call over lines, with trailing commas.)
                let tidy = |s: String| {
                    s.replace("( ", "(").replace("[ ", "[").replace(", ]", "]").replace(", )", ")").replace(" ]", "]")
                };
                let body: Vec<String> =
                    statements(&text, &format!("fn task_{t}_body<")).into_iter().map(tidy).collect();
                // The hook: `if let Some(u) = update { u.update(a, â_k's slot, k, [ȧ_k]); .. }`, its
                // calls in consecutive statements. (A host may read no estimate itself: then its
                // descendants do.)
                let hook: Vec<usize> = (0..body.len()).filter(|&i| body[i].contains("u.update(a,")).collect();
                let (Some(&at), Some(&end)) = (hook.first(), hook.last()) else { continue };
                assert_eq!(hook.len(), end - at + 1, "{name} task {t}: the updates are not one block");
                assert!(body[at].starts_with("if let Some(u) = update {"), "{name} task {t}: {}", body[at]);
                let prefix = "u.update(a, ";
                // (link, the ten `ȧ` arguments)
                let calls: Vec<(usize, Vec<String>)> = body[at..=end]
                    .iter()
                    .map(|s| {
                        let call =
                            &s[s.find(prefix).unwrap_or_else(|| panic!("{name} task {t}: {s}")) + prefix.len()..];
                        let args = &call[call.find('[').unwrap() + 1..call.find(']').unwrap()];
                        let args = args.split(',').map(|a| a.trim().to_string()).filter(|a| !a.is_empty()).collect();
                        let head: Vec<usize> =
                            call[..call.find('[').unwrap()].split(',').filter_map(|w| w.trim().parse().ok()).collect();
                        let [estimates, k] = head[..] else { panic!("{name} task {t}: {s}") };
                        assert_eq!(Some(estimates), slot_of(17 * n + 10 * k), "{name} task {t}: link {k}'s â slot");
                        (k, args)
                    })
                    .collect();
                let links: Vec<usize> = calls.iter().map(|c| c.0).collect();
                assert!(links.windows(2).all(|w| w[0] < w[1]), "{name} task {t}: links {links:?}");
                let slot = |s: &str, call: &str| -> Option<usize> {
                    let rest = &s[s.find(call)? + call.len()..];
                    rest[..rest.find([',', ')'])?].parse().ok()
                };
                // The update gets each `ȧ_k^i` as the task stored it (a constant as a literal).
                for (k, args) in &calls {
                    assert_eq!(args.len(), 10, "{name} task {t}: link {k}'s rates {args:?}");
                    for (i, arg) in args.iter().enumerate() {
                        let stored = format!("a.write({}, ", slot_of(nin + n + 10 * k + i).unwrap());
                        match body.iter().find(|s| s.starts_with(&stored)) {
                            Some(s) => assert_eq!(format!("{stored}{arg})"), *s, "{name} task {t}: ȧ argument {i}"),
                            None => assert!(arg.parse::<f64>().is_ok(), "{name} task {t}: `{arg}` is stored nowhere"),
                        }
                    }
                }
                for &k in &links {
                    let (rates, estimates) = (ten(nin + n + 10 * k), ten(17 * n + 10 * k));
                    for (i, s) in body.iter().enumerate() {
                        if slot(s, "a.write(").is_some_and(|x| rates.contains(&x)) {
                            assert!(i < at, "{name} {} task {t}: `{s}` after the update", grain.name);
                        }
                        if slot(s, "a.read(").is_some_and(|x| estimates.contains(&x)) {
                            assert!(i > end, "{name} {} task {t}: `{s}` before the update", grain.name);
                        }
                    }
                }
                hosted.extend(links);
            }
            if grain.name == "links" {
                hosted.sort_unstable();
                assert_eq!(hosted, (0..n).collect::<Vec<_>>(), "{name}: every link's columns host its update");
            }
        }
    }
}

/// Every output slot of the tasks holds its value after a cycle: each output that is not a
/// constant is stored by exactly one task, also when two outputs are one node of the DAG (a
/// node's every slot is stored, not one of them).
#[test]
fn every_output_that_is_not_a_constant_is_stored_by_one_task() {
    for name in ROBOTS.into_iter().chain(["arm12", "ur5"]) {
        let law = law(name);
        let (n, nin) = (law.robot.dof(), law.layout().input_len());
        for grain in PRESETS {
            let part = Partition::new(&law, grain);
            let text = tasks_file(&law, &part, "robots/test.toml");
            let io = io_map(&text);
            for (i, &o) in law.outputs.iter().enumerate() {
                let stores = text.matches(&format!("a.write({}, ", slot_of(&io, nin + i).unwrap())).count();
                let constant = law.graph.constant_value(o).is_some();
                assert_eq!(
                    stores,
                    usize::from(!constant),
                    "{name} {}: output {i} of {} (constant: {constant})",
                    grain.name,
                    11 * n
                );
            }
        }
    }
}
