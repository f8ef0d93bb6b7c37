//! `arcgen schedule`: critical path, lower bounds and an optimal (or best-found) schedule of
//! a robot's task graph or of an STG file, with an optional Gantt chart.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use arcgen::RobotArg;
use arcgen_codegen::kernel::SymbolicLaw;
use arcgen_codegen::partition::{Grain, Partition, law_dag};
use arcgen_controller::atomic_file;
use arcgen_controller::executor::Calibration;
use arcgen_controller::schedule::{
    Budget, CommModel, Edge, Schedule, Task, TaskGraph, cp_misf_until, critical_path, density_lower_bound_until,
    df_ihs, read_stg, serial, simple_lower_bound,
};

/// Most processors `--procs` accepts.
pub const MAX_PROCS: usize = 65_536;

/// Options of `arcgen schedule`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot whose task graph is scheduled.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Grain: `coarse` (38 tasks), `fine` (65 tasks), or a number of tasks to cut the law into.
    #[arg(long, default_value = "coarse")]
    grain: String,
    /// Number of processors (1 to 65 536; those beyond the task count stay idle and cost nothing).
    #[arg(long, default_value_t = 2)]
    procs: usize,
    /// Algorithm.
    #[arg(long, value_enum, default_value_t = Algo::Dfihs)]
    algo: Algo,
    /// Schedule this Standard Task Graph Set file instead of a robot's graph.
    #[arg(long)]
    stg: Option<PathBuf>,
    /// Communication model `LATENCY,PER_SCALAR` (same unit as task costs): an edge between
    /// processors delays its successor by `latency + volume × per_scalar`.
    #[arg(long, value_parser = parse_comm)]
    comm: Option<CommModel>,
    /// Time budget in milliseconds for everything after reading the graph: CP/MISF, the lower
    /// bounds and the DF/IHS search (the best schedule found is returned when it runs out).
    #[arg(long, default_value_t = 1000)]
    budget_ms: u64,
    /// Calibration file from `arcgen calibrate`: task weights become measured times and the
    /// communication model the measured hand-off cost (both in picoseconds), unless `--comm` is given.
    #[arg(long)]
    costs: Option<PathBuf>,
    /// Write a Gantt chart (SVG) of the schedule here.
    #[arg(long)]
    gantt: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Scheduling algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Algo {
    /// Depth-first implicit heuristic search (optimal when it proves so).
    Dfihs,
    /// Critical path / most immediate successors first list scheduling.
    Cpmisf,
}

fn parse_comm(s: &str) -> Result<CommModel, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [l, p] = parts.as_slice() else {
        return Err(format!("expected LATENCY,PER_SCALAR (two integers), got `{s}`"));
    };
    let num = |x: &str, what: &str| x.trim().parse::<u64>().map_err(|e| format!("{what} `{x}`: {e}"));
    Ok(CommModel { latency: num(l, "latency")?, per_scalar: num(p, "per-scalar cost")? })
}

/// Most tasks `--grain N` cuts a law into.
pub const MAX_TASKS: usize = 100_000;

/// The original work's task graphs of the PUMA 560 (Ziauddin & Zalzal): tasks, critical path
/// in ms and parallelism (total work 16.6 ms over the critical path), as published.
const ORIGINAL: [(usize, f64, f64); 2] = [(38, 6.27, 2.65), (65, 3.84, 4.34)];

/// The task graph to schedule and what is known about where it came from.
struct Input {
    graph: TaskGraph,
    source: String,
    /// The measured communication model, when `--costs` gave one.
    comm: Option<CommModel>,
    /// For a robot's law: the operation-level figures and the cut.
    law: Option<LawFigures>,
}

/// A robot's cut law next to its operation-level DAG (costs are operation estimates).
struct LawFigures {
    robot: &'static str,
    total_ops: u64,
    task_cp_ops: u64,
    op_cp: u64,
    cut_scalars: u64,
}

