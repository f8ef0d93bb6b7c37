//! `arcgen calibrate`: measures each task's time and the cross-core hand-off cost on this
//! machine and writes them to a calibration file for `arcgen schedule --costs` and `arcgen bench --costs`.
//!
//! Owns the command line and the summary it prints; the measuring and the file format are
//! the controller's (`arcgen_controller::executor::Calibration`).

use std::error::Error;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use arcgen::RobotArg;
use arcgen_controller::sample::{law_input, rng};
use arcgen_controller::taskgraph::GeneratedGraph;

/// Options of `arcgen calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Task-graph presets to time (repeat the option for several); default: every preset.
    #[arg(long = "grain")]
    grains: Vec<String>,
    /// Calibration file to write (default: `calibration-<robot>.json`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Measures, prints a summary and writes the calibration file.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn Error>> {
    let built = args.robot.built()?;
    if let Some((k, g)) = args.grains.iter().enumerate().find(|(k, g)| args.grains[..*k].contains(g)) {
        return Err(format!("--grain `{g}` is given twice (option {} repeats an earlier one)", k + 1).into());
    }
    let graphs: Vec<&'static GeneratedGraph> = if args.grains.is_empty() {
        built.graphs.to_vec()
    } else {
        args.grains
            .iter()
            .map(|g| {
                built.graph(g).ok_or_else(|| {
                    let have: Vec<&str> = built.graphs.iter().map(|g| g.preset).collect();
                    format!("robot `{}` has no preset `{g}` (it has: {})", built.name, have.join(", "))
                })
            })
            .collect::<Result<_, _>>()?
    };
    let robot = built.robot()?;
    let out = args.out.unwrap_or_else(|| PathBuf::from(format!("calibration-{}.json", built.name)));
    // A bad output path fails now, not after the measurements.
    arcgen_controller::atomic_file::prepare(&out)
        .map_err(|e| format!("{}: cannot write the calibration: {e}", out.display()))?;
    let input = law_input(&mut rng(1), &robot);
    let cal = built.calibrate(&graphs, &input);
    cal.write(&out)?;

    let m = &cal.machine;
    let mut stdout = std::io::stdout().lock();
    let load = m.load_avg.map_or_else(|| "unknown".to_string(), |l| format!("{:.2} {:.2} {:.2}", l[0], l[1], l[2]));
    writeln!(
        stdout,
        "calibration of {} on {} ({} cores, load average {load})",
        cal.robot,
        m.cpu.as_deref().unwrap_or("an unknown CPU"),
        m.cores
    )?;
    if m.load_avg.is_some_and(|l| l[0] > 0.5) {
        writeln!(stdout, "  the machine is busy: the figures are noisy; calibrate again when it is quiet")?;
    }
    for p in &cal.presets {
        let sum: f64 = p.tasks.iter().map(|t| t.median_ns).sum();
        writeln!(
            stdout,
            "  {:<6} {:>3} tasks: {sum:>8.0} ns timed alone, serial cycle {:>8.0} ns (scatter + gather {:.0} ns); scheduler costs scaled by {:.2}",
            p.preset,
            p.tasks.len(),
            p.serial_cycle_ns,
            p.io_ns,
            p.context_factor()
        )?;
        let hosts: Vec<(f64, f64)> = p.tasks.iter().filter_map(|t| Some((t.median_ns, t.resident_ns?))).collect();
        if let (false, Some(io)) = (hosts.is_empty(), p.resident_io_ns) {
            let (plain, resident) = hosts.iter().fold((0.0, 0.0), |(a, b), (p, r)| (a + p, b + r));
            writeln!(
                stdout,
                "         estimates resident: {} {resident:.0} ns instead of {plain:.0} ns, scatter + gather {io:.0} ns",
                match hosts.len() {
                    1 => "the task that updates them".to_string(),
                    n => format!("the {n} tasks that update them"),
                }
            )?;
        }
    }
    let h = &cal.handoff;
    let points: Vec<String> = h.round_trips.iter().map(|r| format!("{}: {:.0}", r.scalars, r.ns)).collect();
    writeln!(
        stdout,
        "  hand-off between cores {}{}: {:.0} ns one way, {:.2} ns per extra scalar (round trips by scalars, ns: {}); the caller's copies of a helper's scalars {}",
        h.cores.iter().map(usize::to_string).collect::<Vec<_>>().join(" and "),
        if h.pinned { "" } else { " (not pinned)" },
        h.latency_ns,
        h.per_scalar_ns,
        points.join(", "),
        super::bench::copy_costs(h)
    )?;
    if !cal.core_kernel_ns.is_empty() {
        let times: Vec<String> = cal.core_kernel_ns.iter().map(|t| format!("{t:.0}")).collect();
        writeln!(
            stdout,
            "  the fused kernel on each worker's core, worker 0's first: {} ns (the model runs each helper at its core's speed)",
            times.join(", ")
        )?;
    }
    writeln!(stdout, "wrote {}", out.display())?;
    Ok(ExitCode::SUCCESS)
}
