//! `arcgen simulate`: the main job. Adaptive tracking of a robot (default PUMA 560) carrying a
//! payload its controller does not know, against PD with gravity compensation and computed
//! torque on the nominal model; prints the summary table (or JSON) and writes the optional CSV,
//! plots and learned estimates.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;

use arcgen::robots::GeneratedKernel;
use arcgen::{RobotArg, RobotArgError};
use arcgen_controller::atomic_file;
use arcgen_controller::law::{LawKernel, ReferenceLaw};
use arcgen_controller::model::Robot;
use arcgen_controller::simulate::{
    self, Config, Outcome, Payload, Report, Robust, SimError, TrajectoryKind, Tuning, estimates,
};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};

/// Largest rise of `V`, relative to `V(0)`, still called integration error in the table.
const LYAPUNOV_TOLERANCE: f64 = 1e-4;
/// Runs at least this many control cycles per controller get a progress bar (on a terminal).
const PROGRESS_MIN_CYCLES: usize = 5000;

/// The desired trajectory (`--trajectory`).
#[derive(Clone, Copy, Debug, ValueEnum)]
enum TrajectoryArg {
    /// Three cosines per joint at distinct frequencies, within the joint limits.
    Multisine,
    /// Quintic point-to-point moves between seeded random poses.
    Quintic,
}

/// The robustness remedy (`--robust`).
#[derive(Clone, Copy, Debug, ValueEnum)]
enum RobustArg {
    /// The plain adaptive law.
    None,
    /// Projection of the estimates onto a box about the initial estimates.
    Projection,
    /// σ-modification: leakage towards the initial estimates.
    Sigma,
    /// Dead zone: no adaptation while ‖s‖ is small.
    Deadzone,
}

/// Options of `arcgen simulate` (boxed: they are many, and the subcommand enum stays small).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    options: Box<Options>,
}

/// The options themselves.
#[derive(clap::Args)]
struct Options {
    /// Robot: a built-in name (see `robots/`) or a path to a robot file (one that is not built
    /// in runs on the slower numeric reference law).
    #[arg(long, default_value = "puma560")]
    robot: RobotArg,
    /// Simulated time (s).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    duration: f64,
    /// Control rate (Hz).
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    rate: f64,
    /// RK4 steps of the plant per control period (1 to 1000).
    #[arg(long, default_value_t = 2, value_parser = parse_count, allow_negative_numbers = true)]
    substeps: usize,
    /// Payload mass (kg), unknown to the controllers.
    #[arg(long, default_value_t = 2.5, allow_negative_numbers = true)]
    payload_mass: f64,
    /// Payload position x,y,z in the last link's frame (m).
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true, default_value = "0,0,0.1")]
    payload_offset: Vec<f64>,
    /// Initial estimates (and the baselines' model) as a multiple of the nominal parameters.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    estimate_scale: f64,
    /// Desired trajectory.
    #[arg(long, value_enum, default_value_t = TrajectoryArg::Multisine)]
    trajectory: TrajectoryArg,
    /// Standard deviation of the position-sensor noise (rad).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    noise_q: f64,
    /// Standard deviation of the velocity-sensor noise (rad/s).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    noise_qd: f64,
    /// Clip commanded torques to the robot file's limits.
    #[arg(long)]
    torque_limits: bool,
    /// Robustness remedy of the adaptive law against parameter drift.
    #[arg(long, value_enum, default_value_t = RobustArg::Projection)]
    robust: RobustArg,
    /// The remedy's number: projection box half-width (parameter scales, default 3), σ (1/s,
    /// default 0.5) or dead-zone width (rad/s, default 3× the noise's RMS ‖s‖, at least 0.05).
    #[arg(long, allow_negative_numbers = true)]
    robust_param: Option<f64>,
    /// Λ for every joint (1/s).
    #[arg(long, default_value_t = Tuning::default().lambda, allow_negative_numbers = true)]
    lambda: f64,
    /// K_d,i / H_ii (1/s).
    #[arg(long, default_value_t = Tuning::default().bandwidth, allow_negative_numbers = true)]
    bandwidth: f64,
    /// Adaptation rate r (1/s): P_j = r / mean(Y_jᵀ K_d⁻¹ Y_j) along the trajectory.
    #[arg(long, default_value_t = Tuning::default().adaptation, allow_negative_numbers = true)]
    adaptation: f64,
    /// Seed of the sensor noise and the quintic waypoints.
    #[arg(long, default_value_t = 1, value_parser = parse_seed, allow_negative_numbers = true)]
    seed: u64,
    /// Print the summary as one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write the time series to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write PNG and SVG plots into this folder.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Record every this many control cycles in the CSV and plots (default 10; more on runs that
    /// would record over 200 000 samples, so memory stays bounded).
    #[arg(long, value_parser = parse_count, allow_negative_numbers = true)]
    record_every: Option<usize>,
    /// Save the final estimates to this file (atomically).
    #[arg(long, value_name = "FILE")]
    save_estimates: Option<PathBuf>,
    /// Start the adaptive controller from estimates saved by an earlier run.
    #[arg(long, value_name = "FILE")]
    load_estimates: Option<PathBuf>,
}