impl LawFigures {
    /// `(critical path in ms, parallelism)` of the original work's graph with this task count
    /// (PUMA 560 only).
    fn original(&self, tasks: usize) -> Option<(f64, f64)> {
        ORIGINAL.iter().find(|o| o.0 == tasks && self.robot == "puma560").map(|o| (o.1, o.2))
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

fn graph(args: &Args) -> Result<Input, Box<dyn std::error::Error>> {
    if let Some(path) = &args.stg {
        if args.costs.is_some() {
            return Err("--costs applies to a robot's generated task graph, not to --stg".into());
        }
        return Ok(Input { graph: read_stg(path)?, source: path.display().to_string(), comm: None, law: None });
    }
    let built = args.robot.built()?;
    if let Some(g) = built.graph(&args.grain) {
        let est = g.task_graph();
        let law = Some(LawFigures {
            robot: built.name,
            total_ops: g.total_cost(),
            task_cp_ops: critical_path(&est),
            op_cp: g.op_critical_path,
            cut_scalars: g.cut_scalars(),
        });
        if let Some(file) = &args.costs {
            let cal = Calibration::read(file)?;
            let ps = cal.task_costs_ps(g)?;
            let graph = g.task_graph_with(|i| ps[i])?;
            let source = format!("{} {} (measured costs in ps from {})", built.name, g.preset, file.display());
            return Ok(Input { graph, source, comm: Some(cal.comm_model_ps()), law });
        }
        return Ok(Input { graph: est, source: format!("{} {} (generated)", built.name, g.preset), comm: None, law });
    }
    if args.costs.is_some() {
        return Err("--costs needs a generated grain (`coarse` or `fine`): only their tasks were timed".into());
    }
    let tasks: usize = args
        .grain
        .parse()
        .map_err(|_| format!("--grain `{}`: expected `coarse`, `fine` or a positive number of tasks", args.grain))?;
    if !(1..=MAX_TASKS).contains(&tasks) {
        return Err(format!("--grain: the number of tasks must be between 1 and {MAX_TASKS}, not {tasks}").into());
    }
    let law = SymbolicLaw::trace(&built.robot()?);
    let part = Partition::new(&law, Grain { name: "custom", tasks });
    let graph = TaskGraph::new(
        part.tasks
            .iter()
            .map(|t| Task {
                name: t.name.clone(),
                cost: t.cost,
                preds: t.preds.iter().map(|&(p, v)| Edge { from: p, volume: v }).collect(),
            })
            .collect(),
    )?;
    let figures = LawFigures {
        robot: built.name,
        total_ops: part.total_cost(),
        task_cp_ops: part.critical_path(),
        op_cp: law_dag(&law).0.critical_path(),
        cut_scalars: part.cut_scalars(),
    };
    let source = if part.tasks.len() < tasks {
        format!("{} cut into {} tasks (the finest grain: {tasks} asked)", built.name, part.tasks.len())
    } else {
        format!("{} cut into {tasks} tasks", built.name)
    };
    Ok(Input { graph, source, comm: None, law: Some(figures) })
}

/// Schedules and reports.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    if !(1..=MAX_PROCS).contains(&args.procs) {
        return Err(format!("--procs must be between 1 and {MAX_PROCS}, not {}", args.procs).into());
    }
    if let Some(path) = &args.gantt {
        atomic_file::prepare(path).map_err(|e| format!("{}: cannot write the Gantt chart: {e}", path.display()))?;
    }
    let Input { graph, source, comm: measured_comm, law } = graph(&args)?;
    let comm = args.comm.or(measured_comm).unwrap_or_else(CommModel::none);
    // Processors beyond the task count stay idle: they change nothing and cost nothing.
    let m = args.procs.min(graph.len().max(1));
    let (cp, total) = (critical_path(&graph), graph.total_work());
    let simple = simple_lower_bound(&graph, m);
    let started = Instant::now();
    // The budget bounds everything after parsing, CP/MISF and the bounds included.
    let deadline = started + Duration::from_millis(args.budget_ms);
    let (schedule, lower_bound, optimal, nodes, stop, list_length): (Schedule, u64, bool, u64, String, Option<u64>) =
        match args.algo {
            Algo::Cpmisf => {
                let list = cp_misf_until(&graph, m, &comm, Some(deadline));
                let lb = density_lower_bound_until(&graph, m, Some(deadline)).max(simple);
                match list {
                    Some(list) => {
                        let optimal = list.length == lb;
                        let stop = if optimal { "reached the lower bound" } else { "heuristic" };
                        let length = Some(list.length);
                        (list, lb, optimal, 0, stop.into(), length)
                    }
                    None => {
                        let stop = "time budget (CP/MISF unfinished: all tasks on one processor)";
                        (serial(&graph, m), lb, false, 0, stop.into(), None)
                    }
                }
            }
            Algo::Dfihs => {
                let r = df_ihs(&graph, m, &comm, Budget::time(Duration::from_millis(args.budget_ms)));
                (r.schedule, r.lower_bound, r.optimal, r.nodes, format!("{:?}", r.stop), r.cpmisf_length)
            }
        };
    let millis = started.elapsed().as_secs_f64() * 1e3;
    schedule.validate(&graph, &comm)?;
    if let Some(path) = &args.gantt {
        let title = format!("{source}: {m} processors, length {} ({:?})", schedule.length, args.algo);
        atomic_file::write_atomically(path, &crate::gantt::svg(&graph, &schedule, &title)?)
            .map_err(|e| format!("{}: cannot write the Gantt chart: {e}", path.display()))?;
    }
    let assignment = schedule.assignment();
    if args.json {
        let v = serde_json::json!({
            "source": source,
            "procs": args.procs,
            "algo": format!("{:?}", args.algo).to_lowercase(),
            "comm": {"latency": comm.latency, "per_scalar": comm.per_scalar},
            "tasks": graph.len(),
            "total": total,
            "cp": cp,
            "parallelism": ratio(total, cp),
            "op_cp": law.as_ref().map(|l| l.op_cp),
            "op_parallelism": law.as_ref().map(|l| ratio(l.total_ops, l.op_cp)),
            "cut_scalars": law.as_ref().map(|l| l.cut_scalars),
            "original_parallelism": law.as_ref().and_then(|l| l.original(graph.len())).map(|o| o.1),
            "simple_lower_bound": simple,
            "lower_bound": lower_bound,
            "length": schedule.length,
            "cpmisf_length": list_length,
            "optimal": optimal,
            "stop": stop,
            "nodes": nodes,
            "millis": millis,
            "assignment": assignment,
        });
        println!("{v}");
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{source}: {} tasks, total work {total}, critical path {cp} (parallelism {:.2})",
        graph.len(),
        ratio(total, cp)
    );
    if let Some(l) = &law {
        println!(
            "operation level: critical path {} of {} operations (parallelism {:.2}); this cut: critical path {} operations ({:.2}x the operation level), {} scalars handed between tasks per cycle",
            l.op_cp,
            l.total_ops,
            ratio(l.total_ops, l.op_cp),
            l.task_cp_ops,
            ratio(l.task_cp_ops, l.op_cp),
            l.cut_scalars
        );
        if let Some((cp_ms, p)) = l.original(graph.len()) {
            println!(
                "the original work's {}-task graph of the PUMA 560: critical path {cp_ms} ms, parallelism {p:.2}",
                graph.len()
            );
        }
    }
    if !comm.is_free() {
        println!("communication: latency {} + {} per scalar", comm.latency, comm.per_scalar);
    }
    if m < args.procs {
        println!("processors {}: {} beyond the task count stay idle", args.procs, args.procs - m);
    }
    println!("processors {m}: lower bound {lower_bound} (max(CP, ⌈work/m⌉) = {simple})");
    match list_length {
        Some(length) => println!("CP/MISF length {length}"),
        None => println!("CP/MISF did not finish within the budget"),
    }
    let verdict = if optimal { "optimal (proved)" } else { "best found, not proved optimal" };
    println!(
        "{:?} length {} — {verdict}; gap to the bound {}; {stop}; {nodes} nodes, {millis:.1} ms",
        args.algo,
        schedule.length,
        schedule.length - lower_bound.min(schedule.length)
    );
    for (p, tasks) in assignment.iter().enumerate() {
        let busy: u64 = tasks.iter().map(|&t| graph.tasks()[t].cost).sum();
        let list: Vec<String> = tasks.iter().map(usize::to_string).collect();
        println!("  P{p} (busy {busy}): {}", list.join(" "));
    }
    Ok(ExitCode::SUCCESS)
}
