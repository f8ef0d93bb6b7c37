//! Per-cycle latency distributions: timing a control loop cycle by cycle and summarising it.
//!
//! Owns [`LatencyStats`]; it times whatever closure it is given and knows nothing of the
//! executor.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::deadline::DeadlineMonitor;

/// The median of timing samples (the upper one for an even count); sorts them in place.
///
/// # Panics
/// `samples` is empty.
pub fn median(samples: &mut [f64]) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Summary of per-cycle latencies, in nanoseconds (nearest-rank percentiles).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencyStats {
    /// Cycles timed.
    pub cycles: usize,
    /// Median.
    pub median_ns: f64,
    /// 99th percentile.
    pub p99_ns: f64,
    /// 99.9th percentile.
    pub p999_ns: f64,
    /// Largest.
    pub max_ns: f64,
    /// Mean.
    pub mean_ns: f64,
}

impl LatencyStats {
    /// The summary of `samples` (nanoseconds; sorted in place); `None` if there are none.
    pub fn from_ns(samples: &mut [u64]) -> Option<LatencyStats> {
        if samples.is_empty() {
            return None;
        }
        samples.sort_unstable();
        let n = samples.len();
        let rank = |q: f64| samples[((q * n as f64).ceil() as usize).clamp(1, n) - 1] as f64;
        Some(LatencyStats {
            cycles: n,
            median_ns: rank(0.5),
            p99_ns: rank(0.99),
            p999_ns: rank(0.999),
            max_ns: samples[n - 1] as f64,
            mean_ns: samples.iter().map(|&s| s as f64).sum::<f64>() / n as f64,
        })
    }

    /// Runs `cycle(i)` for `warmup` untimed cycles, then times `cycles` more (at least one)
    /// one by one, recording each timed latency in `monitor` if given; the clock reads (tens
    /// of nanoseconds) are included in every sample.
    ///
    /// # Errors
    /// The first error `cycle` returns.
    pub fn measure<E>(
        warmup: usize,
        cycles: usize,
        monitor: Option<&mut DeadlineMonitor>,
        cycle: impl FnMut(usize) -> Result<(), E>,
    ) -> Result<LatencyStats, E> {
        let mut samples = Vec::with_capacity(cycles.max(1));
        LatencyStats::sample(warmup, cycles, monitor, &mut samples, cycle)?;
        Ok(LatencyStats::from_ns(&mut samples).expect("at least one cycle was timed"))
    }

    /// As [`LatencyStats::measure`], but appends the timed latencies (ns) to `samples`, so
    /// that runs interleaved with other measurements can be pooled into one summary.
    ///
    /// # Errors
    /// The first error `cycle` returns.
    pub fn sample<E>(
        warmup: usize,
        cycles: usize,
        monitor: Option<&mut DeadlineMonitor>,
        samples: &mut Vec<u64>,
        cycle: impl FnMut(usize) -> Result<(), E>,
    ) -> Result<(), E> {
        LatencyStats::sample_prepared(warmup, cycles, monitor, samples, |_| (), cycle)
    }

    /// As [`LatencyStats::sample`], with `prepare(i)` run untimed before each cycle `i`
    /// (warm-up cycles too): what a control loop does between its cycles, such as writing the
    /// next measurement into the buffer its controller reads.
    ///
    /// # Errors
    /// The first error `cycle` returns.
    pub fn sample_prepared<E>(
        warmup: usize,
        cycles: usize,
        mut monitor: Option<&mut DeadlineMonitor>,
        samples: &mut Vec<u64>,
        mut prepare: impl FnMut(usize),
        mut cycle: impl FnMut(usize) -> Result<(), E>,
    ) -> Result<(), E> {
        for i in 0..warmup {
            prepare(i);
            cycle(i)?;
        }
        samples.reserve(cycles.max(1));
        for i in 0..cycles.max(1) {
            prepare(warmup + i);
            let start = Instant::now();
            cycle(warmup + i)?;
            let latency = start.elapsed();
            samples.push(latency.as_nanos() as u64);
            if let Some(m) = monitor.as_deref_mut() {
                m.record(i as u64 + 1, latency);
            }
        }
        Ok(())
    }
}
