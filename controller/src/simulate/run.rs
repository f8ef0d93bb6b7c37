//! The simulation run: setting up the true robot, gains and controllers from a [`Config`],
//! the closed loop of each controller, and the gathering of the [`Report`] and [`Trace`].

use std::time::Instant;

use crate::inertia::PARAMS_PER_LINK;
use crate::law::{InputBlock, LawInput, LawKernel, LawOutput};
use crate::model::Robot;

use super::config::{Config, Robust};
use super::gains::Gains;
use super::lyapunov::Lyapunov;
use super::noise::SensorNoise;
use super::plant::{Plant, with_payload};
use super::report::{AdaptationReport, LyapunovReport, Report, TrackingStats, WindowStats, Windows};
use super::trace::{AdaptationSeries, Series, Trace};
use super::trajectory::Trajectory;
use crate::control::{AdaptiveController, ComputedTorque, Controller, Desired, PdGravity, Remedy, SetupError};

/// Why a simulation could not be run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error("invalid setting: {0}")]
    Config(String),
    /// The kernel does not fit the robot.
    #[error("the law kernel is for {kernel} joints, robot `{robot}` has {dof}")]
    Kernel {
        /// Joints of the kernel.
        kernel: usize,
        /// The robot.
        robot: String,
        /// Its joints.
        dof: usize,
    },
    /// A controller could not be built.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A closed loop blew up (the plant state is no longer finite).
    #[error("the {controller} closed loop diverged at t = {t:.3} s ({cause}); try lower gains or a higher rate")]
    Diverged {
        /// Which controller.
        controller: &'static str,
        /// Simulated time of the failure (s).
        t: f64,
        /// What the controller rejected.
        cause: String,
    },
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The summary.
    pub report: Report,
    /// The recorded time series.
    pub trace: Trace,
    /// The adaptive controller's final estimates (for `--save-estimates`).
    pub estimates: Vec<f64>,
}

/// Control ticks between progress reports.
const PROGRESS_CHUNK: usize = 1000;

/// What every closed loop of a run shares.
struct Setup<'a> {
    config: &'a Config,
    truth: &'a Robot,
    trajectory: &'a Trajectory,
    limits: Vec<Option<f64>>,
    start: Desired,
    windows: Windows,
    progress: &'a (dyn Fn(usize) + Sync),
}

impl Setup<'_> {
    /// Whether tick `k` is sampled into the trace (every [`Config::record_interval`]-th, and
    /// the last).
    fn recorded(&self, k: usize) -> bool {
        k.is_multiple_of(self.config.record_interval()) || k + 1 == self.windows.cycles
    }
}

/// Extra measurements taken after each control step, before the plant moves on.
trait Observer<C> {
    /// After the step of tick `k`, with the true state and the desired motion; `record` when
    /// the tick is sampled into the trace.
    fn after(&mut self, ctl: &C, plant: &Plant, desired: &Desired, k: usize, record: bool);
}

/// No extra measurements (the baselines).
struct Nothing;

impl<C> Observer<C> for Nothing {
    fn after(&mut self, _: &C, _: &Plant, _: &Desired, _: usize, _: bool) {}
}

/// What the closed loop of one controller produced.
struct Loop {
    stats: TrackingStats,
    series: Series,
}

