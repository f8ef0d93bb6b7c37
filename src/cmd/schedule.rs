//! `arcgen schedule`: critical path, lower bounds and an optimal (or best-found) schedule of
//! a robot's task graph or of an STG file, with an optional Gantt chart.

use std::fmt;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use arcgen::RobotArg;
use arcgen_codegen::kernel::SymbolicLaw;
use arcgen_codegen::partition::{Grain, Partition, law_dag};
use arcgen_controller::atomic_file;
use arcgen_controller::executor::Calibration;
use arcgen_controller::schedule::{
    Budget, CommModel, Edge, Schedule, StopReason, Task, TaskGraph, cp_misf_until, critical_path,
    density_lower_bound_until, df_ihs, read_stg, serial, simple_lower_bound,
};
use clap::ValueEnum;

/// Most processors `--procs` accepts.
pub const MAX_PROCS: usize = 65_536;

/// Options of `arcgen schedule`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot whose task graph is scheduled.
    #[arg(long, default_value = "puma560", conflicts_with = "stg")]
    robot: RobotArg,
    /// Grain: `coarse` (38 tasks), `fine` (65 tasks), `links` (three per link: whole-link
    /// schedules), or a number of tasks to cut the law into.
    #[arg(long, default_value = "coarse", allow_hyphen_values = true, conflicts_with = "stg")]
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
    #[arg(long, value_parser = parse_comm, allow_hyphen_values = true)]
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

impl fmt::Display for Algo {
    /// The algorithm's name as the literature writes it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Algo::Dfihs => "DF/IHS",
            Algo::Cpmisf => "CP/MISF",
        })
    }
}

/// Which lower bound is the one in force: the largest, named.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Binding {
    /// The critical path.
    CriticalPath,
    /// The work spread evenly, `⌈work/m⌉`.
    Work,
    /// The Fernandez–Bussell load-density bound, above both.
    Density,
    /// No bound: the exhausted search proved the length optimal.
    Search,
}

impl Binding {
    /// The bound that gives `bound`, checked in the order of the text (critical path, work,
    /// density); a bound above all three can only come from an exhausted search.
    fn of(bound: u64, cp: u64, work: u64, density: u64) -> Binding {
        if bound == cp {
            Binding::CriticalPath
        } else if bound == work {
            Binding::Work
        } else if bound == density {
            Binding::Density
        } else {
            Binding::Search
        }
    }

    /// The name in `--json` (`bound`).
    fn key(self) -> &'static str {
        match self {
            Binding::CriticalPath => "critical_path",
            Binding::Work => "work",
            Binding::Density => "density",
            Binding::Search => "search",
        }
    }
}

impl fmt::Display for Binding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Binding::CriticalPath => "the critical path",
            Binding::Work => "the work per processor ⌈work/m⌉",
            Binding::Density => "the load-density bound",
            Binding::Search => "the exhausted search",
        })
    }
}

/// Why DF/IHS stopped, in words (the `--json` field `stop` keeps the variant's name).
fn stop_words(stop: StopReason) -> &'static str {
    match stop {
        StopReason::ProvedLowerBound => "proved optimal: it reaches the lower bound",
        StopReason::Exhausted => "proved optimal: the search tree was exhausted",
        StopReason::NodeBudget => "not proved optimal: the node budget ran out",
        StopReason::TimeBudget => "not proved optimal: the time budget ran out",
    }
}

/// A task as the processor lists print it: its name, and its index when the name is not
/// the index (STG tasks are named by their index).
fn task_label(graph: &TaskGraph, t: usize) -> String {
    let name = &graph.tasks()[t].name;
    if *name == t.to_string() { name.clone() } else { format!("{name} ({t})") }
}

