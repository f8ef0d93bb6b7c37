//! `arcgen bench`: the generated kernel against the numeric reference, then the per-cycle
//! latency of every executor configuration next to what the cost model predicted, the
//! automatic choice (`--auto`) and the scale-up over the built-in arms (`--scale`).
//!
//! Owns the benchmark's configurations, tables and JSON; the measuring primitives, the
//! executor and the schedulers live in the controller and are only used here.

mod verify;

use std::cell::{Ref, RefCell};
use std::error::Error;
use std::hint::black_box;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use arcgen::RobotArg;
use arcgen::robots::GeneratedKernel;
use arcgen::robots::{BUILT, BuiltRobot};
use arcgen_controller::control::{Adaptation, AdaptiveController, Controller, Desired, Remedy, Tick};
use arcgen_controller::executor::{
    Calibration, Config, CopyCosts, CycleProfile, DeadlineMonitor, Executor, ExecutorError, LatencyStats, Machine, Pin,
    Prediction, TaskIo, Wait, median, pin_current_thread, predicted_breakdown_with, task_io,
};
use arcgen_controller::law::{InputBlock, LawInput, LawOutput, slotine_li};
use arcgen_controller::sample::{control_stream, rng};
use arcgen_controller::schedule::{Budget, CommModel, Schedule, TaskGraph, cp_misf, df_ihs, from_lists, serial};
use arcgen_controller::simulate::Gains;
use arcgen_controller::taskgraph::GeneratedGraph;
use serde::Serialize;

/// How workers wait, on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum WaitArg {
    /// Pure spinning (dedicated cores).
    Spin,
    /// Spin, then yield the core.
    Yield,
    /// Spin, then park between cycles.
    Park,
}

/// Options of `arcgen bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in robot.
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Cycles per configuration: timed (at most 10 000 000: every sample is kept for the
    /// percentiles), or checked bit for bit with `--verify` (at most 10^10).
    #[arg(long, default_value_t = 100_000, value_parser = parse_cycles, allow_negative_numbers = true)]
    cycles: u64,
    /// Calibration file from `arcgen calibrate` (task times and hand-off cost); measured now if absent.
    #[arg(long)]
    costs: Option<PathBuf>,
    /// Largest number of workers tried, 1 to 16 (default: the machine's cores, at least 2, at most 4).
    #[arg(long, value_parser = parse_workers, allow_negative_numbers = true)]
    max_workers: Option<usize>,
    /// Pick the fastest configuration for this machine, and say why.
    #[arg(long)]
    auto: bool,
    /// Also measure the speed-up of M = 2 over the fused kernel for every built-in robot, by joints.
    #[arg(long)]
    scale: bool,
    /// Instead of timing: run every configuration (each preset, schedule, worker count and
    /// wait policy) for `--cycles` cycles of changing inputs and compare every output with the
    /// fused kernel's, bit for bit; the exit status is non-zero if any differs.
    #[arg(long, conflicts_with_all = ["auto", "scale"])]
    verify: bool,
    /// After the timed rounds, run every executor configuration once more with its workers
    /// timing each task, and print where each worker's cycle goes next to the model's account.
    #[arg(long, conflicts_with = "verify")]
    profile: bool,
    /// How workers wait.
    #[arg(long, value_enum, default_value = "yield")]
    wait: WaitArg,
    /// Spin rounds before yielding or parking (default 4096; not with `--wait spin`, which
    /// never stops spinning).
    #[arg(long, value_parser = parse_spins, allow_negative_numbers = true)]
    spins: Option<u32>,
    /// Control period of the deadline count, microseconds (1 to 60 000 000).
    #[arg(long, default_value_t = 1000, value_parser = parse_period, allow_negative_numbers = true)]
    period_us: u64,
    /// DF/IHS search budget per schedule, in nodes (0: the CP/MISF schedule, no search).
    #[arg(long, default_value_t = 200_000, value_parser = parse_budget, allow_negative_numbers = true)]
    budget: u64,
}

/// The most cycles timed per configuration: each sample is kept (8 bytes) for the percentiles.
const MAX_TIMED_CYCLES: u64 = 10_000_000;
/// The most cycles checked per configuration by `--verify` (it keeps nothing per cycle).
const MAX_VERIFIED_CYCLES: u64 = 10_000_000_000;
/// The most workers `--max-workers` allows: the generated graphs have a few dozen tasks.
const MAX_WORKERS: usize = 16;
/// Spin rounds before yielding or parking when `--spins` is not given.
const DEFAULT_SPINS: u32 = 4096;

fn parse_cycles(s: &str) -> Result<u64, String> {
    super::whole_in(s, 1, MAX_VERIFIED_CYCLES)
}

fn parse_workers(s: &str) -> Result<usize, String> {
    super::whole_in(s, 1, MAX_WORKERS as u64).map(|m| m as usize)
}

fn parse_spins(s: &str) -> Result<u32, String> {
    super::whole_in(s, 0, u64::from(u32::MAX)).map(|n| n as u32)
}

fn parse_period(s: &str) -> Result<u64, String> {
    super::whole_in(s, 1, 60_000_000)
}

fn parse_budget(s: &str) -> Result<u64, String> {
    super::whole_in(s, 0, u64::MAX)
}

/// Median nanoseconds per call of `f` and of `g`, over 31 rounds that time each for about
/// 2 ms in turn after 100 ms of warm-up each: interleaving gives both the same clock
/// frequency and background load, where timing one after the other once favoured the second.
fn median_ns_pair(mut f: impl FnMut(), mut g: impl FnMut()) -> (f64, f64) {
    fn iters_for_2ms(f: &mut impl FnMut()) -> u64 {
        let start = Instant::now();
        let mut calls = 0u64;
        while start.elapsed().as_millis() < 100 || calls < 10 {
            f();
            calls += 1;
        }
        ((2e-3 / (start.elapsed().as_secs_f64() / calls as f64)) as u64).max(1)
    }
    fn sample(f: &mut impl FnMut(), iters: u64) -> f64 {
        let t = Instant::now();
        for _ in 0..iters {
            f();
        }
        t.elapsed().as_secs_f64() * 1e9 / iters as f64
    }
    let (fi, gi) = (iters_for_2ms(&mut f), iters_for_2ms(&mut g));
    let (mut fs, mut gs): (Vec<f64>, Vec<f64>) = (0..31).map(|_| (sample(&mut f, fi), sample(&mut g, gi))).unzip();
    (median(&mut fs), median(&mut gs))
}

/// The kernel's builds, timed in interleaved pairs.
#[derive(Serialize)]
struct Variants {
    /// Whether `step` runs the fused (AVX2 + FMA) build on this CPU.
    fma: bool,
    /// `step`, ns per cycle.
    step_ns: f64,
    /// `step_plain` (plain arithmetic, what `step` is without FMA), ns per cycle.
    plain_ns: f64,
    /// `step4`, ns per state (a call computes four).
    batch4_ns_per_state: f64,
}

/// Times `step` against `step_plain`, then against `step4` (per state).
fn variants(built: &BuiltRobot, inputs: &[LawInput]) -> Variants {
    let layout = arcgen_controller::law::Layout { n: built.dof };
    let batches: Vec<Vec<[f64; 4]>> = inputs
        .chunks_exact(4)
        .map(|four| (0..layout.input_len()).map(|i| std::array::from_fn(|j| four[j].as_slice()[i])).collect())
        .collect();
    let mut out = LawOutput::zeros(built.dof);
    let mut out4 = vec![[0.0; 4]; layout.output_len()];
    let (mut i, mut j) = (0, 0);
    let mut step = || {
        i = (i + 1) % inputs.len();
        built.step(black_box(&inputs[i]), &mut out).expect("buffers sized for the robot");
        black_box(&out);
    };
    let mut plain_out = LawOutput::zeros(built.dof);
    let (step_ns, plain_ns) = median_ns_pair(&mut step, || {
        j = (j + 1) % inputs.len();
        built.step_plain(black_box(&inputs[j]), &mut plain_out).expect("buffers sized for the robot");
        black_box(&plain_out);
    });
    let mut k = 0;
    let (_, batch_ns) = median_ns_pair(
        || {
            k = (k + 1) % inputs.len();
            built.step(black_box(&inputs[k]), &mut plain_out).expect("buffers sized for the robot");
        },
        || {
            j = (j + 1) % batches.len();
            built.step4(black_box(&batches[j]), &mut out4).expect("buffers sized for the robot");
            black_box(&out4);
        },
    );
    Variants { fma: arcgen_controller::lane::has_fma(), step_ns, plain_ns, batch4_ns_per_state: batch_ns / 4.0 }
}

