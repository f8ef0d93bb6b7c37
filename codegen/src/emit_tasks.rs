//! Emission of a [`Partition`]: one Rust function per task over a shared slot arena, the
//! static task graph, and the same graph as JSON and Graphviz.
//!
//! Arena layout, in blocks that each start on 128 bytes ([`ARENA_ALIGN_SLOTS`]) so that no
//! two threads write into one pair of cache lines:
//!
//! - the law's inputs and outputs, by who writes them and how often, then by segment of the
//!   chain (see [`links::segments`]): the state and desired motion (the caller, every cycle),
//!   the gains `Λ`, `K_d`, `P` (the caller, when they change), the estimates `â` (the caller,
//!   or their owner when resident), the outputs `τ`, `ȧ` (the tasks). A whole-link split falls
//!   between segments, so each worker's inputs and outputs fill blocks of their own. The map
//!   is the graph's `io`.
//! - then the values a task hands to another, grouped by the task that writes them.
//!
//! What the caller moves every cycle (the state, `τ`, and `â` and `ȧ` unless the estimates are
//! resident), it moves with generated straight-line copies of those runs (the graph's `IoCode`).
//!
//! A task loads what it reads from other tasks, computes its nodes exactly as the fused kernel
//! does (same DAG, same evaluation order, the same multiply-adds over the same lane type, so
//! the same bits as `step`), and stores what others read. Every slot has exactly one writer.
//! A task reads and writes its slots as plain memory, through a `TaskSlots` view of the arena
//! (see `arcgen_controller::taskgraph::TaskArena`): straight-line code with no access that
//! depends on a value, which the graph promises (`StraightLine`) so that the executor's proof
//! of the accesses covers them all.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::fmt::Write as _;

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use arcgen_controller::inertia::PARAMS_PER_LINK;
use arcgen_controller::law::{InputBlock, Layout};
use arcgen_controller::taskgraph::{ARENA_ALIGN_SLOTS, IoRun};

use crate::emit::{RustExpr, float, format_file, header, ident};
use crate::expr::{Node, NodeId};
use crate::kernel::SymbolicLaw;
use crate::partition::{Partition, law_dag, links};

/// Where every value lives in the arena.
struct Slots {
    of: HashMap<NodeId, usize>,
    /// The law's entries (inputs ‖ outputs) in runs, ascending by entry.
    io: Vec<IoRun>,
    len: usize,
}

impl Slots {
    /// The slot of the law's entry `law` (inputs ‖ outputs).
    fn io(&self, law: usize) -> usize {
        IoRun::slot_of(&self.io, law).expect("the runs cover the law")
    }
}

/// The law's inputs and outputs in blocks (see the module documentation): the runs, ascending
/// by entry, and the slots they take with padding.
fn io_runs(layout: Layout) -> (Vec<IoRun>, usize) {
    let (n, nin, gains) = (layout.n, layout.input_len(), layout.gains());
    // Each group: (first entry, entries per link) of its blocks.
    let mut groups: [Vec<(usize, usize)>; 4] = Default::default();
    for b in InputBlock::ALL {
        let start = layout.block(b).start;
        let group = if start < gains.start {
            0
        } else if start < gains.end {
            1
        } else {
            2
        };
        groups[group].push((start, if b.per_param() { PARAMS_PER_LINK } else { 1 }));
    }
    groups[3] = vec![(nin, 1), (nin + n, PARAMS_PER_LINK)];
    let mut runs = Vec::new();
    let mut slot = 0;
    for group in &groups {
        for (a, b) in links::segments(n) {
            for &(start, per_link) in group {
                let law = start + per_link * a;
                let len = per_link * (b - a);
                runs.push(IoRun { law: law as u32, slot: slot as u32, len: len as u32 });
                slot += len;
            }
            slot = slot.next_multiple_of(ARENA_ALIGN_SLOTS);
        }
    }
    runs.sort_unstable_by_key(|r| r.law);
    (runs, slot)
}

