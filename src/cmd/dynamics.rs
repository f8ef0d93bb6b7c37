//! `arcgen dynamics`: inverse dynamics as a JSON-lines filter, for scripts and cross-checks.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use arcgen::RobotArg;
use arcgen::robots::BuiltRobot;
use arcgen_controller::dynamics::rnea;
use arcgen_controller::model::Robot;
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

/// One line of input.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// What computes τ for the lines: the robot, and the generated kernel when asked for.
struct Solver<'a> {
    robot: &'a Robot,
    built: Option<&'static BuiltRobot>,
}

impl Solver<'_> {
    /// The answer to one line (without its end of line): `τ`, or why there is none.
    fn answer(&self, line: &[u8]) -> Result<Vec<f64>, String> {
        let line = std::str::from_utf8(line).map_err(|e| {
            format!("not UTF-8 (byte {} of the line is not part of a UTF-8 character)", e.valid_up_to() + 1)
        })?;
        self.solve(&parse_query(line)?)
    }

    /// `τ` for one query, checked: lengths, finite inputs, finite torques.
    fn solve(&self, query: &Query) -> Result<Vec<f64>, String> {
        let (robot, n) = (self.robot, self.robot.dof());
        for (name, v) in [("q", &query.q), ("qd", &query.qd), ("qdd", &query.qdd)] {
            if v.len() != n {
                return Err(format!("`{name}` has {} entries, robot `{}` has {n} joints", v.len(), robot.name));
            }
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(format!("`{name}[{i}]` is {x}, not a finite number"));
            }
        }
        let tau = match self.built {
            None => rnea(robot, &query.q, &query.qd, &query.qdd).as_slice().to_vec(),
            Some(b) => {
                let mut tau = vec![0.0; n];
                b.inverse_dynamics(&query.q, &query.qd, &query.qdd, &mut tau).map_err(|e| e.to_string())?;
                tau
            }
        };
        let bad: Vec<String> = tau
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.is_finite())
            .map(|(i, t)| format!("`tau[{i}]` (joint `{}`) is {t}", robot.links[i].joint_name))
            .collect();
        if !bad.is_empty() {
            return Err(format!("{}: τ is not finite for these inputs (they overflow f64)", bad.join(", ")));
        }
        Ok(tau)
    }
}

/// Parses one line as a query object. serde would also accept a JSON array for a struct (its
/// fields in order), which the documented format is not, so anything but an object is refused
/// before serde sees it.
fn parse_query(line: &str) -> Result<Query, String> {
    let kind = match line.trim_start().as_bytes().first() {
        Some(b'{') => None,
        Some(b'[') => Some("an array"),
        Some(b'"') => Some("a string"),
        Some(b't' | b'f') => Some("a boolean"),
        Some(b'n') => Some("null"),
        Some(b'-' | b'0'..=b'9') => Some("a number"),
        _ => Some("something else"),
    };
    if let Some(kind) = kind {
        return Err(format!("expected an object {{\"q\":[..],\"qd\":[..],\"qdd\":[..]}}, found {kind}"));
    }
    serde_json::from_str::<Query>(line).map_err(|e| e.to_string())
}

/// Reads one query per line and prints `{"tau":[..]}`; bad lines (not UTF-8, not a query
/// object, wrong lengths, non-finite numbers in or out) are reported on stderr with their
/// line number, skipped, and make the exit status non-zero.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let robot = args.robot.load()?;
    let built = match args.engine {
        Engine::Reference => None,
        Engine::Generated => Some(args.robot.built()?),
    };
    let solver = Solver { robot: &robot, built };
    let mut stdin = std::io::stdin().lock();
    let mut stdout = std::io::stdout().lock();
    let mut failed = 0usize;
    let mut line = Vec::new();
    for number in 1.. {
        line.clear();
        if stdin.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        let text = line.strip_suffix(b"\n").unwrap_or(&line);
        let text = text.strip_suffix(b"\r").unwrap_or(text);
        if text.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match solver.answer(text) {
            Ok(tau) => writeln!(stdout, "{}", serde_json::json!({ "tau": tau }))?,
            Err(e) => {
                failed += 1;
                eprintln!("stdin:{number}: {e}");
            }
        }
    }
    stdout.flush()?;
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

#[cfg(test)]
mod tests {
    use super::{Query, Solver};
    use arcgen_controller::model::Robot;

    fn planar() -> Robot {
        arcgen::robots::by_name("planar2").unwrap().robot().unwrap()
    }

    #[test]
    fn non_finite_inputs_are_named_by_vector_and_index() {
        // JSON has no NaN or infinity, so this is the check behind the parser, called directly.
        let robot = planar();
        let solver = Solver { robot: &robot, built: None };
        let good = solver.answer(br#"{"q":[0,0],"qd":[0,0],"qdd":[0,0]}"#);
        assert!(good.is_ok_and(|t| t.len() == 2));
        let e = solver.answer(br#"{"q":[0,0],"qd":[0,1e400],"qdd":[0,0]}"#).unwrap_err();
        assert!(e.contains("number out of range"), "{e}");
        let e = solver.answer(b"{\"q\":[0,0],\"qd\":[0,0],\"qdd\":[0,\xff]}").unwrap_err();
        assert!(e.starts_with("not UTF-8 (byte 32 "), "{e}");
        for (q, qd, qdd, message) in [
            (vec![f64::NAN, 0.0], vec![0.0; 2], vec![0.0; 2], "`q[0]` is NaN, not a finite number"),
            (vec![0.0; 2], vec![0.0, f64::INFINITY], vec![0.0; 2], "`qd[1]` is inf, not a finite number"),
            (vec![0.0; 2], vec![0.0; 2], vec![f64::NEG_INFINITY, 0.0], "`qdd[0]` is -inf, not a finite number"),
        ] {
            assert_eq!(solver.solve(&Query { q, qd, qdd }).unwrap_err(), message);
        }
    }
}
