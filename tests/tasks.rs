//! Generated task graphs: running the tasks in any topological order gives exactly the fused
//! kernel's output, bit for bit, for every preset and robot.

use arcgen::robots::BUILT;
use arcgen_controller::law::LawOutput;
use arcgen_controller::sample::{law_input, rng};
use arcgen_controller::taskgraph::TaskArena;
use rand::RngExt;

/// A random topological order of the task table (Kahn's algorithm with random choices).
fn random_order(preds: &[Vec<usize>], r: &mut arcgen_controller::sample::Rng) -> Vec<usize> {
    let n = preds.len();
    let mut missing: Vec<usize> = preds.iter().map(Vec::len).collect();
    let mut ready: Vec<usize> = (0..n).filter(|&t| missing[t] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while !ready.is_empty() {
        let t = ready.swap_remove(r.random_range(0..ready.len()));
        order.push(t);
        for s in 0..n {
            if preds[s].contains(&t) {
                missing[s] -= 1;
                if missing[s] == 0 {
                    ready.push(s);
                }
            }
        }
    }
    assert_eq!(order.len(), n, "task graph has a cycle");
    order
}

#[test]
fn tasks_in_any_topological_order_equal_the_fused_kernel_bit_for_bit() {
    for built in BUILT {
        let robot = built.robot().unwrap();
        assert_eq!(built.graphs.len(), 3, "{}: coarse, fine and links presets", built.name);
        for graph in built.graphs {
            let preds: Vec<Vec<usize>> =
                graph.tasks.iter().map(|t| t.preds.iter().map(|&(p, _)| p as usize).collect()).collect();
            for (t, p) in preds.iter().enumerate() {
                assert!(p.iter().all(|&q| q < t), "{} {}: table is not topological", built.name, graph.preset);
            }
            let mut arena = graph.new_arena();
            let mut r = rng(5);
            let (mut fused, mut tasked) = (LawOutput::zeros(robot.dof()), LawOutput::zeros(robot.dof()));
            for case in 0..200 {
                let input = law_input(&mut r, &robot);
                built.step(&input, &mut fused).unwrap();
                let order = if case == 0 { (0..preds.len()).collect() } else { random_order(&preds, &mut r) };
                graph.scatter(&input, TaskArena::exclusive(&mut arena));
                for &t in &order {
                    graph.tasks[t].call(&mut arena);
                }
                graph.gather(TaskArena::exclusive(&mut arena), &mut tasked);
                let same = fused.as_slice().iter().zip(tasked.as_slice()).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{} {} case {case}: tasks differ from the fused kernel", built.name, graph.preset);
            }
        }
    }
}

#[test]
fn presets_have_the_original_task_counts_for_every_robot() {
    // Ziauddin & Zalzal cut the PUMA 560's law into 38 coarse and 65 fine tasks.
    for built in BUILT {
        let (coarse, fine) = (built.graph("coarse").unwrap(), built.graph("fine").unwrap());
        assert_eq!((coarse.tasks.len(), coarse.grain_tasks), (38, 38), "{} coarse", built.name);
        assert_eq!((fine.tasks.len(), fine.grain_tasks), (65, 65), "{} fine", built.name);
        assert_eq!(coarse.total_cost(), fine.total_cost(), "{}: both presets cut the same work", built.name);
        assert!(coarse.op_critical_path > 0 && coarse.op_critical_path == fine.op_critical_path, "{}", built.name);
    }
    // The original's parallelism (total / critical path) at those counts: 2.65 and 4.34.
    let puma = arcgen::robots::by_name("puma560").unwrap();
    for (preset, original) in [("coarse", 2.65), ("fine", 4.34)] {
        let g = puma.graph(preset).unwrap();
        let cp = arcgen_controller::schedule::critical_path(&g.task_graph());
        let parallelism = g.total_cost() as f64 / cp as f64;
        assert!(parallelism >= original, "{preset}: parallelism {parallelism:.2} below the original's {original}");
    }
}

#[test]
fn every_arena_slot_has_at_most_one_writer() {
    // A slot written by two tasks would race in the executor; the generator gives each
    // handed-over value its own slot. Check by running each task alone on a poisoned arena.
    for built in BUILT {
        for graph in built.graphs {
            let n_in = graph.layout().input_len();
            let inputs: Vec<usize> = graph.io_slots(0..n_in).collect();
            let mut writer: Vec<Option<usize>> = vec![None; graph.arena_len];
            for (t, task) in graph.tasks.iter().enumerate() {
                let mut arena = graph.new_arena();
                let poison = f64::from_bits(0x7ff8_dead_beef_0001);
                for slot in arena.iter() {
                    arcgen_controller::taskgraph::store(slot, poison);
                }
                for &s in &inputs {
                    arcgen_controller::taskgraph::store(&arena[s], 0.5);
                }
                task.call(&mut arena);
                for (i, slot) in arena.iter().enumerate() {
                    if arcgen_controller::taskgraph::load(slot).to_bits() != poison.to_bits() && !inputs.contains(&i) {
                        assert!(
                            writer[i].is_none(),
                            "{} {}: slot {i} written by tasks {:?} and {t}",
                            built.name,
                            graph.preset,
                            writer[i]
                        );
                        writer[i] = Some(t);
                    }
                }
            }
        }
    }
}

#[test]
fn generated_io_code_moves_exactly_the_entries_the_io_map_places() {
    // The `IoCode` copies are straight-line copies of `io` runs; a slot off by one would hand a
    // task another joint's value. Every entry gets its own bits and every other slot keeps a
    // poison, so a wrong, missing or extra store shows; each load must fill exactly its block.
    use arcgen_controller::taskgraph::{load, store};
    let poison = f64::from_bits(0x7ff8_dead_beef_0002);
    for built in BUILT {
        for graph in built.graphs {
            let code = graph.io_code.expect("generated graphs carry their I/O code");
            let layout = graph.layout();
            let (gains, nin, n, nout) = (layout.gains(), layout.input_len(), layout.n, layout.output_len());
            let input: Vec<f64> = (0..nin).map(|i| 1.0 + i as f64).collect();
            let scatters = [
                ("scatter_state", code.scatter_state, 0..gains.start),
                ("scatter_estimates", code.scatter_estimates, gains.end..nin),
            ];
            for (name, copy, law) in scatters {
                let mut arena = graph.new_arena();
                arena.iter().for_each(|s| store(s, poison));
                copy(&input, TaskArena::exclusive(&mut arena));
                let placed: Vec<usize> = graph.io_slots(law.clone()).collect();
                assert_eq!(placed.len(), law.len());
                for (i, slot) in arena.iter().enumerate() {
                    let want = placed.iter().position(|&s| s == i).map_or(poison, |j| input[law.start + j]);
                    assert_eq!(
                        load(slot).to_bits(),
                        want.to_bits(),
                        "{} {} {name}: slot {i}",
                        built.name,
                        graph.preset
                    );
                }
            }
            let gathers = [("gather_tau", code.gather_tau, 0..n), ("gather_a_dot", code.gather_a_dot, n..nout)];
            for (name, copy, law) in gathers {
                let mut arena = graph.new_arena();
                for (j, s) in graph.io_slots(nin..nin + nout).enumerate() {
                    store(&arena[s], -1.0 - j as f64);
                }
                let mut out = vec![poison; nout];
                copy(TaskArena::exclusive(&mut arena), &mut out);
                for (j, v) in out.iter().enumerate() {
                    let want = if law.contains(&j) { -1.0 - j as f64 } else { poison };
                    assert_eq!(v.to_bits(), want.to_bits(), "{} {} {name}: output {j}", built.name, graph.preset);
                }
            }
        }
    }
}
