//! The fixed-gain alternatives the adaptive controller is compared with, on the same gains
//! `Λ, K_d` and the same (wrong) nominal model, both run by the same law kernel:
//!
//! - [`PdGravity`]: PD with gravity compensation, `τ = ĝ(q) − K_d s = ĝ(q) − K_d ė − K_d Λ e`
//!   (`e = q − q_d`), the standard fixed-gain robot regulator (Takegaki & Arimoto 1981; Spong,
//!   Hutchinson & Vidyasagar, *Robot Modeling and Control*, §9.3). Plain PD without `ĝ` would
//!   leave the arm sagging under its own weight, an unfair straw man.
//! - [`ComputedTorque`]: the passivity-based computed torque `τ = Ĥ(q) q̈_r + Ĉ(q, q̇) q̇_r + ĝ(q)
//!   − K_d s = Y â₀ − K_d s` with the nominal parameters `â₀` frozen (the Slotine–Li law with
//!   `P = 0`; Slotine & Li 1987, Paden & Panja 1988). With an exact model it tracks perfectly,
//!   so its error shows exactly what the unknown payload costs without adaptation.

use crate::law::LawKernel;

use super::{Controller, Desired, LawCycle, SetupError, StepError};
use crate::simulate::Gains;

/// PD with gravity compensation from a fixed model: `τ = ĝ(q) − K_d s`.
#[derive(Clone, Debug)]
pub struct PdGravity<K> {
    cycle: LawCycle<K>,
    kd: Vec<f64>,
    s: Vec<f64>,
    tau: Vec<f64>,
}

impl<K: LawKernel> PdGravity<K> {
    /// PD with `gains.lambda`, `gains.kd` and gravity from the parameters `model`.
    pub fn new(kernel: K, gains: &Gains, model: &[f64]) -> Result<PdGravity<K>, SetupError> {
        let cycle = LawCycle::new(kernel, gains, &vec![0.0; model.len()], model)?;
        let n = cycle.dof();
        Ok(PdGravity { cycle, kd: gains.kd.clone(), s: vec![0.0; n], tau: vec![0.0; n] })
    }
}

impl<K: LawKernel> Controller for PdGravity<K> {
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<&[f64], StepError> {
        if let Err(e) = self.cycle.load(q, qd, desired, dt) {
            self.cycle.safe_torque(&mut self.tau);
            return Err(e);
        }
        for k in 0..self.s.len() {
            self.s[k] = self.cycle.s(k);
        }
        self.cycle.run_gravity();
        for (k, g) in self.cycle.output().tau().iter().enumerate() {
            self.tau[k] = g - self.kd[k] * self.s[k];
        }
        Ok(&self.tau)
    }

    fn tau(&self) -> &[f64] {
        &self.tau
    }
}

/// Computed torque with a fixed model: the Slotine–Li law with frozen parameters.
#[derive(Clone, Debug)]
pub struct ComputedTorque<K> {
    cycle: LawCycle<K>,
    tau: Vec<f64>,
}

impl<K: LawKernel> ComputedTorque<K> {
    /// Computed torque with `gains.lambda`, `gains.kd` and the fixed parameters `model`.
    pub fn new(kernel: K, gains: &Gains, model: &[f64]) -> Result<ComputedTorque<K>, SetupError> {
        let cycle = LawCycle::new(kernel, gains, &vec![0.0; model.len()], model)?;
        let n = cycle.dof();
        Ok(ComputedTorque { cycle, tau: vec![0.0; n] })
    }
}

impl<K: LawKernel> Controller for ComputedTorque<K> {
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<&[f64], StepError> {
        if let Err(e) = self.cycle.load(q, qd, desired, dt) {
            self.cycle.safe_torque(&mut self.tau);
            return Err(e);
        }
        self.cycle.run();
        self.tau.copy_from_slice(self.cycle.output().tau());
        Ok(&self.tau)
    }

    fn tau(&self) -> &[f64] {
        &self.tau
    }
}