/// One configuration to measure: a schedule of a preset on some workers.
struct Setup {
    name: String,
    graph: &'static GeneratedGraph,
    workers: usize,
    comm: &'static str,
    schedule: Schedule,
    /// The scheduler's own length for it, ns (without communication when oblivious).
    schedule_ns: f64,
    /// The executor's cost model under the measured communication, worker by worker, ps
    /// (scatter/gather apart: see [`Setup::predicted_ns`]).
    prediction: Prediction,
    /// The calibration's scatter and gather time, ns.
    io_ns: f64,
    /// What each task exchanges with the caller ([`task_io`]; without `â` and `ȧ` when
    /// resident), as the model charges it: found once, by running the tasks.
    io: Vec<TaskIo>,
    /// Whether the estimates stay on their owners ([`Executor::with_estimates`]): the cycle
    /// then integrates them too (`step_adapting`), and neither `â` nor `ȧ` crosses cores.
    resident: bool,
    /// For a whole-link split on two workers, its kind (`split`, `resident split`): of each
    /// kind the benchmark keeps the split it measures fastest ([`Bench::sweep`]), `--verify`
    /// the one the model predicts fastest ([`model_choices`]).
    group: Option<&'static str>,
}

impl Setup {
    /// The model's cycle with the calibration's scatter/gather time added, ns.
    fn predicted_ns(&self) -> f64 {
        self.io_ns + self.prediction.cycle as f64 / 1000.0
    }

    /// The executor's model of this configuration's schedule on the task times and hand-off
    /// cost of `cal` (another calibration than the one it was scheduled with): the cycle with
    /// `cal`'s scatter/gather time added, ns, and the account.
    fn model(&self, cal: &Calibration) -> Result<(f64, Prediction), Box<dyn Error>> {
        let (costs, io_ns) = preset_costs(cal, self.graph, self.resident)?;
        let tg = self.graph.task_graph_with(|i| costs[i])?;
        let slowdown = cal.worker_slowdowns(self.workers);
        let (comm, copies) = (cal.comm_model_ps(), cal.copy_costs_ps());
        let prediction = predicted_breakdown_with(&tg, &self.schedule, &comm, copies, &self.io, &slowdown)
            .ok_or("the schedule deadlocks")?;
        Ok((io_ns + prediction.cycle as f64 / 1000.0, prediction))
    }
}

/// A preset's task costs (ps) and scatter/gather time (ns) in `cal`, for an executor with
/// resident estimates or without: with them, the host tasks run the update and the caller
/// moves neither `â` nor `ȧ` (a calibration from before stop 26 has neither figure and
/// gives the plain ones).
fn preset_costs(cal: &Calibration, graph: &GeneratedGraph, resident: bool) -> Result<(Vec<u64>, f64), Box<dyn Error>> {
    let preset = cal.preset(graph)?;
    Ok(match resident {
        true => (cal.resident_task_costs_ps(graph)?, preset.resident_io_ns.unwrap_or(preset.io_ns)),
        false => (cal.task_costs_ps(graph)?, preset.io_ns),
    })
}

/// What [`Bench::measure`] found: the kernel's row, then one per configuration; the serial
/// controller; the calibration taken at the start of each round, which the predictions use.
struct Rounds {
    rows: Vec<Measured>,
    controller: LatencyStats,
    calibrations: Vec<Calibration>,
}

/// A round's calibration as the JSON reports it: what the one-worker predictions add up to.
#[derive(Serialize)]
struct RoundCalibration {
    kernel_ns: Option<f64>,
    /// The kernel on each worker's core, worker 0's first (`Calibration::core_kernel_ns`).
    core_kernel_ns: Vec<f64>,
    handoff_ns: f64,
    per_scalar_ns: f64,
    /// The caller's copies into and out of a helper's lines, per scalar (`Handoff::copy_in_ns`),
    /// and each helper's first scalar (`Handoff::copy_in_first_ns`).
    copy_in_ns: Option<f64>,
    copy_out_ns: Option<f64>,
    copy_in_first_ns: Option<f64>,
    copy_out_first_ns: Option<f64>,
    presets: Vec<RoundPreset>,
}

#[derive(Serialize)]
struct RoundPreset {
    preset: String,
    serial_cycle_ns: f64,
    io_ns: f64,
}

impl RoundCalibration {
    fn new(cal: &Calibration) -> RoundCalibration {
        RoundCalibration {
            kernel_ns: cal.kernel_ns,
            core_kernel_ns: cal.core_kernel_ns.clone(),
            handoff_ns: cal.handoff.latency_ns,
            per_scalar_ns: cal.handoff.per_scalar_ns,
            copy_in_ns: cal.handoff.copy_in_ns,
            copy_out_ns: cal.handoff.copy_out_ns,
            copy_in_first_ns: cal.handoff.copy_in_first_ns,
            copy_out_first_ns: cal.handoff.copy_out_first_ns,
            presets: cal
                .presets
                .iter()
                .map(|p| RoundPreset { preset: p.preset.clone(), serial_cycle_ns: p.serial_cycle_ns, io_ns: p.io_ns })
                .collect(),
        }
    }
}

/// One measured configuration, as printed and in the JSON.
#[derive(Serialize)]
struct Measured {
    name: String,
    kind: &'static str,
    preset: Option<&'static str>,
    workers: usize,
    comm: Option<&'static str>,
    threads: usize,
    handoffs: usize,
    pinned: Vec<Option<usize>>,
    schedule_ns: Option<f64>,
    predicted_ns: Option<f64>,
    latency: LatencyStats,
    deadline_misses: u64,
    /// Kernel median over this median (both pooled over the interleaved rounds): above 1 is
    /// faster than the fused kernel.
    speedup: f64,
    /// The lowest and highest of the per-round speed-ups.
    speedup_range: [f64; 2],
    /// With `--profile`: where the cycle goes, measured and in the model.
    profile: Option<ProfileRow>,
}

/// Rounds of [`Bench::sweep`].
const SWEEP_ROUNDS: usize = 5;

/// What [`Bench::sweep`] found for one group of splits.
#[derive(Serialize)]
struct Sweep {
    preset: &'static str,
    group: &'static str,
    /// Cycles each split was timed for, over all rounds.
    cycles: usize,
    /// The split kept: the lowest best round.
    chosen: String,
    /// The split the model predicts fastest.
    model: String,
    candidates: Vec<Candidate>,
}

/// One split of a [`Sweep`].
#[derive(Serialize)]
struct Candidate {
    name: String,
    /// The lowest of its rounds' medians.
    best_round_ns: f64,
    /// The executor's model, unscaled.
    predicted_ns: f64,
}

/// A configuration's profiled pass next to the model's account of the same cycle.
#[derive(Serialize)]
struct ProfileRow {
    measured: CycleProfile,
    predicted: PredictedProfile,
}

/// The model's account of a cycle ([`Prediction`]), ns, on the task times measured just before
/// the profiled passes.
#[derive(Serialize)]
struct PredictedProfile {
    /// Scatter and gather together: the calibration's time for them, and the caller's writes
    /// of the inputs helpers read ([`Prediction::inputs`]).
    io_ns: f64,
    join_ns: f64,
    /// The caller's pull of the helpers' outputs.
    outputs_ns: f64,
    workers: Vec<PredictedWorker>,
}

#[derive(Serialize)]
struct PredictedWorker {
    start_ns: f64,
    run_ns: f64,
    wait_ns: f64,
}

impl PredictedProfile {
    /// The account `p` of a cycle whose scatter and gather take `io_ns`.
    fn new(p: &Prediction, io_ns: f64) -> PredictedProfile {
        let ns = |ps: u64| ps as f64 / 1000.0;
        PredictedProfile {
            io_ns: io_ns + ns(p.inputs),
            join_ns: ns(p.join),
            outputs_ns: ns(p.outputs),
            workers: p
                .workers
                .iter()
                // A helper's start from the cycle's publication, as the profile times it: the
                // model's cycle starts with the caller's writes of the helpers' inputs.
                .map(|w| PredictedWorker {
                    start_ns: ns(w.start.saturating_sub(p.inputs)),
                    run_ns: ns(w.run),
                    wait_ns: ns(w.wait),
                })
                .collect(),
        }
    }
}

/// Rounds the configurations are timed in. Each round times the kernel, every configuration
/// and the serial controller once, for a share of the cycles, so that all of them meet the
/// same spells of a noisy machine (on this 2-vCPU VM the kernel alone varies by 1.5× from one
/// minute to the next); the samples are pooled.
const ROUNDS: usize = 5;

/// One configuration's timed cycles, pooled over the rounds.
#[derive(Default)]
struct Pool {
    samples: Vec<u64>,
    /// Each round's median, ns.
    round_medians: Vec<f64>,
    misses: u64,
}

