//! `arcgen simulate` (being written).

use std::process::ExitCode;

/// Options of `arcgen simulate`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the simulation.
pub fn run(_args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    Err("not yet".into())
}
