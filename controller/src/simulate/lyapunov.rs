//! The Lyapunov function of the Slotine–Li law, evaluated along the simulated run:
//! `V = ½ sᵀ H(q) s + ½ ãᵀ P⁻¹ ã`, `ã = â − a` (`a` the true parameters, payload included,
//! `H` the true inertia matrix, `s` from the true state). In continuous time `V̇ = −sᵀ K_d s ≤ 0`;
//! sampled at the control ticks of the zero-order-hold loop it may rise by discretisation error
//! only, and this module measures by how much.

use crate::dynamics::crba;
use crate::model::Robot;

/// Running evaluation of `V` at the control ticks.
#[derive(Clone, Debug)]
pub struct Lyapunov {
    p_inv: Vec<f64>,
    truth: Vec<f64>,
    start: Option<f64>,
    last: f64,
    min: f64,
    max_increase: f64,
}

/// `V` over a run: first and last value, and the largest rise above its running minimum.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LyapunovSummary {
    /// `V(0)`.
    pub start: f64,
    /// `V` at the last control tick.
    pub end: f64,
    /// `max_t (V(t) − min_{t' ≤ t} V(t'))`: zero for a non-increasing `V`.
    pub max_increase: f64,
}

impl Lyapunov {
    /// A monitor for adaptation gains `p` (all positive) and true parameters `truth`.
    pub fn new(p: &[f64], truth: &[f64]) -> Lyapunov {
        Lyapunov {
            p_inv: p.iter().map(|p| 1.0 / p).collect(),
            truth: truth.to_vec(),
            start: None,
            last: 0.0,
            min: f64::INFINITY,
            max_increase: 0.0,
        }
    }

    /// `V` for the true robot at `q` with sliding variable `s` and estimates `a_hat`.
    pub fn value(&self, robot: &Robot, q: &[f64], s: &[f64], a_hat: &[f64]) -> f64 {
        let h = crba(robot, q);
        let n = s.len();
        let kinetic: f64 = (0..n).map(|i| s[i] * (0..n).map(|j| h[(i, j)] * s[j]).sum::<f64>()).sum();
        let params: f64 = a_hat.iter().zip(&self.truth).zip(&self.p_inv).map(|((a, t), w)| (a - t) * (a - t) * w).sum();
        0.5 * (kinetic + params)
    }

    /// Records the value at the next tick.
    pub fn record(&mut self, v: f64) {
        self.start.get_or_insert(v);
        self.last = v;
        self.min = self.min.min(v);
        self.max_increase = self.max_increase.max(v - self.min);
    }

    /// The summary so far (all zero before the first tick).
    pub fn summary(&self) -> LyapunovSummary {
        LyapunovSummary { start: self.start.unwrap_or(0.0), end: self.last, max_increase: self.max_increase }
    }
}
