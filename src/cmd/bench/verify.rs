//! `arcgen bench --verify`: every executor configuration the benchmark knows, run against the
//! fused kernel bit for bit over a long stream of changing inputs (those with resident
//! estimates against the serial controller's cycle: plain kernel, update rule, plain kernel).
//!
//! Owns the input stream and the per-configuration report; the configurations are the
//! benchmark's ([`Setup`]), the executor is the controller's.

use std::error::Error;
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use arcgen::robots::BuiltRobot;
use arcgen_controller::control::{Adaptation, Remedy, Tick};
use arcgen_controller::executor::{Config, Executor, Pin, Wait};
use arcgen_controller::law::{InputBlock, LawInput, LawOutput};
use arcgen_controller::model::Robot;
use arcgen_controller::sample::{Rng, law_input, rng};
use serde::Serialize;

use super::Setup;

/// Cycles in a run of one kind of input: runs alternate between fresh random inputs and a
/// control stream, as in `tests/executor.rs`.
const RUN: u64 = 50;

/// The inputs every configuration sees, cycle by cycle, the same for each (same seed): runs of
/// [`RUN`] cycles alternate between inputs that change everywhere ([`law_input`]) and a control
/// stream whose gains `Λ, K_d` and adaptation rates `P` hold still while the state, trajectory
/// and estimates change (the arena then keeps those slots from earlier cycles).
struct Stream<'a> {
    robot: &'a Robot,
    rng: Rng,
    fixed: LawInput,
    cycle: u64,
}

