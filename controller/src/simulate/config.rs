//! The settings of a simulation run, with their defaults (the README's main job: PUMA 560,
//! 20 s, 1 kHz, a 2.5 kg payload 0.1 m out on the flange axis) and their validation.

use serde::Serialize;

use super::gains::Tuning;
use super::plant::Payload;
use super::trajectory::TrajectoryKind;

/// The robustness remedy of the adaptive law, as chosen by the user (see
/// [`crate::control::Remedy`] for the laws and their references).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Robust {
    /// The plain law.
    None,
    /// Box projection: `â_j ∈ a₀_j ± min(width · scale_j, safe_j)`, masses and the diagonal
    /// inertias `≥ 0` (see [`super::Gains`] for the scales and safe changes).
    Projection {
        /// Half-width of the box in units of each parameter's scale.
        width: f64,
    },
    /// σ-modification: leakage towards the initial estimates at `rate` (1/s).
    Sigma {
        /// `σ` (1/s).
        rate: f64,
    },
    /// Dead zone: no adaptation while `‖s‖ ≤ width` (rad/s).
    #[serde(rename = "deadzone")]
    DeadZone {
        /// `δ` (rad/s).
        width: f64,
    },
}

impl Robust {
    /// Default box half-width of [`Robust::Projection`] (parameter scales).
    pub const PROJECTION_WIDTH: f64 = 3.0;
    /// Default `σ` of [`Robust::Sigma`] (1/s).
    pub const SIGMA_RATE: f64 = 0.5;
    /// Smallest default `δ` of [`Robust::DeadZone`] (rad/s); see [`Config::dead_zone_width`].
    pub const DEAD_ZONE_WIDTH: f64 = 0.05;
}

/// Everything that defines a run besides the robot and the kernel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Config {
    /// Simulated time (s).
    pub duration: f64,
    /// Control rate (Hz).
    pub rate: f64,
    /// RK4 steps of the plant per control period.
    pub substeps: usize,
    /// The payload the controller does not know.
    pub payload: Payload,
    /// Initial estimates (and the baselines' model) as a multiple of the nominal parameters.
    pub estimate_scale: f64,
    /// Initial estimates of the adaptive controller instead of `estimate_scale ×` nominal
    /// (e.g. loaded from an earlier run); the baselines keep the scaled nominal model. JSON
    /// tells only whether they were given, as `initial_estimates_given`.
    #[serde(rename = "initial_estimates_given", serialize_with = "given")]
    pub initial_estimates: Option<Vec<f64>>,
    /// The desired trajectory.
    pub trajectory: TrajectoryKind,
    /// Standard deviation of the position noise (rad or m).
    pub noise_q: f64,
    /// Standard deviation of the velocity noise (rad/s or m/s).
    pub noise_qd: f64,
    /// Clip commanded torques to the robot file's limits.
    pub torque_limits: bool,
    /// Robustness remedy of the adaptive law.
    pub robust: Robust,
    /// Gain tuning.
    pub tuning: Tuning,
    /// Seed of the sensor noise and of the quintic waypoints.
    pub seed: u64,
    /// Record every this many control ticks in the trace.
    pub record_every: usize,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            duration: 20.0,
            rate: 1000.0,
            substeps: 2,
            payload: Payload { mass: 2.5, offset: [0.0, 0.0, 0.1] },
            estimate_scale: 1.0,
            initial_estimates: None,
            trajectory: TrajectoryKind::MultiSine,
            noise_q: 0.0,
            noise_qd: 0.0,
            torque_limits: false,
            robust: Robust::Projection { width: Robust::PROJECTION_WIDTH },
            tuning: Tuning::default(),
            seed: 1,
            record_every: 10,
        }
    }
}

/// Serialises an optional vector as whether it is there.
fn given<S: serde::Serializer>(v: &Option<Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_bool(v.is_some())
}

/// Largest number of control cycles a run may have: 10⁸, some 28 hours of simulated time at
/// 1 kHz and about an hour and a half of computing for the three runs on a 2-core machine.
pub const MAX_CYCLES: f64 = 1e8;
/// Largest number of RK4 steps of the plant per control cycle.
pub const MAX_SUBSTEPS: usize = 1000;
/// Largest number of plant steps a run may take in all (cycles × substeps).
pub const MAX_PLANT_STEPS: f64 = 1e9;
/// Most samples a run records (per controller) for the CSV and the plots: a longer run records
/// less often (see [`Config::record_interval`]), so memory stays bounded (about 100 MB).
pub const MAX_RECORDED: usize = 200_000;

