//! The recorded time series of a run (every `record_every`-th control tick), for plots and the
//! CSV file: desired motion, each controller's tracking error and torque, and the adaptive
//! controller's estimates, Lyapunov function and torque-prediction error.

use std::io::{self, Write};

use crate::inertia::{PARAM_NAMES, PARAMS_PER_LINK};

/// One controller's samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Tracking error `q − q_d` per sample, per joint.
    pub error: Vec<Vec<f64>>,
    /// Commanded torque per sample, per joint.
    pub tau: Vec<Vec<f64>>,
}

/// The adaptive controller's learning, per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AdaptationSeries {
    /// Estimates `â` (ten per link) per sample.
    pub estimates: Vec<Vec<f64>>,
    /// `V` per sample.
    pub lyapunov: Vec<f64>,
    /// `‖Y (â − a)‖` per sample.
    pub prediction_error: Vec<f64>,
}

/// Everything recorded over a run; all series have one entry per sample time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Desired positions per sample, per joint.
    pub desired: Vec<Vec<f64>>,
    /// The adaptive controller.
    pub adaptive: Series,
    /// PD with gravity compensation.
    pub pd: Series,
    /// Computed torque with the nominal model.
    pub computed_torque: Series,
    /// The adaptive controller's estimates, `V` and prediction error.
    pub adaptation: AdaptationSeries,
    /// The true parameters (payload included), for reference lines.
    pub truth: Vec<f64>,
}

impl Trace {
    /// The three controllers' series with their CSV/plot names.
    pub fn controllers(&self) -> [(&'static str, &Series); 3] {
        [("adaptive", &self.adaptive), ("pd", &self.pd), ("computed_torque", &self.computed_torque)]
    }

    /// Writes the trace as CSV: a header row, then one row per sample with `t`, `q_d{j}`,
    /// `{controller}_e{j}`, `{controller}_tau{j}`, `a{k}_{param}`, `estimate_norm` (`‖â‖`), `V`,
    /// `prediction_error`.
    pub fn write_csv(&self, mut w: impl Write) -> io::Result<()> {
        let n = self.desired.first().map_or(0, Vec::len);
        let mut header = vec!["t".to_string()];
        header.extend((0..n).map(|j| format!("q_d{j}")));
        for (name, _) in self.controllers() {
            header.extend((0..n).map(|j| format!("{name}_e{j}")));
            header.extend((0..n).map(|j| format!("{name}_tau{j}")));
        }
        header.extend(
            (0..PARAMS_PER_LINK * n).map(|j| format!("a{}_{}", j / PARAMS_PER_LINK, PARAM_NAMES[j % PARAMS_PER_LINK])),
        );
        header.extend(["estimate_norm", "V", "prediction_error"].map(String::from));
        writeln!(w, "{}", header.join(","))?;
        let mut row: Vec<f64> = Vec::with_capacity(header.len());
        for i in 0..self.t.len() {
            row.clear();
            row.push(self.t[i]);
            row.extend(&self.desired[i]);
            for (_, s) in self.controllers() {
                row.extend(&s.error[i]);
                row.extend(&s.tau[i]);
            }
            let estimates = &self.adaptation.estimates[i];
            row.extend(estimates);
            row.push(estimates.iter().map(|a| a * a).sum::<f64>().sqrt());
            row.push(self.adaptation.lyapunov[i]);
            row.push(self.adaptation.prediction_error[i]);
            let text: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
            writeln!(w, "{}", text.join(","))?;
        }
        w.flush()
    }
}