impl<'a> Stream<'a> {
    fn new(robot: &'a Robot) -> Stream<'a> {
        let mut rng = rng(11);
        let fixed = law_input(&mut rng, robot);
        Stream { robot, rng, fixed, cycle: 0 }
    }

    /// The next cycle's input.
    fn next_input(&mut self) -> LawInput {
        let mut input = law_input(&mut self.rng, self.robot);
        if (self.cycle / RUN) % 2 == 1 {
            for b in [InputBlock::Lambda, InputBlock::Kd, InputBlock::P] {
                input.get_mut(b).copy_from_slice(self.fixed.get(b));
            }
        }
        self.cycle += 1;
        input
    }
}

/// One configuration's outcome.
#[derive(Serialize)]
struct Verified {
    name: String,
    /// The wait policy (`-` for one worker, which never waits).
    wait: String,
    threads: usize,
    cycles: u64,
    /// Cycles whose output differs from the fused kernel's in any bit.
    mismatches: u64,
    /// The first such cycle (counting from 0).
    first_mismatch: Option<u64>,
    seconds: f64,
}

/// Runs `setup` under `wait` for `cycles` cycles and compares every output with the kernel's.
fn check(
    built: &'static BuiltRobot,
    robot: &Robot,
    setup: &Setup,
    wait: Wait,
    cycles: u64,
) -> Result<Verified, Box<dyn Error>> {
    let started = Instant::now();
    let config = Config { wait, pin: Pin::All, deadline: None };
    let (mut want, mut got) = (LawOutput::zeros(robot.dof()), LawOutput::zeros(robot.dof()));
    let mut stream = Stream::new(robot);
    let (mut mismatches, mut first_mismatch) = (0, None);
    let mut record = |c: u64, same: bool| {
        if !same {
            mismatches += 1;
            first_mismatch.get_or_insert(c);
        }
    };
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits());
    let threads = if setup.resident {
        // Against the serial controller's cycle (`step_updating`: `ȧ`, the rule, the torque
        // with the updated estimates); torques and estimates compared every cycle.
        let mut a = stream.fixed.get(InputBlock::AHat).to_vec();
        let rule = Adaptation::new(Remedy::None, a.len())?;
        let mut ex = Executor::with_estimates(setup.graph, &setup.schedule, config, rule.clone(), &a)?;
        let mut rate = vec![0.0; a.len()];
        for c in 0..cycles {
            let mut input = stream.next_input();
            let tick = Tick { dt: 1e-3, integrate: c > 0, adapt: true };
            input.get_mut(InputBlock::AHat).copy_from_slice(&a);
            built
                .step_updating(&mut input, &mut want, &mut |a_dot, est| rule.update(tick, 0, est, &mut rate, a_dot))?;
            a.copy_from_slice(input.get(InputBlock::AHat));
            ex.step_adapting(&input, tick, &mut got)?;
            record(c, same(got.tau(), want.tau()) && same(&ex.estimates()?, &a));
        }
        ex.threads()
    } else {
        let mut ex = Executor::new(setup.graph, &setup.schedule, config)?;
        for c in 0..cycles {
            let input = stream.next_input();
            built.step(&input, &mut want)?;
            ex.step(&input, &mut got)?;
            record(c, same(got.as_slice(), want.as_slice()));
        }
        ex.threads()
    };
    Ok(Verified {
        name: setup.name.clone(),
        wait: if threads > 1 { wait.to_string() } else { "-".into() },
        threads,
        cycles,
        mismatches,
        first_mismatch,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Checks every configuration: each setup (preset, worker count, schedule) under every wait
/// policy (once for a single worker, which never waits); prints a line per configuration as
/// it finishes, then the verdict (or one JSON object); fails if any output differed.
pub(super) fn run(
    out: &mut impl Write,
    built: &'static BuiltRobot,
    setups: &[Setup],
    cycles: u64,
    spins: u32,
    json: bool,
) -> Result<ExitCode, Box<dyn Error>> {
    let robot = built.robot()?;
    let started = Instant::now();
    let waits = [Wait::Spin, Wait::SpinThenYield { spins }, Wait::SpinThenPark { spins }];
    let runs: Vec<(&Setup, Wait)> = setups
        .iter()
        .flat_map(|s| {
            let waits: &[Wait] = if s.workers > 1 { &waits } else { &waits[1..2] };
            waits.iter().map(move |&w| (s, w))
        })
        .collect();
    if !json {
        writeln!(
            out,
            "verify {}: {} configurations against the fused kernel, bit for bit, {cycles} cycles each \
             (inputs alternate every {RUN} cycles between fresh random ones and a control stream with fixed gains)",
            built.name,
            runs.len()
        )?;
        writeln!(
            out,
            "  {:<24} {:<22} {:>3} {:>10} {:>12} {:>9}",
            "configuration", "wait", "thr", "mismatches", "first", "seconds"
        )?;
    }
    let mut verified = Vec::new();
    for (setup, wait) in runs {
        let v = check(built, &robot, setup, wait, cycles)?;
        if !json {
            let first = v.first_mismatch.map_or_else(|| "-".to_string(), |c| c.to_string());
            writeln!(
                out,
                "  {:<24} {:<22} {:>3} {:>10} {:>12} {:>9.1}",
                v.name, v.wait, v.threads, v.mismatches, first, v.seconds
            )?;
            out.flush()?;
        }
        verified.push(v);
    }
    let failed = verified.iter().filter(|v| v.mismatches > 0).count();
    let mismatches: u64 = verified.iter().map(|v| v.mismatches).sum();
    let seconds = started.elapsed().as_secs_f64();
    if json {
        let v = serde_json::json!({
            "robot": built.name,
            "cycles": cycles,
            "configurations": verified.len(),
            "mismatches": mismatches,
            "wall_seconds": seconds,
            "configs": verified,
        });
        writeln!(out, "{v}")?;
    } else if failed == 0 {
        writeln!(
            out,
            "all {} configurations are bit for bit the fused kernel (with resident estimates: the serial controller's cycle): {} cycles checked in {seconds:.1} s",
            verified.len(),
            cycles * verified.len() as u64
        )?;
    } else {
        writeln!(
            out,
            "MISMATCH: {failed} of {} configurations differ from the fused kernel ({mismatches} cycles in all), {seconds:.1} s",
            verified.len()
        )?;
    }
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
