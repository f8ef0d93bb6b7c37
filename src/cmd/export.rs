//! `arcgen export`: a robot's model written as URDF, for MuJoCo, Pinocchio or RViz.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use arcgen::RobotArg;
use arcgen_controller::atomic_file::write_atomically;
use arcgen_controller::model::export::to_urdf;

/// The formats `export` writes.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Format {
    /// URDF: DH frames become joint origins, inertias are placed in each URDF link's frame.
    Urdf,
}

/// Options of `arcgen export`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot: a built-in name or a path to a robot file.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Output format.
    #[arg(long, value_enum, default_value = "urdf")]
    format: Format,
    /// Write to this file (atomically) instead of standard output.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Writes the robot's model in the chosen format.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let robot = args.robot.load()?;
    let g = robot.gravity;
    if [g.x, g.y, g.z] != [0.0, 0.0, -9.81] {
        eprintln!(
            "note: URDF has no gravity: `{}` has gravity ({}, {}, {}) m/s², which a URDF reader replaces by its own (usually (0, 0, -9.81))",
            robot.name, g.x, g.y, g.z
        );
    }
    let text = match args.format {
        Format::Urdf => to_urdf(&robot, &args.robot.0),
    };
    match &args.out {
        Some(path) => {
            write_atomically(path, text).map_err(|e| format!("{}: cannot write the export: {e}", path.display()))?
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())?;
            out.flush()?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
