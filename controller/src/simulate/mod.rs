//! Closed-loop simulation of the adaptive controller on the true plant, against PD and computed
//! torque (`arcgen simulate`). This module owns the run: it builds the true robot, the gains and
//! the three controllers, runs each in closed loop on its own copy of the plant (in parallel
//! threads; the runs are independent and deterministic) and gathers the [`Report`] and
//! [`Trace`].
//!
//! Each control tick `k` (time `t = k T`): evaluate the desired motion, measure the true state
//! (plus seeded Gaussian noise, if any), run the controller, optionally clip the torque to the
//! robot file's limits, and hold it while the plant advances by `T` in RK4 sub-steps.
//!
//! - [`plant`]: the true robot (nominal + payload), RK4 on ABA, zero-order hold.
//! - [`trajectory`]: multi-sine and quintic desired motion with exact derivatives.
//! - the controllers themselves live in [`crate::control`] (re-exported here).
//! - [`gains`]: `Λ`, `K_d`, `P` from the nominal model.
//! - [`noise`]: seeded Gaussian sensor noise.
//! - [`lyapunov`]: `V = ½ sᵀHs + ½ ãᵀP⁻¹ã` along the run.
//! - [`report`], [`trace`]: statistics, the JSON summary, the time series and CSV.
//! - [`config`]: the settings and their defaults; [`estimates`]: saving and loading `â`.

pub mod config;
pub mod estimates;
pub mod gains;
pub mod lyapunov;
pub mod noise;
pub mod plant;
pub mod report;
pub mod trace;
pub mod trajectory;

mod run;

pub use crate::control::{
    AdaptiveController, ComputedTorque, Controller, Desired, PdGravity, Remedy, SetupError, StepError,
};
pub use config::{Config, Robust};
pub use gains::{Gains, Tuning};
pub use plant::{Payload, Plant};
pub use report::Report;
pub use run::{Outcome, SimError, run};
pub use trace::Trace;
pub use trajectory::{Trajectory, TrajectoryKind};