/// Cycles recorded in the trace when `--record-every` is not given.
const DEFAULT_RECORD_EVERY: usize = 10;

/// A count option (`--substeps`, `--record-every`): a whole number ≥ 1.
fn parse_count(s: &str) -> Result<usize, String> {
    super::whole_in(s, 1, usize::MAX as u64).map(|n| n as usize)
}

fn parse_seed(s: &str) -> Result<u64, String> {
    super::whole_in(s, 0, u64::MAX)
}

impl Options {
    /// The simulation settings these options describe, for an `n`-joint robot.
    fn config(&self, n: usize) -> Result<Config, Box<dyn std::error::Error>> {
        let offset: [f64; 3] =
            self.payload_offset.as_slice().try_into().map_err(|_| {
                format!("--payload-offset needs three numbers x,y,z, got {}", self.payload_offset.len())
            })?;
        let robust = match self.robust {
            RobustArg::None => Robust::None,
            RobustArg::Projection => {
                Robust::Projection { width: self.robust_param.unwrap_or(Robust::PROJECTION_WIDTH) }
            }
            RobustArg::Sigma => Robust::Sigma { rate: self.robust_param.unwrap_or(Robust::SIGMA_RATE) },
            RobustArg::Deadzone => Robust::DeadZone { width: self.robust_param.unwrap_or(0.0) },
        };
        if self.robust_param.is_some() && matches!(self.robust, RobustArg::None) {
            return Err("--robust-param needs --robust projection|sigma|deadzone".into());
        }
        let mut config = Config {
            duration: self.duration,
            rate: self.rate,
            substeps: self.substeps,
            payload: Payload { mass: self.payload_mass, offset },
            estimate_scale: self.estimate_scale,
            initial_estimates: None,
            trajectory: match self.trajectory {
                TrajectoryArg::Multisine => TrajectoryKind::MultiSine,
                TrajectoryArg::Quintic => TrajectoryKind::Quintic,
            },
            noise_q: self.noise_q,
            noise_qd: self.noise_qd,
            torque_limits: self.torque_limits,
            robust,
            tuning: Tuning { lambda: self.lambda, bandwidth: self.bandwidth, adaptation: self.adaptation },
            seed: self.seed,
            record_every: self.record_every.unwrap_or(DEFAULT_RECORD_EVERY),
        };
        if let (Robust::DeadZone { .. }, None) = (config.robust, self.robust_param) {
            config.robust = Robust::DeadZone { width: config.dead_zone_width(n) };
        }
        Ok(config)
    }
}

/// Runs the simulation with `kernel`, with a progress bar on long runs when stdout is a terminal.
fn simulate_with<K: LawKernel + Clone + Send>(robot: &Robot, config: &Config, kernel: &K) -> Result<Outcome, SimError> {
    let bar = (std::io::stdout().is_terminal() && config.cycles() >= PROGRESS_MIN_CYCLES).then(|| {
        let bar = ProgressBar::new(3 * config.cycles() as u64);
        if let Ok(style) = ProgressStyle::with_template("{spinner} simulating {bar:40} {percent:>3}% ({eta} left)") {
            bar.set_style(style);
        }
        bar
    });
    let progress = |cycles: usize| {
        if let Some(bar) = &bar {
            bar.inc(cycles as u64);
        }
    };
    let outcome = simulate::run(robot, config, kernel, &progress);
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    outcome
}

