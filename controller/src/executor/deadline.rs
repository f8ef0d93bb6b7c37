//! The deadline monitor: counts control cycles whose latency exceeded the control period and
//! keeps the most recent ones, without allocating per cycle.
//!
//! Owns [`DeadlineMonitor`] and [`Miss`]; it only records latencies it is given (the executor
//! times its cycles, a benchmark may time anything else).

use std::fmt;
use std::time::Duration;

/// How many recent misses a monitor keeps.
const RECENT: usize = 16;

/// One cycle that missed its deadline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Miss {
    /// The cycle number (the executor's first cycle is 1).
    pub cycle: u64,
    /// Its latency.
    pub latency: Duration,
}

/// Counts cycles longer than a period.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeadlineMonitor {
    period: Duration,
    cycles: u64,
    missed: u64,
    worst: Duration,
    recent: [Miss; RECENT],
}

impl DeadlineMonitor {
    /// A monitor for control period `period` (e.g. 1 ms for a 1 kHz loop).
    pub fn new(period: Duration) -> DeadlineMonitor {
        DeadlineMonitor { period, cycles: 0, missed: 0, worst: Duration::ZERO, recent: [Miss::default(); RECENT] }
    }

    /// Records the latency of cycle `cycle`.
    pub fn record(&mut self, cycle: u64, latency: Duration) {
        self.cycles += 1;
        self.worst = self.worst.max(latency);
        if latency > self.period {
            self.recent[(self.missed % RECENT as u64) as usize] = Miss { cycle, latency };
            self.missed += 1;
        }
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Cycles recorded.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Cycles that took longer than the period.
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// The longest latency recorded.
    pub fn worst(&self) -> Duration {
        self.worst
    }

    /// The most recent misses (up to 16), oldest first.
    pub fn recent_misses(&self) -> Vec<Miss> {
        let kept = self.missed.min(RECENT as u64) as usize;
        let first = (self.missed as usize).wrapping_sub(kept);
        (first..first + kept).map(|i| self.recent[i % RECENT]).collect()
    }
}

impl fmt::Display for DeadlineMonitor {
    /// E.g. `3 of 100000 cycles exceeded 1ms (0.003 %), worst 1.2ms; last: cycle 17 (1.2ms), …`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let share = if self.cycles == 0 { 0.0 } else { 100.0 * self.missed as f64 / self.cycles as f64 };
        write!(
            f,
            "{} of {} cycles exceeded {:?} ({share:.3} %), worst {:?}",
            self.missed, self.cycles, self.period, self.worst
        )?;
        let recent = self.recent_misses();
        if !recent.is_empty() {
            let list: Vec<String> = recent.iter().map(|m| format!("cycle {} ({:?})", m.cycle, m.latency)).collect();
            write!(f, "; last: {}", list.join(", "))?;
        }
        Ok(())
    }
}
