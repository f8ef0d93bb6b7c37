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
            Ok(rnea(&robot, &query.q, &query.qd, &query.qdd))
        });
        match answer {
            Ok(tau) => writeln!(stdout, "{}", serde_json::json!({ "tau": tau.as_slice() }))?,
            Err(e) => {
                failed += 1;
                eprintln!("stdin:{}: {e}", i + 1);
            }
        }
    }
    stdout.flush()?;
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
