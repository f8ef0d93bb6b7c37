//! Sensor noise: zero-mean Gaussian errors on the measured `q` and `q̇`, from a seeded ChaCha
//! generator (Box–Muller; no distribution crate needed), so every run is reproducible.

use rand::RngExt;

use crate::sample::{self, Rng};

/// A seeded source of Gaussian measurement noise with fixed standard deviations.
#[derive(Clone, Debug)]
pub struct SensorNoise {
    rng: Rng,
    q_std: f64,
    qd_std: f64,
    spare: Option<f64>,
}

impl SensorNoise {
    /// Noise of standard deviation `q_std` on positions and `qd_std` on velocities.
    pub fn new(seed: u64, q_std: f64, qd_std: f64) -> SensorNoise {
        SensorNoise { rng: sample::rng(seed), q_std, qd_std, spare: None }
    }

    /// One standard normal sample (Box–Muller, both outputs used).
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 ∈ (0, 1] keeps the logarithm finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// Writes the measurements of the true state `(q, q̇)` into `(q_meas, qd_meas)`.
    pub fn measure(&mut self, q: &[f64], qd: &[f64], q_meas: &mut [f64], qd_meas: &mut [f64]) {
        q_meas.copy_from_slice(q);
        qd_meas.copy_from_slice(qd);
        if self.q_std > 0.0 {
            for x in q_meas.iter_mut() {
                *x += self.q_std * self.standard_normal();
            }
        }
        if self.qd_std > 0.0 {
            for x in qd_meas.iter_mut() {
                *x += self.qd_std * self.standard_normal();
            }
        }
    }
}
