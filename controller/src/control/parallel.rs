//! The adaptive controller on several cores: [`AdaptiveController`](super::AdaptiveController)'s law, rule and safe
//! torque, run by an [`Executor`] that keeps the estimates resident on the workers that own
//! them (each worker integrates its own links' `â_k` mid-cycle, so `â` and `ȧ` never cross
//! cores, and one pass of the law gives both `ȧ` and the torque with the updated estimates).
//!
//! Bit for bit [`AdaptiveController`](super::AdaptiveController) running the generated kernel (`step`), whatever the
//! schedule: the tasks compute the same arithmetic, and both apply [`Adaptation::update`]
//! (`tests/parallel_control.rs` checks torques and estimates every cycle).

use crate::executor::{Config, Executor};
use crate::law::{LawInput, LawKernel, LawOutput};
use crate::schedule::Schedule;
use crate::simulate::Gains;
use crate::taskgraph::GeneratedGraph;

use super::adaptive::{Adaptation, Remedy, Tick};
use super::{Controller, Desired, LawCycle, SetupError, StepError, check_len, s_norm};

/// The executor as the law kernel of a [`LawCycle`]: a plain `run` uses the resident
/// estimates and leaves them alone (what the safe torque needs); the first failure is kept.
#[derive(Debug)]
struct ExecutorKernel {
    executor: Executor,
    failure: Option<String>,
}

impl LawKernel for ExecutorKernel {
    fn dof(&self) -> usize {
        self.executor.graph().dof
    }

    fn run(&mut self, input: &LawInput, out: &mut LawOutput) {
        if let Err(e) = self.executor.step(input, out) {
            out.as_mut_slice().fill(0.0);
            self.failure.get_or_insert_with(|| e.to_string());
        }
    }
}

/// The Slotine–Li adaptive controller run in parallel, with resident estimates (see the module
/// documentation). Same [`Controller`] contract as [`AdaptiveController`](super::AdaptiveController).
#[derive(Debug)]
pub struct ParallelAdaptiveController {
    cycle: LawCycle<ExecutorKernel>,
    tau: Vec<f64>,
    rule: Adaptation,
    has_rate: bool,
}

impl ParallelAdaptiveController {
    /// The controller on `graph` (a graph whose tasks host the estimate updates: the `links`
    /// preset) as `schedule` places it, with `gains`, initial `estimates` (ten per link) and
    /// `remedy`.
    ///
    /// # Errors
    /// A gain, estimate or remedy vector that does not fit (as [`AdaptiveController::new`](super::AdaptiveController::new)), or
    /// an executor that cannot be built ([`SetupError::Executor`]).
    pub fn new(
        graph: &'static GeneratedGraph,
        schedule: &Schedule,
        config: Config,
        gains: &Gains,
        estimates: &[f64],
        remedy: Remedy,
    ) -> Result<ParallelAdaptiveController, SetupError> {
        let n = graph.dof;
        check_len(n, "estimates", estimates, 10 * n)?;
        let rule = Adaptation::new(remedy, estimates.len())?;
        let executor = Executor::with_estimates(graph, schedule, config, rule.clone(), estimates)
            .map_err(|e| SetupError::Executor(e.to_string()))?;
        let cycle = LawCycle::new(ExecutorKernel { executor, failure: None }, gains, &gains.p, estimates)?;
        Ok(ParallelAdaptiveController { cycle, tau: vec![0.0; n], rule, has_rate: false })
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.cycle.dof()
    }

    /// A copy of the current estimates `â`, gathered from the workers that own them.
    pub fn estimates(&self) -> Vec<f64> {
        self.cycle.kernel().executor.estimates().expect("the executor was built with resident estimates")
    }

    /// Replaces the estimates (ten per link); the integration restarts at the next cycle.
    pub fn set_estimates(&mut self, estimates: &[f64]) -> Result<(), SetupError> {
        check_len(self.dof(), "estimates", estimates, 10 * self.dof())?;
        let executor = &mut self.cycle.kernel_mut().executor;
        executor.set_estimates(estimates).map_err(|e| SetupError::Executor(e.to_string()))?;
        self.has_rate = false;
        Ok(())
    }

    /// The executor (its schedule, threads and pinning).
    pub fn executor(&self) -> &Executor {
        &self.cycle.kernel().executor
    }

    /// The error of a failed executor run, if the last cycle had one.
    fn take_failure(&mut self) -> Result<(), StepError> {
        match self.cycle.kernel_mut().failure.take() {
            Some(message) => Err(StepError::Executor(message)),
            None => Ok(()),
        }
    }
}

impl Controller for ParallelAdaptiveController {
    /// As [`AdaptiveController`](super::AdaptiveController)'s `step`, in one pass of the parallel law.
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<&[f64], StepError> {
        if let Err(e) = self.cycle.load(q, qd, desired, dt) {
            self.has_rate = false;
            self.cycle.safe_torque(&mut self.tau);
            self.take_failure()?;
            return Err(e);
        }
        let tick = Tick { dt, integrate: self.has_rate, adapt: self.rule.adapts(|| s_norm(self.cycle.input())) };
        let (resident, input, output) = self.cycle.parts();
        if let Err(e) = resident.executor.step_adapting(input, tick, output) {
            self.tau.fill(0.0);
            return Err(StepError::Executor(e.to_string()));
        }
        self.has_rate = true;
        self.tau.copy_from_slice(self.cycle.output().tau());
        Ok(&self.tau)
    }

    fn tau(&self) -> &[f64] {
        &self.tau
    }
}
