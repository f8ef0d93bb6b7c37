//! `arcgen`: the command-line front end (simulate, schedule, calibrate, bench, inspect, dynamics,
//! export).

mod cmd;
// Drawing (plotters, with its font stack) is the command line's alone: the library, which the C
// API links whole into a static archive, stays free of it.
mod gantt;
mod plot;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// arcgen: a robot parameter file in, a specialised, verified, parallel adaptive controller out.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Closed-loop adaptive tracking on the true plant, against PD and computed torque.
    Simulate(cmd::simulate::Args),
    /// Critical path, lower bounds and an optimal schedule of a task graph (robot or STG file).
    Schedule(cmd::schedule::Args),
    /// Measure each task's time and the cross-core hand-off cost, for `schedule --costs`.
    Calibrate(cmd::calibrate::Args),
    /// Time the generated kernel against the numeric reference of the same law.
    Bench(cmd::bench::Args),
    /// Print the generated equations of a robot, whole or one quantity down to the inputs.
    Inspect(cmd::inspect::Args),
    /// Inverse dynamics τ(q, q̇, q̈) for JSON lines on stdin: {"q":[..],"qd":[..],"qdd":[..]}.
    Dynamics(cmd::dynamics::Args),
    /// Write a robot's model as URDF (DH frames as joint origins), for MuJoCo, Pinocchio or RViz.
    Export(cmd::export::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Schedule(args) => cmd::schedule::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Inspect(args) => cmd::inspect::run(args),
        Command::Dynamics(args) => cmd::dynamics::run(args),
        Command::Export(args) => cmd::export::run(args),
    };
    match result {
        Ok(code) => code,
        // A closed pipe (`arcgen inspect | head`) is the reader's choice, not an error.
        Err(e) if e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) => {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
