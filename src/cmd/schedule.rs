//! `arcgen schedule`: critical path, lower bounds and an optimal (or best-found) schedule of
//! a robot's task graph or of an STG file, with an optional Gantt chart.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use arcgen::RobotArg;
use arcgen_codegen::kernel::SymbolicLaw;
use arcgen_codegen::partition::{Grain, Partition};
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
    /// Grain: `coarse`, `fine`, or an average number of operations per task (`--grain-ops N`
    /// is the same option).
    #[arg(long, alias = "grain-ops", default_value = "coarse")]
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

/// The task graph to schedule, a description of where it came from, and the measured
/// communication model when `--costs` gave one.
fn graph(args: &Args) -> Result<(TaskGraph, String, Option<CommModel>), Box<dyn std::error::Error>> {
    if let Some(path) = &args.stg {
        if args.costs.is_some() {
            return Err("--costs applies to a robot's generated task graph, not to --stg".into());
        }
        return Ok((read_stg(path)?, path.display().to_string(), None));
    }
    let built = args.robot.built()?;
    if let Some(g) = built.graph(&args.grain) {
        if let Some(file) = &args.costs {
            let cal = Calibration::read(file)?;
            let ps = cal.task_costs_ps(g)?;
            let graph = g.task_graph_with(|i| ps[i])?;
            let source = format!("{} {} (measured costs in ps from {})", built.name, g.preset, file.display());
            return Ok((graph, source, Some(cal.comm_model_ps())));
        }
        return Ok((g.task_graph(), format!("{} {} (generated)", built.name, g.preset), None));
    }
    if args.costs.is_some() {
        return Err("--costs needs a generated grain (`coarse` or `fine`): only their tasks were timed".into());
    }
    let ops: u64 = args.grain.parse().map_err(|_| {
        format!("--grain `{}`: expected `coarse`, `fine` or a positive number of operations per task", args.grain)
    })?;
    if ops == 0 {
        return Err("--grain: operations per task must be positive".into());
    }
    let law = SymbolicLaw::trace(&built.robot()?);
    let part = Partition::new(&law, Grain { name: "custom", ops });
    let tasks = part
        .tasks
        .iter()
        .map(|t| Task {
            name: t.name.clone(),
            cost: t.cost,
            preds: t.preds.iter().map(|&(p, v)| Edge { from: p, volume: v }).collect(),
        })
        .collect();
    Ok((TaskGraph::new(tasks)?, format!("{} at {ops} ops/task", built.name), None))
}

/// Schedules and reports.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    if !(1..=MAX_PROCS).contains(&args.procs) {
        return Err(format!("--procs must be between 1 and {MAX_PROCS}, not {}", args.procs).into());
    }
    if let Some(path) = &args.gantt {
        atomic_file::prepare(path).map_err(|e| format!("{}: cannot write the Gantt chart: {e}", path.display()))?;
    }
    let (graph, source, measured_comm) = graph(&args)?;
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
    println!("{source}: {} tasks, total work {total}, critical path {cp}", graph.len());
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