fn parse_comm(s: &str) -> Result<CommModel, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [l, p] = parts.as_slice() else {
        return Err(format!("expected LATENCY,PER_SCALAR (two integers), got `{s}`"));
    };
    let num = |x: &str, what: &str| super::whole_in(x, 0, u64::MAX).map_err(|e| format!("{what} `{x}`: {e}"));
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
        return Err("--costs needs a generated grain (`coarse`, `fine` or `links`): only their tasks were timed".into());
    }
    let tasks: usize = args.grain.parse().map_err(|_| {
        format!("--grain `{}`: expected `coarse`, `fine`, `links` or a positive number of tasks", args.grain)
    })?;
    if !(1..=MAX_TASKS).contains(&tasks) {
        return Err(format!("--grain: the number of tasks must be between 1 and {MAX_TASKS}, not {tasks}").into());
    }
    let law = SymbolicLaw::trace(&built.robot()?);
    let part = Partition::new(&law, Grain::tasks(tasks));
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
    let work_bound = total.div_ceil(m as u64);
    let started = Instant::now();
    let density =
        density_lower_bound_until(&graph, m, Some(started + Duration::from_millis(args.budget_ms))).max(simple);
    // The budget bounds everything after parsing: the bounds, CP/MISF and the search.
    let deadline = started + Duration::from_millis(args.budget_ms);
    let (schedule, lower_bound, optimal, nodes, stop, words, list_length): (
        Schedule,
        u64,
        bool,
        u64,
        String,
        &str,
        Option<u64>,
    ) = match args.algo {
        Algo::Cpmisf => match cp_misf_until(&graph, m, &comm, Some(deadline)) {
            Some(list) => {
                let optimal = list.length == density;
                let (stop, words) = if optimal {
                    ("reached the lower bound", "proved optimal: it reaches the lower bound")
                } else {
                    ("heuristic", "not proved optimal: a heuristic, no search")
                };
                let length = Some(list.length);
                (list, density, optimal, 0, stop.into(), words, length)
            }
            None => {
                let words =
                    "not proved optimal: the time budget ran out before CP/MISF finished (all tasks on one processor)";
                (serial(&graph, m), density, false, 0, "TimeBudget".into(), words, None)
            }
        },
        Algo::Dfihs => {
            let left = deadline.saturating_duration_since(Instant::now());
            let r = df_ihs(&graph, m, &comm, Budget::time(left));
            (
                r.schedule,
                r.lower_bound,
                r.optimal,
                r.nodes,
                format!("{:?}", r.stop),
                stop_words(r.stop),
                r.cpmisf_length,
            )
        }
    };
    let millis = started.elapsed().as_secs_f64() * 1e3;
    schedule.validate(&graph, &comm)?;
    let binding = Binding::of(lower_bound, cp, work_bound, density);
    if let Some(path) = &args.gantt {
        let title = format!("{source}: {m} processors, {} length {}", args.algo, schedule.length);
        let unit = match (&args.stg, &args.costs) {
            (Some(_), _) => "the STG file's time units",
            (None, Some(_)) => "ps, measured",
            (None, None) => "operations, estimated",
        };
        atomic_file::write_atomically(path, &crate::gantt::svg(&graph, &schedule, &title, unit)?)
            .map_err(|e| format!("{}: cannot write the Gantt chart: {e}", path.display()))?;
    }
    let assignment = schedule.assignment();
    let mut out = std::io::stdout().lock();
    if args.json {
        let algo = args.algo.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default();
        let v = serde_json::json!({
            "source": source,
            "procs": m,
            "procs_requested": args.procs,
            "algo": algo,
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
            "bound": binding.key(),
            "length": schedule.length,
            "cpmisf_length": list_length,
            "optimal": optimal,
            "stop": stop,
            "nodes": nodes,
            "millis": millis,
            "assignment": assignment,
        });
        writeln!(out, "{v}")?;
        return Ok(ExitCode::SUCCESS);
    }
    writeln!(
        out,
        "{source}: {} tasks, total work {total}, critical path {cp} (parallelism {:.2})",
        graph.len(),
        ratio(total, cp)
    )?;
    if let Some(l) = &law {
        writeln!(
            out,
            "operation level: critical path {} of {} operations (parallelism {:.2}); this cut: critical path {} operations ({:.2}x the operation level), {} scalars handed between tasks per cycle",
            l.op_cp,
            l.total_ops,
            ratio(l.total_ops, l.op_cp),
            l.task_cp_ops,
            ratio(l.task_cp_ops, l.op_cp),
            l.cut_scalars
        )?;
        if let Some((cp_ms, p)) = l.original(graph.len()) {
            writeln!(
                out,
                "the original work's {}-task graph of the PUMA 560: critical path {cp_ms} ms, parallelism {p:.2}",
                graph.len()
            )?;
        }
    }
    if !comm.is_free() {
        writeln!(out, "communication: latency {} + {} per scalar", comm.latency, comm.per_scalar)?;
    }
    if m < args.procs {
        writeln!(out, "processors {}: {} beyond the task count stay idle", args.procs, args.procs - m)?;
    }
    writeln!(
        out,
        "processors {m}: lower bound {lower_bound}, from {binding} (critical path {cp}, ⌈work/m⌉ {work_bound}, load density {density})"
    )?;
    match list_length {
        Some(length) => writeln!(out, "CP/MISF length {length}")?,
        None => writeln!(out, "CP/MISF did not finish within the budget")?,
    }
    let gap = schedule.length - lower_bound.min(schedule.length);
    let gap = if gap > 0 { format!(", gap {gap} to the lower bound") } else { String::new() };
    let words = if optimal && binding != Binding::Search { format!("{words} ({binding})") } else { words.to_string() };
    writeln!(out, "{} length {}: {words}{gap}; {nodes} nodes, {millis:.1} ms", args.algo, schedule.length)?;
    for (p, tasks) in assignment.iter().enumerate() {
        let busy: u64 = tasks.iter().map(|&t| graph.tasks()[t].cost).sum();
        let list: Vec<String> = tasks.iter().map(|&t| task_label(&graph, t)).collect();
        writeln!(out, "  P{p} (busy {busy}, {} tasks): {}", tasks.len(), list.join(", "))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::Binding;

    #[test]
    fn the_binding_bound_is_named() {
        assert_eq!(Binding::of(10, 10, 7, 10), Binding::CriticalPath);
        assert_eq!(Binding::of(12, 10, 12, 12), Binding::Work);
        assert_eq!(Binding::of(13, 10, 12, 13), Binding::Density);
        assert_eq!(Binding::of(14, 10, 12, 13), Binding::Search);
        assert_eq!(Binding::Density.to_string(), "the load-density bound");
    }
}
