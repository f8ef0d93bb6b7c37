//! `arcgen calibrate` (being written).

use std::process::ExitCode;

/// Options of `arcgen calibrate`.
#[derive(clap::Args)]
pub struct Args {}

/// Measures task times and hand-off costs.
pub fn run(_args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    Err("not yet".into())
}