fn slots(law: &SymbolicLaw, part: &Partition) -> Slots {
    let (io, io_len) = io_runs(law.layout());
    let mut slots = Slots { of: HashMap::new(), io, len: io_len };
    for id in 0..law.graph.len() as NodeId {
        if let Node::Input(i) = law.graph.node(id) {
            slots.of.insert(id, slots.io(i as usize));
        }
    }
    // Handed-over values grouped by the task that writes them, each group starting on a
    // 128-byte boundary (the executor aligns the arena so): a worker's stores then never share
    // a cache line with another worker's, so no line bounces between cores but the ones the
    // consumer has to pull anyway.
    let mut by_writer: BTreeMap<usize, Vec<NodeId>> = BTreeMap::new();
    for id in part.shared_nodes(law) {
        if let (false, Some(t)) = (matches!(law.graph.node(id), Node::Input(_)), part.owner[id as usize]) {
            by_writer.entry(t).or_default().push(id);
        }
    }
    for ids in by_writer.values() {
        for (j, &id) in ids.iter().enumerate() {
            slots.of.insert(id, slots.len + j);
        }
        slots.len = (slots.len + ids.len()).next_multiple_of(ARENA_ALIGN_SLOTS);
    }
    slots
}

/// For every task, the links whose estimate updates it hosts (see `TaskSpec::updates`),
/// ascending: a link's host is the one task that computes every `ȧ_k` that is not a
/// constant, when every task that loads `â_k` is that task or one of its descendants (they
/// then see the update). Also, per node, whether it depends on any estimate `â`.
fn update_hosts(law: &SymbolicLaw, part: &Partition) -> (Vec<Vec<usize>>, Vec<bool>) {
    let layout = law.layout();
    let n = layout.n;
    let estimate_of = |id: NodeId| match law.graph.node(id) {
        Node::Input(i) => layout.estimate_link(i as usize),
        _ => None,
    };
    let mut reads_estimate = vec![false; law.graph.len()];
    for id in 0..law.graph.len() as NodeId {
        reads_estimate[id as usize] =
            estimate_of(id).is_some() || law.graph.children(id).iter().any(|&c| reads_estimate[c as usize]);
    }
    // Per task, the links whose estimates it loads, and `{t} ∪ ancestors(t)` (tasks are in a
    // topological order).
    let loads: Vec<BTreeSet<usize>> = part
        .tasks
        .iter()
        .map(|task| task.nodes.iter().flat_map(|&id| law.graph.children(id)).filter_map(estimate_of).collect())
        .collect();
    let mut ancestry: Vec<BTreeSet<usize>> = Vec::with_capacity(part.tasks.len());
    for (t, task) in part.tasks.iter().enumerate() {
        let mut set: BTreeSet<usize> = task.preds.iter().flat_map(|&(p, _)| ancestry[p].iter().copied()).collect();
        set.insert(t);
        ancestry.push(set);
    }
    let mut hosts = vec![Vec::new(); part.tasks.len()];
    for k in 0..n {
        let rates = &law.outputs[layout.link_a_dot(k)];
        let owners: BTreeSet<usize> = rates
            .iter()
            .filter(|&&o| law.graph.constant_value(o).is_none())
            .filter_map(|o| part.owner[*o as usize])
            .collect();
        let [t] = owners.into_iter().collect::<Vec<_>>()[..] else { continue };
        let readers_follow = (0..part.tasks.len()).filter(|&r| loads[r].contains(&k)).all(|r| ancestry[r].contains(&t));
        if readers_follow {
            hosts[t].push(k);
        }
    }
    (hosts, reads_estimate)
}