/// Runs the simulation and prints the summary. A robot file that is not built in runs on the
/// numeric reference law (the oracle; slower, same law).
pub fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let args = args.options;
    let built = match args.robot.built() {
        Ok(built) => Some(built),
        Err(RobotArgError::NotBuilt(file)) => {
            eprintln!("note: {file} is not a built-in robot; running the numeric reference law (slower)");
            None
        }
        Err(e) => return Err(e.into()),
    };
    let robot = match built {
        Some(b) => b.robot()?,
        None => args.robot.load()?,
    };
    let mut config = args.config(robot.dof())?;
    config.validate()?;
    if let Some(every) = args.record_every {
        if args.csv.is_none() && args.plot.is_none() {
            return Err("--record-every sets the interval of the --csv and --plot time series; give one of them".into());
        }
        if every >= config.cycles() {
            return Err(format!(
                "--record-every {every} is not shorter than the run ({} control cycles): the time series would hold only the first and last cycle",
                config.cycles()
            )
            .into());
        }
    }
    if let Some(path) = &args.load_estimates {
        config.initial_estimates = Some(estimates::load(path, &robot)?);
    }
    check_outputs(&args)?;
    let outcome = match built {
        Some(b) => simulate_with(&robot, &config, &GeneratedKernel(b))?,
        None => simulate_with(&robot, &config, &ReferenceLaw(robot.clone()))?,
    };
    let (notes, failures) = write_outputs(&args, &outcome, &robot);
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string(&outcome.report)?)?;
    } else {
        write!(stdout, "{}", table(&outcome))?;
        for note in notes {
            writeln!(stdout, "wrote {note}")?;
        }
    }
    for failure in &failures {
        eprintln!("error: {failure}");
    }
    Ok(if failures.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// Checks every output path before the run (parent folders created, the file or folder
/// writable, nothing that is not a regular file replaced), so a bad path fails in a second,
/// not after the whole simulation, and reports every bad path at once.
fn check_outputs(args: &Options) -> Result<(), Box<dyn std::error::Error>> {
    let mut bad = Vec::new();
    for (path, what) in [(&args.csv, "CSV file"), (&args.save_estimates, "estimates file")] {
        if let Some(path) = path
            && let Err(e) = atomic_file::prepare(path)
        {
            bad.push(format!("{}: cannot write the {what}: {e}", path.display()));
        }
    }
    if let Some(dir) = &args.plot {
        let probe = std::fs::create_dir_all(dir).and_then(|()| atomic_file::prepare(&dir.join("plot")));
        if let Err(e) = probe {
            bad.push(format!("{}: cannot write plots there: {e}", dir.display()));
        }
    }
    if bad.is_empty() { Ok(()) } else { Err(bad.join("\nerror: ").into()) }
}

/// Writes every requested output (each atomically), returning what was written and what failed:
/// one failure does not cost the others.
fn write_outputs(args: &Options, outcome: &Outcome, robot: &Robot) -> (Vec<String>, Vec<String>) {
    let (mut notes, mut failures) = (Vec::new(), Vec::new());
    if let Some(path) = &args.csv {
        match atomic_file::write_with(path, |w| outcome.trace.write_csv(w)) {
            Ok(()) => notes.push(format!("time series: {}", path.display())),
            Err(e) => failures.push(format!("{}: cannot write the CSV file: {e}", path.display())),
        }
    }
    if let Some(dir) = &args.plot {
        match crate::plot::write_all(dir, &outcome.trace, &robot.name) {
            Ok(files) => notes.push(format!("plots: {} files in {}", files.len(), dir.display())),
            Err(e) => failures.push(e.to_string()),
        }
    }
    if let Some(path) = &args.save_estimates {
        match estimates::save(path, robot, &outcome.estimates) {
            Ok(()) => notes.push(format!("estimates: {}", path.display())),
            Err(e) => failures.push(e.to_string()),
        }
    }
    (notes, failures)
}

/// The remedy as the table names it.
fn remedy_name(robust: Robust) -> String {
    match robust {
        Robust::None => "plain law".into(),
        Robust::Projection { width } => format!("projection (box ±{width} scales, within the safe changes)"),
        Robust::Sigma { rate } => format!("σ-modification (σ = {rate}/s)"),
        Robust::DeadZone { width } => format!("dead zone (‖s‖ ≤ {width:.3} rad/s)"),
    }
}

/// Why the theory makes no promise about `V` for these settings.
fn no_guarantee(s: &Config) -> &'static str {
    if s.noise_q > 0.0 || s.noise_qd > 0.0 {
        "no guarantee with sensor noise"
    } else if s.torque_limits {
        "no guarantee with torque limits"
    } else if let Robust::Projection { .. } = s.robust {
        "no guarantee: the true parameters lie outside the projection box"
    } else {
        "no guarantee with this remedy"
    }
}