impl Pool {
    /// Times one round with `time` (which appends its samples and records misses in the
    /// monitor it is given).
    fn round<T>(
        &mut self,
        period: Duration,
        time: impl FnOnce(&mut Vec<u64>, &mut DeadlineMonitor) -> Result<T, Box<dyn Error>>,
    ) -> Result<T, Box<dyn Error>> {
        let (start, mut monitor) = (self.samples.len(), DeadlineMonitor::new(period));
        let facts = time(&mut self.samples, &mut monitor)?;
        let mut round: Vec<f64> = self.samples[start..].iter().map(|&s| s as f64).collect();
        self.round_medians.push(median(&mut round));
        self.misses += monitor.missed();
        Ok(facts)
    }

    fn stats(&mut self) -> LatencyStats {
        LatencyStats::from_ns(&mut self.samples).expect("every round times a cycle")
    }

    /// The lowest and highest per-round ratio of `kernel`'s median over this one's.
    fn speedup_range(&self, kernel: &Pool) -> [f64; 2] {
        let ratios = kernel.round_medians.iter().zip(&self.round_medians).map(|(k, c)| k / c);
        ratios.fold([f64::MAX, f64::MIN], |[lo, hi], r| [lo.min(r), hi.max(r)])
    }
}

/// The control loop's input buffer. Before each timed cycle, untimed, the next input of the
/// stream is written into it, and the cycle reads it there, as a control loop writes its
/// measurements into the one buffer its controller reads. (Cycles that each read their own
/// element of the stream, 64 inputs of 27 doubles a joint, found a 48-joint arm's 660 KB of
/// inputs outside the L2 cache: every cycle fetched its input from L3.)
struct Stream<'a> {
    inputs: &'a [LawInput],
    buffer: RefCell<LawInput>,
}

impl<'a> Stream<'a> {
    fn new(inputs: &'a [LawInput]) -> Stream<'a> {
        Stream { inputs, buffer: RefCell::new(inputs[0].clone()) }
    }

    /// Writes input `i` of the stream (cyclically) into the buffer.
    fn load(&self, i: usize) {
        self.buffer.borrow_mut().as_mut_slice().copy_from_slice(self.inputs[i % self.inputs.len()].as_slice());
    }

    /// The buffer, as the cycle reads it.
    fn input(&self) -> Ref<'_, LawInput> {
        self.buffer.borrow()
    }
}

/// What the executor part of the benchmark shares between configurations.
struct Bench<'a> {
    built: &'static BuiltRobot,
    inputs: &'a [LawInput],
    cycles: usize,
    wait: Wait,
    period: Duration,
    /// Whether every configuration gets a profiled pass after the timed rounds.
    profile: bool,
    /// The median cost of the two clock reads every timed sample includes, ns: added to the
    /// model's predictions, which are of the cycle alone, where they stand next to samples.
    clock_ns: f64,
}

/// An executor's shape, as measured.
struct Shape {
    threads: usize,
    handoffs: usize,
    pinned: Vec<Option<usize>>,
}

impl Bench<'_> {
    /// Cycles per round.
    fn round_cycles(&self) -> usize {
        (self.cycles / ROUNDS).max(1)
    }

    fn warmup(&self) -> usize {
        (self.round_cycles() / 10).clamp(100, 10_000)
    }

    /// The kernel, every configuration of `setups` and the serial controller, timed cycle by
    /// cycle in [`ROUNDS`] interleaved rounds: the kernel's row first, then one row per setup,
    /// and the controller's latencies. Each round starts by calibrating again (a few
    /// milliseconds), and each configuration's prediction is the median over the rounds of the
    /// model on that round's task times and hand-off cost: the predictions then meet the same
    /// spells of the machine as the timings, which a single calibration, taken a minute
    /// earlier on a vCPU that changes speed by up to 2×, does not.
    fn measure(&self, setups: &[Setup]) -> Result<Rounds, Box<dyn Error>> {
        let (mut kernel, mut controller) = (Pool::default(), Pool::default());
        let mut pools: Vec<Pool> = setups.iter().map(|_| Pool::default()).collect();
        let (mut shapes, mut calibrations) = (Vec::new(), Vec::with_capacity(ROUNDS));
        for round in 0..ROUNDS {
            calibrations.push(self.built.calibrate(self.built.graphs, &self.inputs[0]));
            kernel.round(self.period, |samples, monitor| self.kernel(samples, monitor))?;
            for (setup, pool) in setups.iter().zip(&mut pools) {
                let shape = pool.round(self.period, |samples, monitor| {
                    self.executor(setup, self.round_cycles(), samples, monitor)
                })?;
                if round == 0 {
                    shapes.push(shape);
                }
            }
            controller.round(self.period, |samples, _| self.controller(samples))?;
        }
        let mut profiles = Vec::with_capacity(setups.len());
        if self.profile {
            // The model's account on task times of the same minute as the profiled passes.
            let cal = self.built.calibrate(self.built.graphs, &self.inputs[0]);
            for setup in setups {
                let (_, prediction) = setup.model(&cal)?;
                let predicted = PredictedProfile::new(&prediction, preset_costs(&cal, setup.graph, setup.resident)?.1);
                profiles.push(Some(ProfileRow { measured: self.profiled(setup)?, predicted }));
            }
        } else {
            profiles.resize_with(setups.len(), || None);
        }
        let k = kernel.stats();
        let mut rows = vec![Measured {
            name: "kernel".into(),
            kind: "kernel",
            preset: None,
            workers: 1,
            comm: None,
            threads: 1,
            handoffs: 0,
            pinned: vec![],
            schedule_ns: None,
            predicted_ns: None,
            latency: k,
            deadline_misses: kernel.misses,
            speedup: 1.0,
            speedup_range: [1.0, 1.0],
            profile: None,
        }];
        for (((setup, mut pool), shape), profile) in setups.iter().zip(pools).zip(shapes).zip(profiles) {
            let latency = pool.stats();
            let mut predicted =
                calibrations.iter().map(|cal| Ok(setup.model(cal)?.0)).collect::<Result<Vec<f64>, Box<dyn Error>>>()?;
            rows.push(Measured {
                name: setup.name.clone(),
                kind: if setup.resident { "resident" } else { "executor" },
                preset: Some(setup.graph.preset),
                workers: setup.workers,
                comm: Some(setup.comm),
                threads: shape.threads,
                handoffs: shape.handoffs,
                pinned: shape.pinned,
                schedule_ns: Some(setup.schedule_ns),
                predicted_ns: Some(median(&mut predicted) + self.clock_ns),
                speedup: k.median_ns / latency.median_ns,
                speedup_range: pool.speedup_range(&kernel),
                latency,
                deadline_misses: pool.misses,
                profile,
            });
        }
        Ok(Rounds { rows, controller: controller.stats(), calibrations })
    }

    /// One round of the fused kernel.
    fn kernel(&self, samples: &mut Vec<u64>, monitor: &mut DeadlineMonitor) -> Result<(), Box<dyn Error>> {
        let mut out = LawOutput::zeros(self.built.dof);
        let stream = Stream::new(self.inputs);
        let cycle = |_| self.built.step(black_box(&stream.input()), &mut out);
        let (warmup, cycles) = (self.warmup(), self.round_cycles());
        Ok(LatencyStats::sample_prepared(warmup, cycles, Some(monitor), samples, |i| stream.load(i), cycle)?)
    }

    /// One round of [`AdaptiveController`] on the fused kernel (what the CLI, C and Python run
    /// serially: one pass of the kernel with the update between `ȧ` and the force sums), on
    /// the same inputs: the figure a resident configuration's whole cycle compares with.
    fn controller(&self, samples: &mut Vec<u64>) -> Result<(), Box<dyn Error>> {
        use InputBlock::*;
        let first = &self.inputs[0];
        let gains = Gains {
            lambda: first.get(Lambda).to_vec(),
            kd: first.get(Kd).to_vec(),
            p: first.get(P).to_vec(),
            ..Gains::default()
        };
        let mut c = AdaptiveController::new(GeneratedKernel(self.built), &gains, first.get(AHat), Remedy::None)?;
        // The desired motion too is written into one buffer the controller reads.
        let stream = Stream::new(self.inputs);
        let desired = RefCell::new(Desired {
            q: first.get(QDes).to_vec(),
            qd: first.get(QdDes).to_vec(),
            qdd: first.get(QddDes).to_vec(),
        });
        let prepare = |i| {
            stream.load(i);
            let (input, mut d) = (stream.input(), desired.borrow_mut());
            d.q.copy_from_slice(input.get(QDes));
            d.qd.copy_from_slice(input.get(QdDes));
            d.qdd.copy_from_slice(input.get(QddDes));
        };
        let cycle = |_| {
            let input = stream.input();
            let input = black_box(&*input);
            c.step(input.get(Q), input.get(Qd), &desired.borrow(), 1e-3).map(|_| ())
        };
        Ok(LatencyStats::sample_prepared(self.warmup(), self.round_cycles(), None, samples, prepare, cycle)?)
    }

    /// One round of an executor configuration, on an executor built for the round (and
    /// dropped after it: no idle helper spins beside the next configuration's).
    fn executor(
        &self,
        setup: &Setup,
        cycles: usize,
        samples: &mut Vec<u64>,
        monitor: &mut DeadlineMonitor,
    ) -> Result<Shape, Box<dyn Error>> {
        let mut ex = self.build(setup)?;
        let mut out = LawOutput::zeros(self.built.dof);
        let stream = Stream::new(self.inputs);
        let cycle = |_| self.cycle(&mut ex, setup, &stream.input(), &mut out);
        LatencyStats::sample_prepared(self.warmup(), cycles, Some(monitor), samples, |i| stream.load(i), cycle)?;
        Ok(Shape { threads: ex.threads(), handoffs: ex.handoffs(), pinned: ex.pinned().to_vec() })
    }

    /// Times every split of each group of `setups` ([`Setup::group`]) in [`SWEEP_ROUNDS`]
    /// interleaved rounds of a quarter round's cycles each, and keeps of each group only the
    /// split whose best round has the lowest median: the model's task times are a
    /// calibration's, and its choice can be off by a segment (README, "Where the cycle
    /// goes"). The best round, because a spell of this VM's slow state can take several
    /// rounds of one split, not all of them. What it found comes back with the setups, for
    /// groups of more than one split.
    fn sweep(&self, setups: Vec<Setup>) -> Result<(Vec<Setup>, Vec<Sweep>), Box<dyn Error>> {
        let cycles = (self.round_cycles() / 4).max(1);
        let mut keep = vec![true; setups.len()];
        let mut sweeps = Vec::new();
        for ((preset, group), members) in split_groups(&setups).into_iter().filter(|(_, m)| m.len() > 1) {
            let mut best = vec![f64::INFINITY; members.len()];
            let mut monitor = DeadlineMonitor::new(self.period);
            let mut samples = Vec::with_capacity(cycles);
            for _ in 0..SWEEP_ROUNDS {
                for (&i, best) in members.iter().zip(&mut best) {
                    samples.clear();
                    self.executor(&setups[i], cycles, &mut samples, &mut monitor)?;
                    let mut ns: Vec<f64> = samples.iter().map(|&s| s as f64).collect();
                    *best = best.min(median(&mut ns));
                }
            }
            let candidates: Vec<Candidate> = members
                .iter()
                .zip(best)
                .map(|(&i, best_round_ns)| Candidate {
                    name: setups[i].name.clone(),
                    best_round_ns,
                    predicted_ns: setups[i].predicted_ns() + self.clock_ns,
                })
                .collect();
            let chosen = (0..candidates.len())
                .min_by(|&a, &b| candidates[a].best_round_ns.total_cmp(&candidates[b].best_round_ns))
                .unwrap_or(0);
            let model = model_pick(&setups, &members);
            for (k, &i) in members.iter().enumerate() {
                keep[i] = k == chosen;
            }
            sweeps.push(Sweep {
                preset,
                group,
                cycles: SWEEP_ROUNDS * cycles,
                chosen: candidates[chosen].name.clone(),
                model: candidates[model].name.clone(),
                candidates,
            });
        }
        let kept = setups.into_iter().zip(keep).filter(|(_, k)| *k).map(|(s, _)| s).collect();
        Ok((kept, sweeps))
    }

    /// A round's worth of cycles of a configuration with its workers timing their lists and
    /// waits ([`Executor::set_profiling`]), after the same warm-up: where its cycle goes.
    fn profiled(&self, setup: &Setup) -> Result<CycleProfile, Box<dyn Error>> {
        let mut ex = self.build(setup)?;
        let mut out = LawOutput::zeros(self.built.dof);
        let stream = Stream::new(self.inputs);
        for i in 0..self.warmup() {
            stream.load(i);
            self.cycle(&mut ex, setup, &stream.input(), &mut out)?;
        }
        ex.set_profiling(true);
        for i in 0..self.round_cycles() {
            stream.load(i);
            self.cycle(&mut ex, setup, &stream.input(), &mut out)?;
        }
        Ok(ex.profile().ok_or("a profiled pass ran no cycle")?)
    }

    /// The executor of a configuration, pinned.
    fn build(&self, setup: &Setup) -> Result<Executor, Box<dyn Error>> {
        let config = Config { wait: self.wait, pin: Pin::All, deadline: None };
        Ok(if setup.resident {
            let estimates = self.inputs[0].get(InputBlock::AHat);
            let rule = Adaptation::new(Remedy::None, estimates.len())?;
            Executor::with_estimates(setup.graph, &setup.schedule, config, rule, estimates)?
        } else {
            Executor::new(setup.graph, &setup.schedule, config)?
        })
    }

    /// A cycle of a configuration on `input`: `step`, or `step_adapting` when resident.
    fn cycle(
        &self,
        ex: &mut Executor,
        setup: &Setup,
        input: &LawInput,
        out: &mut LawOutput,
    ) -> Result<(), ExecutorError> {
        let input = black_box(input);
        if setup.resident {
            ex.step_adapting(input, Tick { dt: 1e-3, integrate: true, adapt: true }, out)
        } else {
            ex.step(input, out)
        }
    }
}

