//! `arcgen bench`: the generated kernel against the numeric reference, timed in one process.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use arcgen::RobotArg;
use arcgen_controller::law::{LawInput, LawOutput, slotine_li};
use arcgen_controller::sample::{law_input, rng};

/// Options of `arcgen bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Median nanoseconds per call of `f`, over 31 samples of about 2 ms each.
pub fn median_ns(mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut calls = 0u64;
    while start.elapsed().as_micros() < 20_000 || calls < 10 {
        f();
        calls += 1;
    }
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    let iters = ((2e-3 / per_call) as u64).max(1);
    let mut samples: Vec<f64> = (0..31)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            t.elapsed().as_secs_f64() * 1e9 / iters as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Times both implementations on the same 64 random inputs and prints the figures.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let built = args.robot.built()?;
    let robot = built.robot()?;
    let mut r = rng(1);
    let inputs: Vec<LawInput> = (0..64).map(|_| law_input(&mut r, &robot)).collect();
    let mut out = LawOutput::zeros(robot.dof());
    let mut i = 0;
    let generated_ns = median_ns(|| {
        i = (i + 1) % inputs.len();
        built.step(black_box(&inputs[i]), &mut out).expect("buffers sized for the robot");
        black_box(&out);
    });
    let reference_ns = median_ns(|| {
        i = (i + 1) % inputs.len();
        black_box(slotine_li(&robot, black_box(&inputs[i])));
    });
    let ops_generated = built.ops[0] + built.ops[1];
    let ops_naive = built.naive_ops[0] + built.naive_ops[1];
    let ratio = reference_ns / generated_ns;
    if args.json {
        let v = serde_json::json!({
            "robot": built.name,
            "generated_ns": generated_ns,
            "reference_ns": reference_ns,
            "ratio": ratio,
            "ops_generated": ops_generated,
            "ops_naive": ops_naive,
        });
        println!("{v}");
    } else {
        println!("robot {}: one cycle of the adaptive law", built.name);
        println!("  generated kernel  {generated_ns:>10.1} ns   {ops_generated:>6} mul+add");
        println!("  reference (naive) {reference_ns:>10.1} ns   {ops_naive:>6} mul+add (dense 6×6 formulation)");
        println!("  speed-up {ratio:.1}×, {:.1}× fewer operations", ops_naive as f64 / ops_generated as f64);
    }
    Ok(ExitCode::SUCCESS)
}