/// The `tasks_<preset>.rs` file of a robot.
pub fn tasks_file(law: &SymbolicLaw, part: &Partition, source: &str) -> String {
    let layout = law.layout();
    let nin = layout.input_len();
    let slots = slots(law, part);
    let shared: BTreeSet<NodeId> = part.shared_nodes(law).into_iter().collect();
    // Task-local names: the law's names, plus `n<id>` for handed-over values without one.
    let mut names = law.names.clone();
    for &id in &shared {
        names.entry(id).or_insert_with(|| format!("n{id}"));
    }
    for &o in &law.outputs {
        if law.graph.constant_value(o).is_none() {
            names.entry(o).or_insert_with(|| format!("n{o}"));
        }
        assert!(!matches!(law.graph.node(o), Node::Input(_)), "an output equal to an input is not supported");
    }
    let printer = RustExpr { graph: &law.graph, names: &names, lanes: true };
    let (hosts, reads_estimate) = update_hosts(law, part);
    let mut functions = TokenStream::new();
    let mut specs = TokenStream::new();
    for (t, task) in part.tasks.iter().enumerate() {
        let own: BTreeSet<NodeId> = task.nodes.iter().copied().collect();
        let mut reads = BTreeSet::new();
        for &id in &task.nodes {
            for c in law.graph.children(id) {
                if !own.contains(&c) && slots.of.contains_key(&c) {
                    reads.insert(c);
                }
            }
        }
        // As in the fused kernel: each value read from the arena is loaded right before its
        // first use, and each value handed over or output is stored as soon as it is computed,
        // so that neither stays live (spilled) across the task.
        // (Every output slot a node fills: two outputs may be one node of the DAG.)
        let mut output_slots: HashMap<NodeId, Vec<usize>> = HashMap::new();
        for (i, &o) in law.outputs.iter().enumerate().filter(|(_, o)| own.contains(o)) {
            output_slots.entry(o).or_default().push(slots.io(nin + i));
        }
        let mut body = TokenStream::new();
        let mut loaded = HashSet::new();
        let mut paired = HashSet::new();
        // A host computes everything that does not read an estimate first (its `ȧ_k` among
        // it: `ȧ` does not depend on `â`), then runs the update, then the rest: still a
        // topological order, since nothing that reads no estimate depends on one that does.
        let host = &hosts[t];
        let (before, after): (Vec<NodeId>, Vec<NodeId>) = match host.is_empty() {
            false => task.nodes.iter().partition(|&&id| !reads_estimate[id as usize]),
            true => (task.nodes.clone(), Vec::new()),
        };
        // Each hosted link's `ȧ_k` goes to the update as computed (constants as literals),
        // not back through the arena.
        let hook = (!host.is_empty()).then(|| {
            let calls = host.iter().map(|&k| {
                let rates = law.outputs[layout.link_a_dot(k)].iter().map(|&o| match law.graph.constant_value(o) {
                    Some(c) => float(c),
                    None => {
                        let v = ident(&names[&o]);
                        quote!(#v.store())
                    }
                });
                let first = Literal::usize_unsuffixed(slots.io(layout.link_estimates(k).start));
                let k = Literal::usize_unsuffixed(k);
                quote!(u.update(a, #first, #k, [#(#rates),*]);)
            });
            quote!(if let Some(u) = update { #(#calls)* })
        });
        for (i, &id) in before.iter().chain(&after).enumerate() {
            if i == before.len() {
                body.extend(hook.clone());
            }
            let Some(name) = names.get(&id) else { continue };
            for r in printer.definition_operands(id) {
                if reads.contains(&r) && loaded.insert(r) {
                    let (n, s) = (ident(&names[&r]), Literal::usize_unsuffixed(slots.of[&r]));
                    body.extend(quote!(let #n = L::load(cpu, a.read(#s));));
                }
            }
            body.extend(printer.prelude(id, &mut paired));
            let (n, v) = (ident(name), printer.definition(id));
            body.extend(quote!(let #n = #v;));
            for s in shared
                .contains(&id)
                .then(|| slots.of[&id])
                .into_iter()
                .chain(output_slots.get(&id).into_iter().flatten().copied())
            {
                let s = Literal::usize_unsuffixed(s);
                body.extend(quote!(a.write(#s, #n.store());));
            }
        }
        if after.is_empty() {
            // A host that reads no estimate itself: its descendants do.
            body.extend(hook);
        }
        let f = ident(&format!("task_{t}"));
        let (fma, generic) = (ident(&format!("task_{t}_fma")), ident(&format!("task_{t}_body")));
        let doc = format!(
            " Task {t} `{}`: {} operations (estimate). Fused multiply-adds where the CPU has AVX2 \
             and FMA, plain arithmetic elsewhere: the same choice, and so the same bits, as the \
             kernel's `step`.",
            task.name, task.cost
        );
        // Only a host takes the hook.
        let (param, arg) = match host.is_empty() {
            false => (quote!(, update: Update<'_, '_>), quote!(, update)),
            true => (TokenStream::new(), TokenStream::new()),
        };
        let doc = match host[..] {
            [] => doc,
            [k] => format!("{doc} Hosts link {}'s estimate update: runs `update` once its `ȧ` is stored.", k + 1),
            [first, .., last] => format!(
                "{doc} Hosts the estimate updates of links {} to {}: runs `update` once their `ȧ` are stored.",
                first + 1,
                last + 1
            ),
        };
        functions.extend(quote! {
            #[doc = #doc]
            pub fn #f(a: TaskSlots<'_, ARENA_LEN> #param) {
                #[cfg(target_arch = "x86_64")]
                if arcgen_controller::lane::has_fma() {
                    return unsafe { #fma(a #arg) };
                }
                #generic::<f64>((), a #arg)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            fn #fma(a: TaskSlots<'_, ARENA_LEN> #param) {
                #generic::<arcgen_controller::lane::Fused>((), a #arg)
            }
            #[inline(always)]
            fn #generic<L: Lane<Elem = f64, Cpu = ()>>(cpu: (), a: TaskSlots<'_, ARENA_LEN> #param) {
                #body
            }
        });
        let (name, cost) = (&task.name, Literal::u64_unsuffixed(task.cost));
        let update_param = if host.is_empty() { quote!(_) } else { quote!(update) };
        let updates = host.iter().map(|&k| Literal::u32_unsuffixed(k as u32));
        let preds = task.preds.iter().map(|&(p, v)| {
            let p = Literal::u32_unsuffixed(p as u32);
            let v = Literal::u32_unsuffixed(v);
            quote!((#p, #v))
        });
        specs.extend(quote! {
            TaskSpec {
                name: #name,
                cost: #cost,
                preds: &[#(#preds),*],
                run: |a, #update_param| #f(a.sized().expect("arena sized by GRAPH") #arg),
                updates: &[#(#updates),*],
            },
        });
    }
    let constants = law.outputs.iter().enumerate().filter_map(|(i, &o)| {
        law.graph.constant_value(o).map(|c| {
            let (s, c) = (Literal::usize_unsuffixed(slots.io(nin + i)), float(c));
            quote!((#s, #c))
        })
    });
    let (robot, preset, grain) = (&law.robot.name, part.grain.name, Literal::usize_unsuffixed(part.tasks_asked()));
    let op_cp = Literal::u64_unsuffixed(law_dag(law).0.critical_path());
    let (arena_len, dof) = (Literal::usize_unsuffixed(slots.len), Literal::usize_unsuffixed(layout.n));
    let io = slots.io.iter().map(|r| {
        let [law, slot, len] = [r.law, r.slot, r.len].map(Literal::u32_unsuffixed);
        quote!(IoRun::new(#law, #slot, #len))
    });
    let update_import = if hosts.iter().any(|h| !h.is_empty()) { quote!(Update,) } else { TokenStream::new() };
    let io_code = io_code(layout, &slots.io);
    let tokens = quote! {
        use arcgen_controller::lane::Lane;
        use arcgen_controller::taskgraph::{
            GeneratedGraph, IoCode, IoRun, StraightLine, TaskArena, TaskSlots, TaskSpec, #update_import
        };

        /// Slots of the arena: inputs and outputs (in blocks by writer and segment), then values
        /// handed between tasks.
        pub const ARENA_LEN: usize = #arena_len;

        #functions

        #io_code

        /// The task graph: tasks in a topological order with cost estimates and the scalars
        /// each edge carries.
        pub static GRAPH: GeneratedGraph = GeneratedGraph {
            robot: #robot,
            preset: #preset,
            grain_tasks: #grain,
            op_critical_path: #op_cp,
            dof: #dof,
            arena_len: ARENA_LEN,
            io: &[#(#io),*],
            tasks: &[#specs],
            constant_outputs: &[#(#constants),*],
            io_code: Some(IoCode { scatter_state, scatter_estimates, gather_tau, gather_a_dot }),
            // SAFETY: every task above is straight-line code: it reads and writes the same
            // slots on every run, through its `TaskSlots`, and each value it reads goes into a
            // value it writes.
            straight_line: unsafe { StraightLine::new() },
        };
    };
    format_file(&header(source), tokens)
}

/// The copies of `IoCode`: `scatter_state` and `scatter_estimates` (the inputs before the gains,
/// and `â`), `gather_tau` and `gather_a_dot` (the outputs `τ` and `ȧ`), one constant-length copy
/// per run.
fn io_code(layout: Layout, io: &[IoRun]) -> TokenStream {
    let (gains, nin, n, nout) = (layout.gains(), layout.input_len(), layout.n, layout.output_len());
    let within = |law: std::ops::Range<usize>| io.iter().filter(move |r| law.contains(&(r.law as usize)));
    let scatter = |name: &str, doc: String, law: std::ops::Range<usize>| {
        let stores = within(law.clone()).map(|r| {
            let [law, slot, len] = [r.law, r.slot, r.len].map(|v| Literal::usize_unsuffixed(v as usize));
            quote!(a.write_run::<#len>(#slot, input, #law);)
        });
        let (f, end) = (ident(name), Literal::usize_unsuffixed(law.end));
        quote! {
            #[doc = #doc]
            fn #f(input: &[f64], a: TaskArena<'_>) {
                let input: &[f64; #end] = input.first_chunk().expect("a law input of this robot");
                let a = a.sized::<ARENA_LEN>().expect("arena sized by GRAPH");
                #(#stores)*
            }
        }
    };
    let gather = |name: &str, doc: String, law: std::ops::Range<usize>| {
        let loads = within(nin + law.start..nin + law.end).map(|r| {
            let at = Literal::usize_unsuffixed(r.law as usize - nin);
            let [slot, len] = [r.slot, r.len].map(|v| Literal::usize_unsuffixed(v as usize));
            quote!(a.read_run::<#len>(#slot, out, #at);)
        });
        let (f, end) = (ident(name), Literal::usize_unsuffixed(law.end));
        quote! {
            #[doc = #doc]
            fn #f(a: TaskArena<'_>, out: &mut [f64]) {
                let out: &mut [f64; #end] = out.first_chunk_mut().expect("a law output of this robot");
                let a = a.sized::<ARENA_LEN>().expect("arena sized by GRAPH");
                #(#loads)*
            }
        }
    };
    let state = gains.start;
    [
        scatter(
            "scatter_state",
            format!(" Stores the state and desired motion (the law's first {state} inputs) into their slots."),
            0..state,
        ),
        scatter(
            "scatter_estimates",
            format!(" Stores the estimates `â` (inputs {} to {nin}) into their slots.", gains.end),
            gains.end..nin,
        ),
        gather("gather_tau", format!(" Loads `τ` (the law's first {n} outputs) from its slots."), 0..n),
        gather("gather_a_dot", format!(" Loads `ȧ` (outputs {n} to {nout}) from its slots."), n..nout),
    ]
    .into_iter()
    .collect()
}

/// The task graph as JSON (`taskgraph_<preset>.json`).
pub fn taskgraph_json(law: &SymbolicLaw, part: &Partition) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{{");
    let _ = writeln!(s, "  \"robot\": \"{}\",", law.robot.name);
    let _ = writeln!(s, "  \"preset\": \"{}\",", part.grain.name);
    let _ = writeln!(s, "  \"grain_tasks\": {},", part.tasks_asked());
    let _ = writeln!(s, "  \"total_cost\": {},", part.total_cost());
    let _ = writeln!(s, "  \"critical_path\": {},", part.critical_path());
    let _ = writeln!(s, "  \"op_critical_path\": {},", law_dag(law).0.critical_path());
    let _ = writeln!(s, "  \"cut_scalars\": {},", part.cut_scalars());
    let _ = writeln!(s, "  \"tasks\": [");
    for (t, task) in part.tasks.iter().enumerate() {
        let preds: Vec<String> =
            task.preds.iter().map(|(p, v)| format!("{{\"task\": {p}, \"volume\": {v}}}")).collect();
        let comma = if t + 1 < part.tasks.len() { "," } else { "" };
        let _ = writeln!(
            s,
            "    {{\"id\": {t}, \"name\": \"{}\", \"cost\": {}, \"preds\": [{}]}}{comma}",
            task.name,
            task.cost,
            preds.join(", ")
        );
    }
    let _ = writeln!(s, "  ]");
    let _ = writeln!(s, "}}");
    s
}

/// The task graph for Graphviz (`taskgraph_<preset>.dot`): nodes labelled with name and cost,
/// edges with the scalars they carry.
pub fn taskgraph_dot(law: &SymbolicLaw, part: &Partition, source: &str) -> String {
    let mut s = format!("// generated by arcgen-codegen from {source} — do not edit.\n");
    let _ = writeln!(s, "digraph \"{}_{}\" {{", law.robot.name, part.grain.name);
    let _ = writeln!(s, "  rankdir=TB;\n  node [shape=box, fontname=\"Helvetica\"];");
    for (t, task) in part.tasks.iter().enumerate() {
        let _ = writeln!(s, "  t{t} [label=\"{t}: {}\\n{} ops\"];", task.name, task.cost);
    }
    for (t, task) in part.tasks.iter().enumerate() {
        for (p, v) in &task.preds {
            let _ = writeln!(s, "  t{p} -> t{t} [label=\"{v}\"];");
        }
    }
    s.push_str("}\n");
    s
}