/// The configurations of `built` on 1 and `workers` processors: M = 1 per preset, and per
/// preset and M ≥ 2 a DF/IHS schedule without and with the measured communication cost.
fn setups(built: &BuiltRobot, cal: &Calibration, workers: &[usize], budget: u64) -> Result<Vec<Setup>, Box<dyn Error>> {
    let (aware, copies) = (cal.comm_model_ps(), cal.copy_costs_ps());
    let mut graphs = Vec::new();
    for &graph in built.graphs {
        let (costs, io_ns) = preset_costs(cal, graph, false)?;
        let (resident_costs, resident_io_ns) = preset_costs(cal, graph, true)?;
        let tg = graph.task_graph_with(|i| costs[i])?;
        let resident = (graph.task_graph_with(|i| resident_costs[i])?, resident_io_ns);
        graphs.push((graph, tg, io_ns, resident, task_io(graph)?));
    }
    let mut out = Vec::new();
    for &m in workers {
        let slowdown = cal.worker_slowdowns(m);
        for (graph, tg, io_ns, (resident_tg, resident_io_ns), io) in &graphs {
            let (graph, tg, io_ns, io) = (*graph, tg, *io_ns, io);
            let comms: &[(&str, CommModel)] = if m == 1 {
                &[("-", CommModel::none())]
            } else {
                &[("oblivious", CommModel::none()), ("aware", aware)]
            };
            for &(comm, model) in comms {
                let mut schedule =
                    if m == 1 { cp_misf(tg, 1, &model) } else { df_ihs(tg, m, &model, Budget::nodes(budget)).schedule };
                schedule.validate(tg, &model)?;
                let mut prediction = predicted_breakdown_with(tg, &schedule, &aware, copies, io, &slowdown)
                    .ok_or("the scheduler's schedule deadlocks")?;
                if comm == "aware" {
                    // DF/IHS charges communication as an arrival delay only, which is optimistic
                    // when hand-offs are cheap: a wide graph then gets split into dozens of
                    // hand-offs that the executor pays for on the consumer's side. Keep the
                    // split only if the executor's own model says it beats one worker.
                    let one = serial(tg, m);
                    let alone =
                        predicted_breakdown_with(tg, &one, &aware, copies, io, &[]).ok_or("one worker deadlocks")?;
                    if alone.cycle < prediction.cycle {
                        (schedule, prediction) = (one, alone);
                    }
                }
                let name =
                    if m == 1 { format!("M=1 {}", graph.preset) } else { format!("M={m} {} {comm}", graph.preset) };
                out.push(Setup {
                    name,
                    graph,
                    workers: m,
                    comm,
                    schedule_ns: schedule.length as f64 / 1000.0,
                    prediction,
                    io_ns,
                    io: io.clone(),
                    schedule,
                    resident: false,
                    group: None,
                });
            }
            // Every whole-link split of the chain between two workers, plain and with the
            // estimates resident (the model then charges neither `â` nor `ȧ`, and the host
            // tasks' update), and the resident cut on one.
            let resident_io: Vec<TaskIo> = io.iter().map(|t| t.resident()).collect();
            let mut whole = Vec::new();
            if m == 2 {
                for (split, schedule, predicted) in link_splits(graph, tg, &aware, copies, io, &slowdown) {
                    let name = format!("M=2 links 1-{split} | {}-{}", split + 1, graph.dof);
                    whole.push((name, schedule, predicted, false));
                }
                for (split, schedule, predicted) in
                    link_splits(graph, resident_tg, &aware, copies, &resident_io, &slowdown)
                {
                    let name = format!("M=2 links resident 1-{split} | {}-{}", split + 1, graph.dof);
                    whole.push((name, schedule, predicted, true));
                }
            }
            if graph.preset == "links" && m == 1 {
                let one = serial(resident_tg, 1);
                if let Some(p) = predicted_breakdown_with(resident_tg, &one, &aware, copies, &resident_io, &[]) {
                    whole.push(("M=1 links resident".to_string(), one, p, true));
                }
            }
            for (name, schedule, prediction, resident) in whole {
                out.push(Setup {
                    name,
                    graph,
                    workers: m,
                    comm: "whole links",
                    schedule_ns: schedule.length as f64 / 1000.0,
                    prediction,
                    io_ns: if resident { *resident_io_ns } else { io_ns },
                    io: if resident { resident_io.clone() } else { io.clone() },
                    schedule,
                    resident,
                    group: (m == 2).then_some(if resident { "resident split" } else { "split" }),
                });
            }
        }
    }
    Ok(out)
}

