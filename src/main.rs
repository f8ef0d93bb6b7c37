//! `arcgen`: the command-line front end (simulate, schedule, bench, inspect, dynamics).

mod cmd;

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
    /// Inverse dynamics τ(q, q̇, q̈) for JSON lines on stdin: {"q":[..],"qd":[..],"qdd":[..]}.
    Dynamics(cmd::dynamics::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Dynamics(args) => cmd::dynamics::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