/// Runs one controller in closed loop on its own plant.
fn closed_loop<C: Controller>(
    setup: &Setup,
    name: &'static str,
    ctl: &mut C,
    observer: &mut impl Observer<C>,
) -> Result<Loop, SimError> {
    let config = setup.config;
    let n = setup.truth.dof();
    let period = config.period();
    let mut plant = Plant::new(setup.truth.clone(), &setup.start.q, &setup.start.qd);
    let mut noise = SensorNoise::new(config.seed, config.noise_q, config.noise_qd);
    let mut desired = Desired::zeros(n);
    let (mut q_meas, mut qd_meas) = (vec![0.0; n], vec![0.0; n]);
    let (mut error, mut applied) = (vec![0.0; n], vec![0.0; n]);
    let mut stats = TrackingStats::new(n, setup.windows);
    let mut series = Series::default();
    let mut done = 0;
    for k in 0..setup.windows.cycles {
        let t = k as f64 * period;
        let record = setup.recorded(k);
        setup.trajectory.eval(t, &mut desired);
        noise.measure(plant.q(), plant.qd(), &mut q_meas, &mut qd_meas);
        let tau = ctl.step(&q_meas, &qd_meas, &desired, period).map_err(|e| SimError::Diverged {
            controller: name,
            t,
            cause: e.to_string(),
        })?;
        let mut saturated = false;
        for i in 0..n {
            error[i] = plant.q()[i] - desired.q[i];
            applied[i] = match setup.limits[i] {
                Some(limit) if config.torque_limits => tau[i].clamp(-limit, limit),
                _ => tau[i],
            };
            saturated |= applied[i] != tau[i];
        }
        stats.add(k, &error, tau, saturated);
        if record {
            series.error.push(error.clone());
            series.tau.push(tau.to_vec());
        }
        observer.after(ctl, &plant, &desired, k, record);
        plant.advance(&applied, period, config.substeps);
        if (k + 1).is_multiple_of(PROGRESS_CHUNK) {
            (setup.progress)(PROGRESS_CHUNK);
            done += PROGRESS_CHUNK;
        }
    }
    (setup.progress)(setup.windows.cycles - done);
    if !plant.is_finite() {
        let t = config.duration;
        return Err(SimError::Diverged { controller: name, t, cause: "the plant state is not finite".into() });
    }
    Ok(Loop { stats, series })
}

/// The adaptive run's extra measurements: `V`, the torque-prediction error (by a second
/// kernel run with the true parameters), and the estimates.
struct Learning<K> {
    kernel: K,
    input: LawInput,
    output: LawOutput,
    truth: Vec<f64>,
    lambda: Vec<f64>,
    s: Vec<f64>,
    lyapunov: Lyapunov,
    windows: Windows,
    prediction_first: WindowStats,
    prediction_last: WindowStats,
    norm_max: f64,
    initial: Vec<f64>,
    scale: Vec<f64>,
    excursion_max: f64,
    series: AdaptationSeries,
}

impl<K: LawKernel> Learning<K> {
    fn new(kernel: K, gains: &Gains, initial: &[f64], truth: &[f64], windows: Windows) -> Learning<K> {
        let n = gains.lambda.len();
        Learning {
            kernel,
            input: LawInput::zeros(n),
            output: LawOutput::zeros(n),
            truth: truth.to_vec(),
            lambda: gains.lambda.clone(),
            s: vec![0.0; n],
            lyapunov: Lyapunov::new(&gains.p, truth),
            windows,
            prediction_first: WindowStats::default(),
            prediction_last: WindowStats::default(),
            norm_max: 0.0,
            initial: initial.to_vec(),
            scale: gains.param_scale.clone(),
            excursion_max: 0.0,
            series: AdaptationSeries::default(),
        }
    }
}

