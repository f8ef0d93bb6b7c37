//! How workers wait: for a predecessor on another worker, for the helpers to finish a cycle,
//! and for the next cycle. Owns [`Wait`] and the spin counter [`Backoff`]; it does not touch
//! the shared state (see [`runtime`](super::runtime)).
//!
//! # Trade-off
//! A spinning worker sees a hand-off within tens of nanoseconds but keeps its core busy, so
//! pure spinning is for dedicated, pinned cores: with more busy threads than cores, a spinner
//! can hold the core the thread it waits for needs, and a cycle then lasts a scheduler time
//! slice (milliseconds). Yielding after a bounded spin gives the core back (a `sched_yield`
//! syscall, off the hot path: it only happens once a wait has already lasted `spins` rounds).
//! Parking between cycles frees the core entirely for a controller that runs at a low rate on
//! shared cores, at the price of a wake-up (`futex`, several microseconds) at the start of a
//! cycle that follows a long idle period.

use std::hint::spin_loop;
use std::thread::yield_now;

/// The waiting policy of an executor's workers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wait {
    /// Spin forever: the lowest latency, for dedicated cores (one worker per core, pinned,
    /// nothing else running on them).
    Spin,
    /// Spin `spins` rounds, then yield the core to the OS between checks: nearly the latency
    /// of [`Wait::Spin`] when every worker has its own core, and progress when they do not.
    SpinThenYield {
        /// Spin rounds (one `spin_loop` hint each) before the first yield.
        spins: u32,
    },
    /// Within a cycle, like [`Wait::SpinThenYield`]; between cycles, a helper that has spun
    /// `spins` rounds parks its thread, and `step` wakes it (a syscall, only for parked
    /// helpers). For control loops that idle between cycles, e.g. a 1 kHz controller.
    SpinThenPark {
        /// Spin rounds before yielding within a cycle or parking between cycles.
        spins: u32,
    },
}

impl Default for Wait {
    /// [`Wait::SpinThenYield`] with 4096 spin rounds (a few microseconds).
    fn default() -> Self {
        Wait::SpinThenYield { spins: 4096 }
    }
}

impl std::fmt::Display for Wait {
    /// The policy as the benchmark's text prints it: `spin`, `spin 4096 then yield`,
    /// `spin 64 then park`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Wait::Spin => write!(f, "spin"),
            Wait::SpinThenYield { spins } => write!(f, "spin {spins} then yield"),
            Wait::SpinThenPark { spins } => write!(f, "spin {spins} then park"),
        }
    }
}

impl Wait {
    /// Whether helpers park between cycles.
    pub fn parks(self) -> bool {
        matches!(self, Wait::SpinThenPark { .. })
    }
}

/// A bounded spin: counts rounds of one wait and yields once the policy's spins are used up.
pub(crate) struct Backoff {
    rounds: u32,
    limit: u32,
}

impl Backoff {
    /// A fresh wait under `wait`.
    pub(crate) fn new(wait: Wait) -> Backoff {
        let limit = match wait {
            Wait::Spin => u32::MAX,
            Wait::SpinThenYield { spins } | Wait::SpinThenPark { spins } => spins,
        };
        Backoff { rounds: 0, limit }
    }

    /// Whether the spin rounds are used up (a parking helper parks then).
    pub(crate) fn spun_out(&self) -> bool {
        self.rounds >= self.limit
    }

    /// One round of waiting: a spin hint while rounds remain, a yield afterwards.
    pub(crate) fn snooze(&mut self) {
        if self.spun_out() {
            yield_now();
        } else {
            self.rounds += 1;
            spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Wait;

    #[test]
    fn policies_read_as_words() {
        assert_eq!(Wait::Spin.to_string(), "spin");
        assert_eq!(Wait::default().to_string(), "spin 4096 then yield");
        assert_eq!(Wait::SpinThenPark { spins: 64 }.to_string(), "spin 64 then park");
    }
}
