//! The adaptive controller: the Slotine–Li law run by any [`LawKernel`] (the generated kernel in
//! the CLI), owning its estimates `â`, integrating `ȧ = −P Yᵀ s` at the control rate, and
//! applying one of the standard robustness remedies against parameter drift.
//!
//! The integrator is the trapezoidal (Tustin) rule: at tick `k` the kernel gives `ȧ_k` from the
//! new measurement (`ȧ` does not depend on `â`), then `â_k = â_{k−1} + T/2 (ȧ_{k−1} + ȧ_k)` and
//! the torque uses `â_k` (a second kernel run). Explicit Euler, `â_k = â_{k−1} + T ȧ_{k−1}`,
//! lags the velocity it integrates by half a period; the energy this leaks into the Lyapunov
//! function is first order in `T` (with a payload, `V` visibly rises at the start of a run),
//! while the trapezoid's is second order.
//!
//! Remedies, as in Ioannou & Sun, *Robust Adaptive Control* (1996), ch. 8 (leakage,
//! projection, dead zone), and for manipulators Slotine & Li, *Applied Nonlinear Control*
//! (1991), ch. 8 (robustness of adaptive control) and §9.2 (adaptive robot control):
//!
//! - [`Remedy::Projection`]: after each update, each `â_j` is clipped to `[lower_j, upper_j]`
//!   (parameter projection). With a diagonal `P` a box projection is the projection in the `P⁻¹`
//!   metric, so it never increases `ãᵀP⁻¹ã` when the box holds the true parameters, and the
//!   Lyapunov argument still holds.
//! - [`Remedy::Sigma`]: `ȧ = −P Yᵀ s − σ (â − a₀)`, leakage towards the prior `a₀` (the fixed
//!   σ-modification of Ioannou & Kokotović, 1983, with the leakage `σΓ` taken as one rate `σ` in
//!   1/s for every parameter). It trades a bias towards `a₀` for boundedness.
//! - [`Remedy::DeadZone`]: no adaptation while `‖s‖ ≤ δ` (Peterson & Narendra, "Bounded error
//!   adaptive control", IEEE TAC 1982): the noise floor of `s` no longer feeds the estimates.

use crate::law::{InputBlock, LawInput, LawKernel};

use super::control::{Controller, LawCycle, SetupError, StepError, check_len};
use super::gains::Gains;
use super::trajectory::Desired;

/// The robustness modification of the adaptation law.
#[derive(Clone, Debug, PartialEq)]
pub enum Remedy {
    /// The plain law `ȧ = −P Yᵀ s`.
    None,
    /// Clip every estimate to its bounds after each update.
    Projection {
        /// Lower bound per parameter.
        lower: Vec<f64>,
        /// Upper bound per parameter.
        upper: Vec<f64>,
    },
    /// Leakage towards `anchor` at `rate` (1/s).
    Sigma {
        /// `σ` (1/s).
        rate: f64,
        /// The prior `a₀` the estimates leak towards.
        anchor: Vec<f64>,
    },
    /// Adapt only while `‖s‖ > width` (rad/s).
    DeadZone {
        /// `δ` (rad/s).
        width: f64,
    },
}

/// The Slotine–Li adaptive controller `τ = Y â − K_d s`, `ȧ = −P Yᵀ s` (plus a [`Remedy`]).
#[derive(Clone, Debug)]
pub struct AdaptiveController<K> {
    cycle: LawCycle<K>,
    tau: Vec<f64>,
    period: f64,
    remedy: Remedy,
    /// The (remedy-gated) `ȧ` of the last accepted cycle, valid when `has_rate`.
    rate: Vec<f64>,
    has_rate: bool,
}