impl Config {
    /// Number of control cycles.
    pub fn cycles(&self) -> usize {
        (self.duration * self.rate).round() as usize
    }

    /// The control cycles between recorded samples: `record_every`, or more when the run would
    /// record over [`MAX_RECORDED`] samples.
    pub fn record_interval(&self) -> usize {
        self.record_every.max(self.cycles().div_ceil(MAX_RECORDED))
    }

    /// The control period (s).
    pub fn period(&self) -> f64 {
        1.0 / self.rate
    }

    /// Whether the theory promises a non-increasing Lyapunov function (before checking that a
    /// projection's bounds hold the true parameters).
    pub fn ideal(&self) -> bool {
        self.noise_q == 0.0 && self.noise_qd == 0.0 && !self.torque_limits
    }

    /// The RMS of `‖s‖` that the sensor noise alone causes on an `n`-joint robot:
    /// `sqrt(n (σ_q̇² + λ² σ_q²))`.
    pub fn noise_floor(&self, n: usize) -> f64 {
        (n as f64 * (self.noise_qd.powi(2) + (self.tuning.lambda * self.noise_q).powi(2))).sqrt()
    }

    /// The default dead-zone width: three times the noise floor of `‖s‖`, at least
    /// [`Robust::DEAD_ZONE_WIDTH`] (a dead zone is only useful above the noise).
    pub fn dead_zone_width(&self, n: usize) -> f64 {
        (3.0 * self.noise_floor(n)).max(Robust::DEAD_ZONE_WIDTH)
    }

    /// Checks every setting; the message names the setting.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 { Ok(()) } else { Err(format!("{name} must be positive and finite, not {x}")) }
        };
        let non_negative = |name: &str, x: f64| {
            if x.is_finite() && x >= 0.0 { Ok(()) } else { Err(format!("{name} must be finite and ≥ 0, not {x}")) }
        };
        positive("duration", self.duration)?;
        positive("rate", self.rate)?;
        if self.cycles() == 0 {
            return Err(format!("duration {} s at {} Hz is less than one control cycle", self.duration, self.rate));
        }
        if self.duration * self.rate > MAX_CYCLES {
            return Err(format!(
                "duration × rate = {:e} control cycles is more than {MAX_CYCLES:e}",
                self.duration * self.rate
            ));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(format!("substeps must be between 1 and {MAX_SUBSTEPS}, not {}", self.substeps));
        }
        if self.duration * self.rate * self.substeps as f64 > MAX_PLANT_STEPS {
            return Err(format!(
                "duration × rate × substeps = {:e} plant steps is more than {MAX_PLANT_STEPS:e}",
                self.duration * self.rate * self.substeps as f64
            ));
        }
        if self.record_every == 0 {
            return Err("record interval must be at least 1 control cycle".into());
        }
        non_negative("payload mass", self.payload.mass)?;
        if self.payload.mass > crate::model::MAX_MASS {
            return Err(format!("payload mass {} kg is more than {:e} kg", self.payload.mass, crate::model::MAX_MASS));
        }
        if let Some(x) = self.payload.offset.iter().find(|x| !x.is_finite() || x.abs() > crate::model::MAX_LENGTH) {
            return Err(format!("payload offset {x} m must be finite and within {:e} m", crate::model::MAX_LENGTH));
        }
        non_negative("estimate scale", self.estimate_scale)?;
        non_negative("position noise", self.noise_q)?;
        non_negative("velocity noise", self.noise_qd)?;
        positive("lambda", self.tuning.lambda)?;
        positive("bandwidth", self.tuning.bandwidth)?;
        positive("adaptation rate", self.tuning.adaptation)?;
        match self.robust {
            Robust::None => Ok(()),
            Robust::Projection { width } => positive("projection width", width),
            Robust::Sigma { rate } => non_negative("sigma", rate),
            Robust::DeadZone { width } => non_negative("dead-zone width", width),
        }
    }
}