/// For the whole-link cut, every split of the chain between two workers (the caller owns
/// links `1..=split`), ascending, with its schedule and the executor's model of it under
/// `comm` and `copies`, worker `p`'s task costs times `slowdown[p]`; empty for other cuts.
fn link_splits(
    graph: &GeneratedGraph,
    tg: &TaskGraph,
    comm: &CommModel,
    copies: CopyCosts,
    io: &[TaskIo],
    slowdown: &[f64],
) -> Vec<(usize, Schedule, Prediction)> {
    graph
        .link_splits()
        .into_iter()
        .filter_map(|split| {
            let schedule = from_lists(tg, &graph.link_lists(&[split])?, comm)?;
            let prediction = predicted_breakdown_with(tg, &schedule, comm, copies, io, slowdown)?;
            Some((split, schedule, prediction))
        })
        .collect()
}

/// The model's shortest cycle over every split of [`link_splits`] with cores of one speed, ps;
/// `None` without splits.
fn best_link_split_ps(
    graph: &GeneratedGraph,
    tg: &TaskGraph,
    comm: &CommModel,
    copies: CopyCosts,
    io: &[TaskIo],
) -> Option<u64> {
    link_splits(graph, tg, comm, copies, io, &[]).iter().map(|(_, _, p)| p.cycle).min()
}

/// `setups` with each group of splits cut down to the one the model predicts fastest (the
/// first of equal ones): what `--verify` checks.
fn model_choices(setups: Vec<Setup>) -> Vec<Setup> {
    let picks: Vec<usize> =
        split_groups(&setups).iter().map(|(_, members)| members[model_pick(&setups, members)]).collect();
    setups.into_iter().enumerate().filter(|(i, s)| s.group.is_none() || picks.contains(i)).map(|(_, s)| s).collect()
}

/// The groups of whole-link splits in `setups` ([`Setup::group`], per preset): each key with
/// the indices of its members, in order.
fn split_groups(setups: &[Setup]) -> Vec<((&'static str, &'static str), Vec<usize>)> {
    let mut groups: Vec<((&'static str, &'static str), Vec<usize>)> = Vec::new();
    for (i, s) in setups.iter().enumerate() {
        if let Some(key) = s.group.map(|g| (s.graph.preset, g)) {
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, members)) => members.push(i),
                None => groups.push((key, vec![i])),
            }
        }
    }
    groups
}

/// Of a group's `members` (indices into `setups`), the position of the one the model
/// predicts fastest: the first of equal ones.
fn model_pick(setups: &[Setup], members: &[usize]) -> usize {
    (0..members.len())
        .min_by(|&a, &b| setups[members[a]].predicted_ns().total_cmp(&setups[members[b]].predicted_ns()))
        .unwrap_or(0)
}

/// What every configuration is timed on: 64 inputs of a control stream (gains and
/// adaptation rates fixed, state, trajectory and estimates changing every cycle).
fn inputs(built: &BuiltRobot) -> Result<Vec<LawInput>, Box<dyn Error>> {
    let robot = built.robot()?;
    Ok(control_stream(&mut rng(1), &robot, 64))
}

/// The caller's copy costs of a hand-off measurement, as `bench` and `calibrate` print them.
pub fn copy_costs(h: &arcgen_controller::executor::Handoff) -> String {
    match (h.copy_in_ns, h.copy_out_ns) {
        (Some(i), Some(o)) => format!(
            "{i:.2} ns per scalar in, {o:.2} out, the first of each {:.0} and {:.0}",
            h.copy_in_first_ns.unwrap_or(i),
            h.copy_out_first_ns.unwrap_or(o)
        ),
        _ => "not measured (the per-scalar cost stands in)".to_string(),
    }
}

/// The figures of `--auto`.
#[derive(Serialize)]
struct Auto {
    choice: String,
    reason: String,
}

/// Picks the fastest configuration by median (all timed in the same interleaved rounds); an
/// executor configuration only if it beats the kernel's median by 2 %, its p99, and its
/// median in every round ([`shortfalls`]). The fastest that does is chosen, not only the
/// fastest by median: a faster median with one slow round must not hide a configuration that
/// wins every round.
fn auto(measured: &[Measured], handoff_ns: f64) -> Result<Auto, Box<dyn Error>> {
    let kernel = &measured[0];
    let by_median = |a: &&Measured, b: &&Measured| a.latency.median_ns.total_cmp(&b.latency.median_ns);
    let best = measured[1..].iter().min_by(by_median).ok_or("no executor configuration was measured")?;
    let (k, kp) = (kernel.latency.median_ns, kernel.latency.p99_ns);
    if let Some(win) = measured[1..].iter().filter(|m| shortfalls(m, kernel).is_empty()).min_by(by_median) {
        let (cm, cp) = (win.latency.median_ns, win.latency.p99_ns);
        let mut reason = format!(
            "{} is {:.2}x faster than the fused kernel: {cm:.0} ns against {k:.0} ns median, p99 {cp:.0} against {kp:.0} ns, faster in each of {ROUNDS} interleaved rounds",
            win.name,
            k / cm
        );
        if win.name != best.name {
            reason += &format!(
                " ({} had the lower median, {:.0} ns, but not in every round or not at the p99)",
                best.name, best.latency.median_ns
            );
        }
        return Ok(Auto { choice: win.name.clone(), reason });
    }
    if best.latency.median_ns >= k {
        let serial =
            measured[1..].iter().filter(|m| m.threads == 1).map(|m| m.latency.median_ns).fold(f64::MAX, f64::min);
        let mut reason = format!(
            "the fused serial kernel ({k:.0} ns median) is the fastest configuration on this machine: running the law as separate tasks through the arena costs {:.2}x the fused code on one core",
            serial / k
        );
        let parallel = measured[1..].iter().filter(|m| m.threads > 1).min_by(by_median);
        if let Some(p) = parallel {
            reason += &format!(
                ", and the best parallel one, {} ({:.0} ns, {:.2}x the kernel's time, the model predicted {:.0} ns), waits {} times per cycle for another core at {handoff_ns:.0} ns a hand-off, and pulls every scalar it shares across cores: the communication costs more than splitting the work saves",
                p.name,
                p.latency.median_ns,
                p.latency.median_ns / k,
                p.predicted_ns.unwrap_or(f64::NAN),
                p.handoffs
            );
        }
        return Ok(Auto { choice: "kernel".into(), reason });
    }
    let (cm, cp) = (best.latency.median_ns, best.latency.p99_ns);
    let short = shortfalls(best, kernel);
    Ok(Auto {
        choice: "kernel".into(),
        reason: format!(
            "{} is the fastest executor configuration ({cm:.0} ns against {k:.0} ns median, p99 {cp:.0} against {kp:.0} ns), but {}, and no other configuration beats the kernel in every round, by 2 % and at the p99: so the fused serial kernel",
            best.name,
            short.join(" and ")
        ),
    })
}

/// How `m` falls short of beating the fused kernel as `--auto` asks (its median 2 % below the
/// kernel's, faster in every interleaved round, its p99 no higher), each as `--auto` words it;
/// empty if it beats it.
fn shortfalls(m: &Measured, kernel: &Measured) -> Vec<String> {
    let [lo, _] = m.speedup_range;
    let mut short = Vec::new();
    if m.latency.median_ns >= 0.98 * kernel.latency.median_ns {
        short.push("its median is within 2 % of the kernel's".to_string());
    }
    if lo <= 1.0 {
        short.push(format!("it was {lo:.2}x the kernel's speed in its worst of {ROUNDS} interleaved rounds"));
    }
    if m.latency.p99_ns > kernel.latency.p99_ns {
        short.push(format!("its p99 is {:.2}x the kernel's", m.latency.p99_ns / kernel.latency.p99_ns));
    }
    short
}

