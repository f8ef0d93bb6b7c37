//! `arcgen inspect`: the generated equations of a built-in robot, whole or one quantity.

use std::io::Write;
use std::process::ExitCode;

use arcgen::RobotArg;
use arcgen::equations::{Listing, Ops, count_ops};

/// Options of `arcgen inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// A quantity (`tau_3`, `f_2^7`, `F_4`, `v_2`, `wd_3`, `adot_2^7`, `X_1`, `s_4`) or one
    /// scalar (`v3_2`); prints it and everything it depends on, down to the inputs. Without
    /// it, the whole listing.
    quantity: Option<String>,
}

/// Prints the listing or one quantity's closure.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let built = args.robot.built()?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let Some(query) = args.quantity else {
        write!(out, "{}", built.equations)?;
        out.flush()?;
        return Ok(ExitCode::SUCCESS);
    };
    let listing = Listing::parse(built.equations);
    let roots = listing.find(&query).ok_or_else(|| {
        format!(
            "robot `{}` has no quantity or scalar `{query}`; quantities are qdr_k, qddr_k, s_k, X_k, v_k, w_k, wd_k, \
             e_k, f_k^i, adot_k^i, F_k, tau_k (k = 1..{}, i = 1..10), scalars are named as in the listing (v3_2)",
            built.name, built.dof
        )
    })?;
    let (statements, inputs) = listing.closure(&roots);
    let mut total = Ops::default();
    let mut last_section = None;
    for p in &statements {
        if last_section != Some(p.0) {
            let s = &listing.sections[p.0];
            writeln!(out, "\n// {}: {}", s.key, s.summary)?;
            last_section = Some(p.0);
        }
        let stmt = listing.statement(*p);
        let o = count_ops(stmt);
        total.mul += o.mul;
        total.add += o.add;
        total.neg += o.neg;
        total.trig += o.trig;
        writeln!(out, "{stmt}")?;
    }
    writeln!(out, "\n// inputs: {}", inputs.into_iter().collect::<Vec<_>>().join(", "))?;
    writeln!(
        out,
        "// {} statements: {} mul, {} add, {} neg, {} sin/cos (shared sub-expressions counted once)",
        statements.len(),
        total.mul,
        total.add,
        total.neg,
        total.trig
    )?;
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}
