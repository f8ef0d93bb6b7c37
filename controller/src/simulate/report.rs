//! What a run reports: tracking-error statistics over the first and last 10 % of the run, peak
//! torques, the adaptation's torque-prediction error and estimate norms, the Lyapunov check, and
//! the settings, all serialisable to JSON.

use serde::Serialize;

use super::config::Config;
use super::lyapunov::LyapunovSummary;

/// Fraction of the run in the "first" and "last" windows.
pub const WINDOW_FRACTION: f64 = 0.1;

/// The windows of an `cycles`-tick run: `[0, w)` and `[cycles − w, cycles)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Windows {
    /// Ticks in each window.
    pub width: usize,
    /// Ticks in the run.
    pub cycles: usize,
}

impl Windows {
    /// The windows of a run of `cycles` ticks (each at least one tick wide).
    pub fn new(cycles: usize) -> Windows {
        Windows { width: ((WINDOW_FRACTION * cycles as f64).round() as usize).clamp(1, cycles.max(1)), cycles }
    }

    /// Whether tick `k` is in the first window.
    pub fn first(&self, k: usize) -> bool {
        k < self.width
    }

    /// Whether tick `k` is in the last window.
    pub fn last(&self, k: usize) -> bool {
        k + self.width >= self.cycles
    }
}

/// RMS and maximum of a vector-valued signal's Euclidean norm over one window, and the RMS of
/// each component.
#[derive(Clone, Debug, Default)]
pub struct WindowStats {
    sum_sq: f64,
    per_sq: Vec<f64>,
    max: f64,
    count: usize,
}

impl WindowStats {
    /// Adds one sample.
    pub fn add(&mut self, v: &[f64]) {
        if self.per_sq.len() != v.len() {
            self.per_sq = vec![0.0; v.len()];
        }
        let sq: f64 = v.iter().map(|x| x * x).sum();
        for (acc, x) in self.per_sq.iter_mut().zip(v) {
            *acc += x * x;
        }
        self.sum_sq += sq;
        self.max = self.max.max(sq.sqrt());
        self.count += 1;
    }

    /// `sqrt(mean ‖v‖²)`.
    pub fn rms(&self) -> f64 {
        if self.count == 0 { 0.0 } else { (self.sum_sq / self.count as f64).sqrt() }
    }

    /// `max ‖v‖`.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// RMS of each component.
    pub fn rms_per_component(&self) -> Vec<f64> {
        let n = self.count.max(1) as f64;
        self.per_sq.iter().map(|s| (s / n).sqrt()).collect()
    }
}

/// The tracking statistics of one controller, accumulated tick by tick.
#[derive(Clone, Debug)]
pub struct TrackingStats {
    windows: Windows,
    first: WindowStats,
    last: WindowStats,
    peak_tau: Vec<f64>,
    saturated: usize,
}

impl TrackingStats {
    /// Empty statistics for an `n`-joint run with these windows.
    pub fn new(n: usize, windows: Windows) -> TrackingStats {
        TrackingStats {
            windows,
            first: WindowStats::default(),
            last: WindowStats::default(),
            peak_tau: vec![0.0; n],
            saturated: 0,
        }
    }

    /// Adds tick `k`: tracking error `e = q − q_d`, commanded torque, and whether a torque limit
    /// clipped it.
    pub fn add(&mut self, k: usize, error: &[f64], tau: &[f64], saturated: bool) {
        if self.windows.first(k) {
            self.first.add(error);
        }
        if self.windows.last(k) {
            self.last.add(error);
        }
        for (peak, t) in self.peak_tau.iter_mut().zip(tau) {
            *peak = peak.max(t.abs());
        }
        self.saturated += usize::from(saturated);
    }

    /// The report.
    pub fn report(&self) -> ControllerReport {
        ControllerReport {
            rms_first: self.first.rms(),
            max_first: self.first.max(),
            rms_last: self.last.rms(),
            max_last: self.last.max(),
            rms_last_per_joint: self.last.rms_per_component(),
            peak_torque: self.peak_tau.iter().copied().fold(0.0, f64::max),
            peak_torque_per_joint: self.peak_tau.clone(),
            saturated_cycles: self.saturated,
        }
    }
}

/// One controller's tracking performance. Errors are `‖q − q_d‖` over the joints (rad, or m for
/// prismatic joints) of the true state at the control ticks.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerReport {
    /// RMS error over the first 10 % of the run.
    pub rms_first: f64,
    /// Largest error over the first 10 %.
    pub max_first: f64,
    /// RMS error over the last 10 %.
    pub rms_last: f64,
    /// Largest error over the last 10 %.
    pub max_last: f64,
    /// RMS error of each joint over the last 10 %.
    pub rms_last_per_joint: Vec<f64>,
    /// Largest commanded `|τ_i|` over all joints and the whole run (N·m or N).
    pub peak_torque: f64,
    /// Largest commanded `|τ_i|` of each joint.
    pub peak_torque_per_joint: Vec<f64>,
    /// Control cycles in which a torque limit clipped the command (0 without limits).
    pub saturated_cycles: usize,
}

/// How well the adaptive controller learned.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdaptationReport {
    /// RMS over the first 10 % of the torque-prediction error `‖Y (â − a)‖`, the difference
    /// between the model torque `Y â` and the true robot's `Y a = H q̈_r + C q̇_r + g` (N·m).
    pub prediction_error_first: f64,
    /// The same over the last 10 %.
    pub prediction_error_last: f64,
    /// `‖â‖` at the start.
    pub estimate_norm_start: f64,
    /// `‖â‖` at the end.
    pub estimate_norm_end: f64,
    /// Largest `‖â‖` during the run.
    pub estimate_norm_max: f64,
    /// `‖â − a‖` at the start (`a` the true parameters, payload included).
    pub estimate_error_start: f64,
    /// `‖â − a‖` at the end.
    pub estimate_error_end: f64,
    /// Largest `|â_j(t) − â_j(0)| / scale_j` over the run and the parameters: how far any
    /// estimate wandered, in units of its scale (see [`super::Gains::param_scale`]).
    pub estimate_excursion_max: f64,
}

/// The Lyapunov check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LyapunovReport {
    /// `V(0)`.
    pub start: f64,
    /// `V` at the end.
    pub end: f64,
    /// Largest rise of `V` above its running minimum.
    pub max_increase: f64,
    /// Whether the theory promises a non-increasing `V` for this run: no noise, no torque
    /// limits, and the plain law or a projection whose bounds hold the true parameters.
    pub applies: bool,
}

impl LyapunovReport {
    /// The report from a summary.
    pub fn new(summary: LyapunovSummary, applies: bool) -> LyapunovReport {
        LyapunovReport { start: summary.start, end: summary.end, max_increase: summary.max_increase, applies }
    }
}

/// The summary of one `arcgen simulate` run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Robot name.
    pub robot: String,
    /// The adaptive controller.
    pub adaptive: ControllerReport,
    /// PD with (nominal) gravity compensation.
    pub pd: ControllerReport,
    /// Computed torque with the nominal model.
    pub computed_torque: ControllerReport,
    /// The adaptive controller's learning.
    pub adaptation: AdaptationReport,
    /// `V = ½ sᵀHs + ½ ãᵀP⁻¹ã` of the adaptive run.
    pub lyapunov: LyapunovReport,
    /// Control cycles per controller.
    pub cycles: usize,
    /// Simulated time (s).
    pub sim_seconds: f64,
    /// Wall-clock time of the three simulations (s).
    pub wall_seconds: f64,
    /// What was simulated.
    pub settings: Config,
}