/// One robot of the scale-up.
#[derive(Serialize)]
struct ScalePoint {
    robot: &'static str,
    dof: usize,
    kernel_ns: f64,
    best: String,
    threads: usize,
    best_ns: f64,
    speedup: f64,
    predicted_ns: f64,
    predicted_speedup: f64,
    /// The most any M = 2 schedule can gain here, `2T / (T + 2L)` ([`sync_bound`]).
    bound: f64,
    /// One-way hand-off latency `L` the bound uses, ns.
    handoff_ns: f64,
    /// Measured cost per scalar handed over, ns.
    per_scalar_ns: f64,
    /// The most a helper that computes whole links can gain even with free synchronisation,
    /// `1 + c / (c + 26·s)` ([`data_bound`]).
    data_bound: f64,
    /// What the executor's model predicts for the best whole-link split, plain or with resident
    /// estimates, with a one-way hand-off of [`BARE_METAL_HANDOFF_NS`] and cores of one speed
    /// (this machine's task times and per-scalar cost), ns.
    bare_metal_ns: Option<f64>,
    /// The kernel's time over `bare_metal_ns`.
    bare_metal_speedup: Option<f64>,
    configs: Vec<Measured>,
}

/// A one-way cross-core hand-off on bare-metal x86 (the cache-line round trip of a flag between
/// two cores, halved): 40–100 ns on current server and desktop parts, e.g. the core-to-core
/// latency tables of `github.com/nviennot/core-to-core-latency`; this VM measures 40–310 ns.
pub const BARE_METAL_HANDOFF_NS: f64 = 80.0;

/// Scalars a link's law takes in that change every cycle (state, trajectory, estimates: 15)
/// plus those it gives out (`τ_k`, `ȧ_k`: 11).
const LINK_TRAFFIC: f64 = 26.0;

/// Estimate of the M = 2 speed-up when the helper computes whole links, with free
/// synchronisation: a link costs the caller `c` (the kernel's time per link) and the helper
/// `c + 26·s` (its changing inputs in, its outputs back, `s` ns per scalar), so the helper
/// keeps pace on a share `c / (c + 26·s)` of the caller's.
pub fn data_bound(link_ns: f64, per_scalar_ns: f64) -> f64 {
    1.0 + link_ns / (link_ns + LINK_TRAFFIC * per_scalar_ns)
}

/// Upper bound on the M = 2 speed-up over a kernel of `t_ns` with one-way hand-off latency
/// `l_ns`, whatever the schedule: the helper can start only one hand-off after the caller
/// has written the input, and its last result reaches the caller one hand-off after it is
/// written, so with work `W_c + W_h ≥ T` a cycle lasts at least `max(W_c, L + W_h + L)`, which
/// is smallest, `T/2 + L`, when the two are equal. Reaching 1.6× needs `T ≥ 8L`.
pub fn sync_bound(t_ns: f64, l_ns: f64) -> f64 {
    2.0 * t_ns / (t_ns + 2.0 * l_ns)
}

