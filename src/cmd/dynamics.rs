//! `arcgen dynamics`: inverse dynamics as a JSON-lines filter, for scripts and cross-checks.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use arcgen::RobotArg;
use arcgen_controller::dynamics::rnea;
use serde::Deserialize;

/// Options of `arcgen dynamics`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot: a built-in name (see `robots/`) or a path to a robot file.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Which implementation computes τ.
    #[arg(long, value_enum, default_value_t = Engine::Reference)]
    engine: Engine,
}

/// Implementation of the inverse dynamics.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Engine {
    /// The nalgebra RNEA (the oracle).
    Reference,
    /// The generated adaptive kernel with `q̇_r = q̇`, `q̈_r = q̈`, `â` = the robot's parameters, so `τ = Y a`.
    Generated,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// Reads one query per line and prints `{"tau":[..]}`; bad lines are reported on stderr with
/// their line number, skipped, and make the exit status non-zero.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let robot = args.robot.load()?;
    let built = match args.engine {
        Engine::Reference => None,
        Engine::Generated => Some(args.robot.built()?),
    };
    let n = robot.dof();
    let stdin = std::io::stdin().lock();
    let mut stdout = std::io::stdout().lock();
    let mut failed = 0usize;
    for (i, line) in stdin.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = serde_json::from_str::<Query>(&line).map_err(|e| e.to_string()).and_then(|query| {
            for (name, v) in [("q", &query.q), ("qd", &query.qd), ("qdd", &query.qdd)] {
                if v.len() != n {
                    return Err(format!("`{name}` has {} entries, robot `{}` has {n} joints", v.len(), robot.name));
                }
            }
            Ok(match built {
                None => rnea(&robot, &query.q, &query.qd, &query.qdd).as_slice().to_vec(),
                Some(b) => {
                    let mut tau = vec![0.0; n];
                    b.inverse_dynamics(&query.q, &query.qd, &query.qdd, &mut tau).map_err(|e| e.to_string())?;
                    tau
                }
            })
        });
        match answer {
            Ok(tau) => writeln!(stdout, "{}", serde_json::json!({ "tau": tau }))?,
            Err(e) => {
                failed += 1;
                eprintln!("stdin:{}: {e}", i + 1);
            }
        }
    }
    stdout.flush()?;
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