/// Euclidean norm.
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl<K: LawKernel> Observer<AdaptiveController<K>> for Learning<K> {
    /// `V(x_k, â_k)` with the estimates the step just computed (those its torque used), and the
    /// prediction error `‖Y_k â_k − Y_k a‖` from a kernel run with the true parameters.
    fn after(&mut self, ctl: &AdaptiveController<K>, plant: &Plant, desired: &Desired, k: usize, record: bool) {
        let (q, qd) = (plant.q(), plant.qd());
        for i in 0..self.s.len() {
            self.s[i] = (qd[i] - desired.qd[i]) + self.lambda[i] * (q[i] - desired.q[i]);
        }
        let v = self.lyapunov.value(plant.robot(), q, &self.s, ctl.estimates());
        self.lyapunov.record(v);
        self.norm_max = self.norm_max.max(norm(ctl.estimates()));
        for ((a, a0), scale) in ctl.estimates().iter().zip(&self.initial).zip(&self.scale) {
            self.excursion_max = self.excursion_max.max((a - a0).abs() / scale);
        }
        self.input.as_mut_slice().copy_from_slice(ctl.input().as_slice());
        self.input.get_mut(InputBlock::AHat).copy_from_slice(&self.truth);
        self.kernel.run(&self.input, &mut self.output);
        let err = ctl.tau().iter().zip(self.output.tau()).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
        if self.windows.first(k) {
            self.prediction_first.add(&[err]);
        }
        if self.windows.last(k) {
            self.prediction_last.add(&[err]);
        }
        if record {
            self.series.lyapunov.push(v);
            self.series.estimates.push(ctl.estimates().to_vec());
            self.series.prediction_error.push(err);
        }
    }
}

/// The controller-level remedy for `robust` about the prior `a0`, and whether its bounds (if
/// any) hold the true parameters.
fn remedy(robust: Robust, a0: &[f64], gains: &Gains, truth: &[f64]) -> (Remedy, bool) {
    match robust {
        Robust::None => (Remedy::None, true),
        Robust::Projection { width } => {
            let nonnegative = |j: usize| matches!(j % PARAMS_PER_LINK, 0..=2 | 9);
            let half = |j: usize| (width * gains.param_scale[j]).min(gains.safe_change[j]);
            let lower: Vec<f64> = (0..a0.len())
                .map(|j| {
                    let lo = a0[j] - half(j);
                    if nonnegative(j) { lo.max(0.0) } else { lo }
                })
                .collect();
            let upper: Vec<f64> = (0..a0.len()).map(|j| (a0[j] + half(j)).max(lower[j])).collect();
            let holds = (0..a0.len()).all(|j| lower[j] <= truth[j] && truth[j] <= upper[j]);
            (Remedy::Projection { lower, upper }, holds)
        }
        Robust::Sigma { rate } => (Remedy::Sigma { rate, anchor: a0.to_vec() }, false),
        Robust::DeadZone { width } => (Remedy::DeadZone { width }, false),
    }
}

impl<K: LawKernel> AdaptiveController<K> {
    /// The adaptive controller `arcgen simulate` runs for `robot` at control period `period` (s)
    /// with its default settings: gains from the nominal model along the default multi-sine
    /// ([`Gains::for_robot`] with [`super::Tuning::default`]), estimates starting at the robot
    /// file's parameters, and the default projection remedy about them. What the C API's
    /// `arcgen_controller_new` and Python's `arcgen.Controller(robot)` build.
    pub fn with_defaults(kernel: K, robot: &Robot, period: f64) -> Result<AdaptiveController<K>, SetupError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(SetupError::Period(period));
        }
        let config = Config::default();
        let trajectory = Trajectory::new(config.trajectory, robot, config.duration, config.seed);
        let gains = Gains::for_robot(robot, &trajectory, config.duration, period, &config.tuning);
        let a0 = robot.params();
        let (remedy, _) = remedy(config.robust, &a0, &gains, &a0);
        AdaptiveController::new(kernel, &gains, &a0, remedy)
    }
}