/// M = 2 against the fused kernel for every built-in robot, by joints.
fn scale_up(bench: &Bench, budget: u64) -> Result<Vec<ScalePoint>, Box<dyn Error>> {
    let mut robots: Vec<&'static BuiltRobot> = BUILT.iter().collect();
    robots.sort_by_key(|b| (b.dof, b.name));
    let mut points = Vec::new();
    for built in robots {
        let inputs = inputs(built)?;
        let cal = built.calibrate(built.graphs, &inputs[0]);
        let b = Bench { built, inputs: &inputs, ..*bench };
        let (setups, _) = b.sweep(setups(built, &cal, &[2], budget)?)?;
        let Rounds { rows: mut configs, calibrations, .. } = b.measure(&setups)?;
        let k = configs.remove(0).latency.median_ns;
        let best = configs
            .iter()
            .min_by(|a, b| a.latency.median_ns.total_cmp(&b.latency.median_ns))
            .ok_or("no configuration")?;
        let predicted_ns = best.predicted_ns.unwrap_or(f64::NAN);
        // The model's best whole-link split with a bare-metal hand-off, on each round's
        // calibration (its per-scalar cost kept), median over the rounds.
        // Each graph's task I/O, plain and with the estimates resident.
        let ios = built
            .graphs
            .iter()
            .map(|&g| task_io(g).map(|io| (io.iter().map(|t| t.resident()).collect::<Vec<TaskIo>>(), io)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut bare_metal = Vec::with_capacity(calibrations.len());
        for cal in &calibrations {
            let bare = CommModel { latency: (BARE_METAL_HANDOFF_NS * 1000.0) as u64, ..cal.comm_model_ps() };
            for (&graph, (resident_io, io)) in built.graphs.iter().zip(&ios) {
                // The better of the plain split and the resident one (which moves neither `â`
                // nor `ȧ`, and runs the update in its host tasks).
                let mut best: Option<f64> = None;
                for (resident, io) in [(false, io), (true, resident_io)] {
                    let (costs, io_ns) = preset_costs(cal, graph, resident)?;
                    let tg = graph.task_graph_with(|i| costs[i])?;
                    if let Some(ps) = best_link_split_ps(graph, &tg, &bare, cal.copy_costs_ps(), io) {
                        let ns = io_ns + ps as f64 / 1000.0 + bench.clock_ns;
                        best = Some(best.map_or(ns, |b| b.min(ns)));
                    }
                }
                bare_metal.extend(best);
            }
        }
        let bare_metal_ns = (!bare_metal.is_empty()).then(|| median(&mut bare_metal));
        points.push(ScalePoint {
            robot: built.name,
            dof: built.dof,
            kernel_ns: k,
            best: best.name.clone(),
            threads: best.threads,
            best_ns: best.latency.median_ns,
            speedup: k / best.latency.median_ns,
            predicted_ns,
            predicted_speedup: k / predicted_ns,
            bound: sync_bound(k, cal.handoff.latency_ns),
            data_bound: data_bound(k / built.dof as f64, cal.handoff.per_scalar_ns),
            handoff_ns: cal.handoff.latency_ns,
            per_scalar_ns: cal.handoff.per_scalar_ns,
            bare_metal_ns,
            bare_metal_speedup: bare_metal_ns.map(|b| k / b),
            configs,
        });
    }
    Ok(points)
}

fn print_table(out: &mut impl Write, rows: &[Measured], period: Duration) -> std::io::Result<()> {
    writeln!(
        out,
        "  {:<24} {:>3} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>8} {:>11} {:>6}",
        "configuration",
        "thr",
        "h-off",
        "schedule",
        "predicted",
        "median",
        "p99",
        "p99.9",
        "max",
        "speed-up",
        "in rounds",
        format!(">{}", fmt_period(period))
    )?;
    let opt = |x: Option<f64>| x.map_or_else(|| "-".to_string(), |v| format!("{v:.0}"));
    for r in rows {
        writeln!(
            out,
            "  {:<24} {:>3} {:>5} {:>9} {:>9} {:>9.0} {:>9.0} {:>9.0} {:>10.0} {:>7.2}x {:>11} {:>6}",
            r.name,
            r.threads,
            r.handoffs,
            opt(r.schedule_ns),
            opt(r.predicted_ns),
            r.latency.median_ns,
            r.latency.p99_ns,
            r.latency.p999_ns,
            r.latency.max_ns,
            r.speedup,
            format!("{:.2}-{:.2}", r.speedup_range[0], r.speedup_range[1]),
            r.deadline_misses
        )?;
    }
    Ok(())
}

/// The profiled passes: per configuration, the caller's scatter and gather, its wait for the
/// helpers, and each worker's start, run and wait, the model's figure in brackets.
fn print_profiles(out: &mut impl Write, rows: &[Measured]) -> std::io::Result<()> {
    writeln!(out)?;
    writeln!(
        out,
        "where each cycle goes (--profile: one more pass per configuration, each worker's list and waits timed:\n  two clock reads a worker and two a wait, which the pass's cycle includes and its parts do not); mean ns per cycle,\n  the model's account in brackets (on task times measured just before the passes): io: the caller's scatter +\n  gather (model: + its writes of the helpers' inputs); join: the caller waiting, after its list, for the helpers (model: + their outputs' pull); start: a helper\n  learning of the cycle; run: its list, waits excepted; wait: for other workers, between tasks"
    )?;
    writeln!(
        out,
        "  {:<34} {:>9} {:>17} {:>17} {:>3} {:>5} {:>15} {:>17} {:>17}",
        "configuration", "cycle", "io", "join", "w", "tasks", "start", "run", "wait"
    )?;
    let pair = |m: f64, p: f64| format!("{m:.0} ({p:.0})");
    for r in rows {
        let Some(ProfileRow { measured: m, predicted: p }) = &r.profile else { continue };
        let used = m.workers.iter().zip(&p.workers).filter(|(w, _)| w.tasks > 0);
        for (k, (w, pw)) in used.enumerate() {
            let head = if k == 0 {
                format!(
                    "{:<34} {:>9.0} {:>17} {:>17}",
                    r.name,
                    m.cycle_ns,
                    pair(m.scatter_ns + m.gather_ns, p.io_ns),
                    pair(m.join_ns, p.join_ns + p.outputs_ns)
                )
            } else {
                format!("{:<34} {:>9} {:>17} {:>17}", "", "", "", "")
            };
            let start = if k == 0 { "-".to_string() } else { pair(w.start_ns, pw.start_ns) };
            writeln!(
                out,
                "  {head} {:>3} {:>5} {:>15} {:>17} {:>17}",
                w.worker,
                w.tasks,
                start,
                pair(w.run_ns, pw.run_ns),
                pair(w.wait_ns, pw.wait_ns)
            )?;
        }
    }
    Ok(())
}

fn fmt_period(p: Duration) -> String {
    if p.as_micros().is_multiple_of(1000) { format!("{}ms", p.as_millis()) } else { format!("{}us", p.as_micros()) }
}

/// Runs the benchmark (or, with `--verify`, the bit-for-bit check) and prints tables or one
/// JSON object.
pub fn run(args: Args) -> Result<ExitCode, Box<dyn Error>> {
    let built = args.robot.built()?;
    let spins = match (args.wait, args.spins) {
        (WaitArg::Spin, Some(_)) => {
            return Err("--spins applies to --wait yield and --wait park; --wait spin never stops spinning".into());
        }
        (_, spins) => spins.unwrap_or(DEFAULT_SPINS),
    };
    if !args.verify && args.cycles > MAX_TIMED_CYCLES {
        return Err(format!(
            "--cycles {}: at most {MAX_TIMED_CYCLES} cycles are timed per configuration (every sample is kept for the percentiles); --verify checks up to {MAX_VERIFIED_CYCLES}",
            args.cycles
        )
        .into());
    }
    let cycles = usize::try_from(args.cycles).map_err(|_| "--cycles does not fit this machine's word")?;
    let robot = built.robot()?;
    let inputs = inputs(built)?;
    let mut stdout = std::io::stdout().lock();
    // Every figure below is taken on the core of the executors' worker 0.
    pin_current_thread(0);
    let machine = Machine::current();
    let max_m = args.max_workers.unwrap_or(machine.cores.clamp(2, 4));
    let workers: Vec<usize> = (1..=max_m).collect();
    let (cal, source) = match &args.costs {
        Some(path) => (Calibration::read(path)?, path.display().to_string()),
        None => (built.calibrate(built.graphs, &inputs[0]), "measured now".to_string()),
    };
    if args.verify {
        let setups = model_choices(setups(built, &cal, &workers, args.budget)?);
        return verify::run(&mut stdout, built, &setups, args.cycles, spins, args.json);
    }
    let mut out = LawOutput::zeros(robot.dof());
    let (mut i, mut j) = (0, 0);
    let (generated_ns, reference_ns) = median_ns_pair(
        || {
            i = (i + 1) % inputs.len();
            built.step(black_box(&inputs[i]), &mut out).expect("buffers sized for the robot");
            black_box(&out);
        },
        || {
            j = (j + 1) % inputs.len();
            black_box(slotine_li(&robot, black_box(&inputs[j])));
        },
    );
    let ops_generated = built.ops[0] + built.ops[1];
    let ops_naive = built.naive_ops[0] + built.naive_ops[1];
    let ratio = reference_ns / generated_ns;
    let variants = variants(built, &inputs);
    if !args.json {
        writeln!(stdout, "robot {}: one cycle of the adaptive law", built.name)?;
        writeln!(stdout, "  generated kernel  {generated_ns:>10.1} ns   {ops_generated:>6} mul+add")?;
        writeln!(
            stdout,
            "  reference (naive) {reference_ns:>10.1} ns   {ops_naive:>6} mul+add (dense 6×6 formulation)"
        )?;
        writeln!(stdout, "  speed-up {ratio:.1}×, {:.1}× fewer operations", ops_naive as f64 / ops_generated as f64)?;
        writeln!(
            stdout,
            "  kernel variants: {} {:.1} ns, plain {:.1} ns; batched, 4 states per call: {:.1} ns per state",
            if variants.fma { "fused (FMA)" } else { "step (no FMA on this CPU: plain)" },
            variants.step_ns,
            variants.plain_ns,
            variants.batch4_ns_per_state
        )?;
    }

    let wait = match args.wait {
        WaitArg::Spin => Wait::Spin,
        WaitArg::Yield => Wait::SpinThenYield { spins },
        WaitArg::Park => Wait::SpinThenPark { spins },
    };
    let period = Duration::from_micros(args.period_us);
    let clock = LatencyStats::measure(1000, 10_000, None, |_| Ok::<(), std::convert::Infallible>(()))?;
    let bench =
        Bench { built, inputs: &inputs, cycles, wait, period, profile: args.profile, clock_ns: clock.median_ns };
    let (setups, sweeps) = bench.sweep(setups(built, &cal, &workers, args.budget)?)?;
    let Rounds { rows: measured, controller, calibrations } = bench.measure(&setups)?;
    let chosen = if args.auto { Some(auto(&measured, cal.handoff.latency_ns)?) } else { None };
    let scale = if args.scale { Some(scale_up(&bench, args.budget)?) } else { None };

    if args.json {
        let v = serde_json::json!({
            "robot": built.name,
            "generated_ns": generated_ns,
            "reference_ns": reference_ns,
            "ratio": ratio,
            "variants": variants,
            "ops_generated": ops_generated,
            "ops_naive": ops_naive,
            "executor": {
                "machine": machine,
                "calibration": source,
                "handoff": cal.handoff,
                "calibration_kernel_ns": cal.kernel_ns,
                "round_calibrations": calibrations.iter().map(RoundCalibration::new).collect::<Vec<_>>(),
                "cycles": cycles,
                // The variant as Rust writes it (`SpinThenYield { spins: 4096 }`), kept as it was.
                "wait": format!("{wait:?}"),
                "period_us": args.period_us,
                "clock_ns": clock.median_ns,
                "configs": measured,
                "split_sweeps": sweeps,
                "serial_controller": controller,
                "auto": chosen,
                "scale_up": scale,
            },
        });
        writeln!(stdout, "{v}")?;
        return Ok(ExitCode::SUCCESS);
    }
    let load = machine.load_avg.map_or_else(|| "unknown".to_string(), |l| format!("{:.2}", l[0]));
    writeln!(stdout)?;
    writeln!(
        stdout,
        "executor: {cycles} cycles per configuration in {ROUNDS} rounds interleaving all of them, workers wait: {wait}, load average {load} on {} cores",
        machine.cores
    )?;
    writeln!(
        stdout,
        "  hand-off ({source}): {:.0} ns one way, {:.2} ns per scalar{}; the caller's copies of helpers' scalars {}; each sample includes ~{:.0} ns of clock reads",
        cal.handoff.latency_ns,
        cal.handoff.per_scalar_ns,
        if cal.handoff.pinned { "" } else { " (threads not pinned)" },
        copy_costs(&cal.handoff),
        clock.median_ns
    )?;
    let kernels: Vec<f64> = calibrations.iter().filter_map(|c| c.kernel_ns).collect();
    let (lo, hi) = kernels.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &k| (lo.min(k), hi.max(k)));
    writeln!(
        stdout,
        "  predictions: the model on task times and hand-off cost measured again at the start of each round, median over\n  the rounds, plus the clock reads (the kernel alone then: {lo:.0}-{hi:.0} ns in batches; in the rounds: {:.0} ns)",
        measured[0].latency.median_ns
    )?;
    let helper_speeds: Vec<String> = calibrations
        .iter()
        .filter(|c| c.core_kernel_ns.len() >= 2)
        .map(|c| format!("{:.2}", c.worker_slowdowns(2)[1]))
        .collect();
    if !helper_speeds.is_empty() {
        writeln!(
            stdout,
            "  each core's speed, measured with the rounds' calibrations: worker 1's core took {}x worker 0's time for the\n  kernel, round by round; the model runs helpers' tasks at their core's speed",
            helper_speeds.join(", ")
        )?;
    }
    writeln!(
        stdout,
        "  ns; schedule: the scheduler's length (measured task times; oblivious: free communication, aware: measured latency\n  and per-scalar cost as arrival delays); predicted: the executor's model (hand-offs pulled by the consumer,\n  helpers' inputs and outputs included, scatter/gather added); thr: threads; h-off: cross-worker waits per cycle"
    )?;
    print_table(&mut stdout, &measured, period)?;
    for s in &sweeps {
        let all: Vec<String> = s
            .candidates
            .iter()
            .map(|c| format!("{} {:.0}", c.name.rsplit(' ').nth(2).unwrap_or(&c.name), c.best_round_ns))
            .collect();
        writeln!(
            stdout,
            "  {} {}: kept {} (timed first, {} cycles each, in {SWEEP_ROUNDS} interleaved rounds; the model's pick: {}); best round's median: {}",
            s.preset,
            s.group,
            s.chosen,
            s.cycles,
            s.model,
            all.join(", ")
        )?;
    }
    if args.profile {
        print_profiles(&mut stdout, &measured)?;
    }
    let resident =
        measured.iter().filter(|m| m.kind == "resident").map(|m| m.latency.median_ns).fold(f64::MAX, f64::min);
    writeln!(
        stdout,
        "  serial controller (AdaptiveController: one pass of the kernel, update included): median {:.0} ns, p99 {:.0} ns{}",
        controller.median_ns,
        controller.p99_ns,
        if resident < f64::MAX {
            format!(
                "; the best resident configuration (one pass, update included): {resident:.0} ns, {:.2}x",
                controller.median_ns / resident
            )
        } else {
            String::new()
        }
    )?;
    if let Some(a) = &chosen {
        writeln!(stdout)?;
        writeln!(stdout, "auto: {}", a.choice)?;
        writeln!(stdout, "  {}", a.reason)?;
    }
    if let Some(points) = &scale {
        writeln!(stdout)?;
        writeln!(stdout, "scale-up, M = 2 against the fused kernel ({cycles} cycles each):")?;
        writeln!(
            stdout,
            "  {:<10} {:>3} {:>10} {:<22} {:>3} {:>10} {:>8} {:>10} {:>9} {:>7} {:>7} {:>9}",
            "robot",
            "N",
            "kernel ns",
            "best M=2",
            "thr",
            "median ns",
            "speed-up",
            "predicted",
            "pred. s-u",
            "bound",
            "data",
            "80 ns s-u"
        )?;
        for p in points {
            writeln!(
                stdout,
                "  {:<10} {:>3} {:>10.0} {:<22} {:>3} {:>10.0} {:>7.2}x {:>10.0} {:>8.2}x {:>6.2}x {:>6.2}x {:>8}",
                p.robot,
                p.dof,
                p.kernel_ns,
                p.best,
                p.threads,
                p.best_ns,
                p.speedup,
                p.predicted_ns,
                p.predicted_speedup,
                p.bound,
                p.data_bound,
                p.bare_metal_speedup.map_or_else(|| "-".to_string(), |x| format!("{x:.2}x"))
            )?;
        }
        if let Some((l, s)) = points.last().map(|p| (p.handoff_ns, p.per_scalar_ns)) {
            writeln!(
                stdout,
                "  data: 1 + c/(c + 26s), the most a helper computing whole links gains even with free \
                 synchronisation: c is the kernel's time per link, s = {s:.2} ns per scalar moved, and a link \
                 moves 26 (15 changing inputs, 11 outputs)"
            )?;
            writeln!(
                stdout,
                "  bound: 2T/(T + 2L), the most an M = 2 schedule that uses the helper can gain with a one-way hand-off of L = {l:.0} ns \
                 (the helper starts one hand-off after the input, its last result arrives one later); \
                 1.6x needs a kernel of T >= 8L = {:.1} us, before any data is moved",
                8.0 * l / 1000.0
            )?;
            writeln!(
                stdout,
                "  80 ns s-u: the executor's model for the best whole-link split, plain or resident, with a one-way hand-off of \
                 {BARE_METAL_HANDOFF_NS:.0} ns and cores of one speed (bare-metal x86; this machine's task times and per-scalar cost)"
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use arcgen_controller::executor::LatencyStats;

    use super::{Measured, Pool, auto, data_bound, sync_bound};

    /// A timed configuration with the figures `--auto` reads.
    fn measured(name: &str, threads: usize, median_ns: f64, p99_ns: f64, worst_round: f64) -> Measured {
        let latency =
            LatencyStats { cycles: 1000, median_ns, p99_ns, p999_ns: p99_ns, max_ns: p99_ns, mean_ns: median_ns };
        Measured {
            name: name.into(),
            kind: "executor",
            preset: None,
            workers: threads,
            comm: None,
            threads,
            handoffs: 2,
            pinned: Vec::new(),
            schedule_ns: None,
            predicted_ns: None,
            latency,
            deadline_misses: 0,
            speedup: 1000.0 / median_ns,
            speedup_range: [worst_round, 1.5],
            profile: None,
        }
    }

    /// `--auto` takes the fastest configuration that wins every round and the p99, not only
    /// the fastest median; with none, the kernel.
    #[test]
    fn auto_picks_the_fastest_configuration_that_beats_the_kernel_everywhere() {
        let kernel = || measured("kernel", 1, 1000.0, 1500.0, 1.0);
        let one_slow_round = || measured("split a", 2, 800.0, 1400.0, 0.7);
        let steady = || measured("split b", 2, 850.0, 1300.0, 1.1);
        let tail = || measured("split c", 2, 820.0, 1600.0, 1.2);
        let within_noise = || measured("split d", 2, 990.0, 1400.0, 1.01);
        let chosen = auto(&[kernel(), one_slow_round(), steady(), tail()], 100.0).unwrap();
        assert_eq!(chosen.choice, "split b");
        assert!(chosen.reason.contains("split a had the lower median"), "{}", chosen.reason);
        let alone = auto(&[kernel(), steady()], 100.0).unwrap();
        assert_eq!(alone.choice, "split b");
        assert!(!alone.reason.contains("lower median"), "{}", alone.reason);
        let none = auto(&[kernel(), one_slow_round(), tail(), within_noise()], 100.0).unwrap();
        assert_eq!(none.choice, "kernel");
        assert!(none.reason.contains("split a is the fastest"), "{}", none.reason);
        assert!(none.reason.contains("0.70x the kernel's speed in its worst"), "{}", none.reason);
        let tail_only = auto(&[kernel(), tail()], 100.0).unwrap();
        assert_eq!(tail_only.choice, "kernel");
        assert!(tail_only.reason.ends_with("but its p99 is 1.07x the kernel's, and no other configuration beats the kernel in every round, by 2 % and at the p99: so the fused serial kernel"), "{}", tail_only.reason);
        let slower = auto(&[kernel(), measured("M=1", 1, 1100.0, 1600.0, 0.9)], 100.0).unwrap();
        assert_eq!(slower.choice, "kernel");
        assert!(slower.reason.contains("is the fastest configuration on this machine"), "{}", slower.reason);
    }

    #[test]
    fn bounds_have_their_limits() {
        assert_eq!(sync_bound(1000.0, 0.0), 2.0, "free hand-offs: the two cores' full gain");
        assert!((sync_bound(8.0 * 300.0, 300.0) - 1.6).abs() < 1e-12, "1.6x at T = 8L");
        assert!(sync_bound(500.0, 300.0) < 1.0, "a short kernel loses on two cores");
        assert_eq!(data_bound(100.0, 0.0), 2.0, "free traffic: the helper keeps pace");
        assert!((data_bound(26.0, 1.0) - 1.5).abs() < 1e-12, "traffic as long as the work: 1.5x");
    }

    /// A pool keeps every round's median and pools the samples; the speed-up range is the
    /// per-round ratio of the kernel's median over the configuration's, lowest and highest.
    #[test]
    fn pools_keep_round_medians_and_ratios() {
        let (mut kernel, mut config) = (Pool::default(), Pool::default());
        let period = Duration::from_millis(1);
        for (k, c) in [(100, 50), (300, 200), (200, 250)] {
            kernel
                .round(period, |s, _| {
                    s.extend([k - 1, k, k + 1]);
                    Ok(())
                })
                .unwrap();
            config
                .round(period, |s, _| {
                    s.extend([c, c + 1, c - 1]);
                    Ok(())
                })
                .unwrap();
        }
        assert_eq!(kernel.round_medians, [100.0, 300.0, 200.0]);
        assert_eq!(config.speedup_range(&kernel), [0.8, 2.0]);
        let pooled = config.stats();
        assert_eq!((pooled.cycles, pooled.median_ns, pooled.max_ns), (9, 200.0, 251.0));
    }
}