/// The human-readable summary.
fn table(outcome: &Outcome) -> String {
    let r: &Report = &outcome.report;
    let s = &r.settings;
    let mut out = String::new();
    let p = &s.payload;
    let _ = writeln!(
        out,
        "{}: {} s at {} Hz ({} control cycles), plant RK4 × {} per cycle, {} trajectory",
        r.robot,
        r.sim_seconds,
        s.rate,
        r.cycles,
        s.substeps,
        s.trajectory.name()
    );
    let _ = writeln!(
        out,
        "unknown payload {} kg at ({}, {}, {}) m; initial estimates {}; adaptive law: {}",
        p.mass,
        p.offset[0],
        p.offset[1],
        p.offset[2],
        if s.initial_estimates.is_some() { "loaded".to_string() } else { format!("{} × nominal", s.estimate_scale) },
        remedy_name(s.robust)
    );
    let mut extras = Vec::new();
    if s.noise_q > 0.0 || s.noise_qd > 0.0 {
        extras.push(format!("sensor noise σ_q = {} rad, σ_q̇ = {} rad/s (seed {})", s.noise_q, s.noise_qd, s.seed));
    }
    if s.torque_limits {
        extras.push("torques clipped to the robot file's limits".to_string());
    }
    if !extras.is_empty() {
        let _ = writeln!(out, "{}", extras.join("; "));
    }
    let _ = writeln!(
        out,
        "
{:<30}{:>22}{:>22}{:>12}",
        "tracking error ‖q − q_d‖", "first 10 % (mrad)", "last 10 % (mrad)", "peak |τ|"
    );
    let _ = writeln!(out, "{:<30}{:>11}{:>11}{:>11}{:>11}{:>12}", "", "RMS", "max", "RMS", "max", "(N·m)");
    let rows = [
        ("adaptive", &r.adaptive),
        ("PD + gravity (nominal)", &r.pd),
        ("computed torque (nominal)", &r.computed_torque),
    ];
    for (name, c) in rows {
        let _ = writeln!(
            out,
            "  {name:<28}{:>11.3}{:>11.3}{:>11.3}{:>11.3}{:>12.1}{}",
            1e3 * c.rms_first,
            1e3 * c.max_first,
            1e3 * c.rms_last,
            1e3 * c.max_last,
            c.peak_torque,
            if c.saturated_cycles > 0 { format!("  ({} cycles clipped)", c.saturated_cycles) } else { String::new() }
        );
    }
    let ratio = |x: f64| if r.adaptive.rms_last > 0.0 { x / r.adaptive.rms_last } else { f64::INFINITY };
    let _ = writeln!(
        out,
        "last-10 % RMS error: adaptive is {:.1}× lower than PD, {:.1}× lower than computed torque",
        ratio(r.pd.rms_last),
        ratio(r.computed_torque.rms_last)
    );
    let a = &r.adaptation;
    let _ = writeln!(
        out,
        "
adaptation: torque-prediction error ‖Y(â − a)‖ RMS {:.3} N·m (first 10 %) → {:.3} N·m (last 10 %)",
        a.prediction_error_first, a.prediction_error_last
    );
    let _ = writeln!(
        out,
        "            ‖â‖ {:.3} → {:.3} (max {:.3}), ‖â − a‖ {:.3} → {:.3}, largest excursion {:.2} scales",
        a.estimate_norm_start,
        a.estimate_norm_end,
        a.estimate_norm_max,
        a.estimate_error_start,
        a.estimate_error_end,
        a.estimate_excursion_max
    );
    let l = &r.lyapunov;
    let relative = if l.start > 0.0 { l.max_increase / l.start } else { 0.0 };
    let verdict = match (l.applies, relative <= LYAPUNOV_TOLERANCE) {
        (true, true) => "non-increasing up to integration error, as the theory says",
        (true, false) => "INCREASED beyond integration error",
        (false, _) => no_guarantee(s),
    };
    let _ = writeln!(
        out,
        "Lyapunov V = ½sᵀHs + ½ãᵀP⁻¹ã: start {:.4e}, end {:.4e}, largest increase {:.2e} ({:.1e} V(0)): {verdict}",
        l.start, l.end, l.max_increase, relative
    );
    let _ = writeln!(
        out,
        "
wall time {:.2} s for 3 × {} s simulated ({:.1}× real time)",
        r.wall_seconds,
        r.sim_seconds,
        3.0 * r.sim_seconds / r.wall_seconds.max(1e-9)
    );
    out
}