/// Joins a scoped thread, passing a panic on.
fn join<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// Simulates `robot` (the controller's nominal model; the plant adds the payload) under the
/// adaptive controller, PD with gravity compensation and computed torque, all run by `kernel`.
/// `progress` is told the number of control cycles completed, in chunks, from all three runs
/// (`3 × config.cycles()` in total).
pub fn run<K: LawKernel + Clone + Send>(
    robot: &Robot,
    config: &Config,
    kernel: &K,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Outcome, SimError> {
    config.validate().map_err(SimError::Config)?;
    let n = robot.dof();
    if kernel.dof() != n {
        return Err(SimError::Kernel { kernel: kernel.dof(), robot: robot.name.clone(), dof: n });
    }
    let truth_robot = with_payload(robot, &config.payload);
    let truth = truth_robot.params();
    let model: Vec<f64> = robot.params().iter().map(|a| config.estimate_scale * a).collect();
    let initial = config.initial_estimates.clone().unwrap_or_else(|| model.clone());
    if initial.len() != model.len() {
        return Err(SetupError::Length {
            dof: n,
            what: "initial estimates",
            expected: model.len(),
            got: initial.len(),
        }
        .into());
    }
    let trajectory = Trajectory::new(config.trajectory, robot, config.duration, config.seed);
    let gains = Gains::for_robot(robot, &trajectory, config.duration, config.period(), &config.tuning);
    let (remedy, bounds_hold) = remedy(config.robust, &initial, &gains, &truth);
    let mut start = Desired::zeros(n);
    trajectory.eval(0.0, &mut start);
    let setup = Setup {
        config,
        truth: &truth_robot,
        trajectory: &trajectory,
        limits: robot.links.iter().map(|l| l.limits.tau).collect(),
        start,
        windows: Windows::new(config.cycles()),
        progress,
    };
    let mut adaptive = AdaptiveController::new(kernel.clone(), &gains, &initial, remedy)?;
    let mut pd = PdGravity::new(kernel.clone(), &gains, &model)?;
    let mut ct = ComputedTorque::new(kernel.clone(), &gains, &model)?;
    let mut learning = Learning::new(kernel.clone(), &gains, &initial, &truth, setup.windows);
    let clock = Instant::now();
    let (a, p, c) = std::thread::scope(|scope| {
        let setup = &setup;
        let (adaptive, learning, pd, ct) = (&mut adaptive, &mut learning, &mut pd, &mut ct);
        let a = scope.spawn(move || closed_loop(setup, "adaptive", adaptive, learning));
        let p = scope.spawn(move || closed_loop(setup, "PD", pd, &mut Nothing));
        let c = scope.spawn(move || closed_loop(setup, "computed-torque", ct, &mut Nothing));
        (join(a), join(p), join(c))
    });
    let wall_seconds = clock.elapsed().as_secs_f64();
    let (a, p, c) = (a?, p?, c?);

    let estimates = adaptive.estimates().to_vec();
    let distance = |x: &[f64]| x.iter().zip(&truth).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    let adaptation = AdaptationReport {
        prediction_error_first: learning.prediction_first.rms(),
        prediction_error_last: learning.prediction_last.rms(),
        estimate_norm_start: norm(&initial),
        estimate_norm_end: norm(&estimates),
        estimate_norm_max: learning.norm_max.max(norm(&estimates)),
        estimate_error_start: distance(&initial),
        estimate_error_end: distance(&estimates),
        estimate_excursion_max: learning.excursion_max,
    };
    let applies = config.ideal() && bounds_hold;
    let report = Report {
        robot: robot.name.clone(),
        adaptive: a.stats.report(),
        pd: p.stats.report(),
        computed_torque: c.stats.report(),
        adaptation,
        lyapunov: LyapunovReport::new(learning.lyapunov.summary(), applies),
        cycles: config.cycles(),
        sim_seconds: config.cycles() as f64 * config.period(),
        wall_seconds,
        settings: config.clone(),
    };
    let mut desired = Desired::zeros(n);
    let mut trace = Trace { truth, ..Trace::default() };
    for k in (0..config.cycles()).filter(|&k| setup.recorded(k)) {
        let t = k as f64 * config.period();
        setup.trajectory.eval(t, &mut desired);
        trace.t.push(t);
        trace.desired.push(desired.q.clone());
    }
    trace.adaptive = a.series;
    trace.pd = p.series;
    trace.computed_torque = c.series;
    trace.adaptation = learning.series;
    Ok(Outcome { report, trace, estimates })
}