impl<K: LawKernel> AdaptiveController<K> {
    /// A controller running `kernel` every `period` seconds with `gains`, initial estimates
    /// `estimates` (ten per link) and `remedy`.
    pub fn new(
        kernel: K,
        gains: &Gains,
        estimates: &[f64],
        period: f64,
        remedy: Remedy,
    ) -> Result<AdaptiveController<K>, SetupError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(SetupError::Period(period));
        }
        let cycle = LawCycle::new(kernel, gains, &gains.p, estimates)?;
        let (n, m) = (cycle.dof(), estimates.len());
        match &remedy {
            Remedy::None => {}
            Remedy::Projection { lower, upper } => {
                check_len(n, "lower", lower, m)?;
                check_len(n, "upper", upper, m)?;
                if let Some(j) = (0..m).find(|&j| lower[j] > upper[j]) {
                    let reason = format!("projection bounds [{}, {}] of parameter {j} are empty", lower[j], upper[j]);
                    return Err(SetupError::Remedy(reason));
                }
            }
            Remedy::Sigma { rate, anchor } => {
                check_len(n, "anchor", anchor, m)?;
                if !(rate.is_finite() && *rate >= 0.0) {
                    return Err(SetupError::Remedy(format!("σ = {rate} must be a finite rate ≥ 0")));
                }
            }
            Remedy::DeadZone { width } => {
                if !(width.is_finite() && *width >= 0.0) {
                    return Err(SetupError::Remedy(format!("dead-zone width {width} must be finite and ≥ 0")));
                }
            }
        }
        Ok(AdaptiveController { cycle, tau: vec![0.0; n], period, remedy, rate: vec![0.0; m], has_rate: false })
    }

    /// The current estimates `â`.
    pub fn estimates(&self) -> &[f64] {
        self.cycle.input().get(InputBlock::AHat)
    }

    /// The law input of the last cycle: state, desired motion, gains, and the estimates `â_k`
    /// that cycle's torque used.
    pub fn input(&self) -> &LawInput {
        self.cycle.input()
    }

    /// `‖s‖` of the loaded input.
    fn s_norm(&self) -> f64 {
        (0..self.cycle.dof()).map(|k| self.cycle.s(k).powi(2)).sum::<f64>().sqrt()
    }
}

impl<K: LawKernel> Controller for AdaptiveController<K> {
    /// `ȧ_k` from the measurement, `â_k = â_{k−1} + T/2 (ȧ_{k−1} + ȧ_k)` (with the remedy), then
    /// `τ = Y(q, q̇, q̇_r, q̈_r) â_k − K_d s`. On invalid input: gravity hold with the current `â`,
    /// which is left bit-for-bit unchanged (the next accepted cycle restarts the integration).
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired) -> Result<(), StepError> {
        if let Err(e) = self.cycle.load(q, qd, desired) {
            self.has_rate = false;
            self.cycle.safe_torque(&mut self.tau);
            return Err(e);
        }
        self.cycle.run();
        let adapt = match &self.remedy {
            Remedy::DeadZone { width } => self.s_norm() > *width,
            _ => true,
        };
        let (period, had_rate) = (self.period, self.has_rate);
        let half = 0.5 * period;
        let (a, a_dot) = self.cycle.estimates_and_rate();
        for (j, a) in a.iter_mut().enumerate() {
            let r = if adapt { a_dot[j] } else { 0.0 };
            if had_rate {
                match &self.remedy {
                    Remedy::None | Remedy::DeadZone { .. } => *a += half * (self.rate[j] + r),
                    Remedy::Projection { lower, upper } => {
                        *a = (*a + half * (self.rate[j] + r)).clamp(lower[j], upper[j]);
                    }
                    Remedy::Sigma { rate, anchor } => {
                        *a += half * (self.rate[j] + r) - period * rate * (*a - anchor[j]);
                    }
                }
            }
            self.rate[j] = r;
        }
        self.has_rate = true;
        if had_rate {
            self.cycle.run();
        }
        self.tau.copy_from_slice(self.cycle.output().tau());
        Ok(())
    }

    fn tau(&self) -> &[f64] {
        &self.tau
    }
}
