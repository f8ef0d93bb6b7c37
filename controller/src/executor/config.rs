//! What an executor is built with besides the graph and the schedule: the waiting policy,
//! core pinning and the deadline monitor's period.
//!
//! Owns [`Config`], [`Pin`] and the process-wide core list; it starts no thread.

use std::sync::OnceLock;
use std::time::Duration;

use super::wait::Wait;

/// Which threads an executor pins to cores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Pin {
    /// No pinning: the OS places the threads.
    None,
    /// Helper `k` is pinned to the process's `k`-th allowed core (wrapping around when there
    /// are more workers than cores); the calling thread is left alone.
    #[default]
    Helpers,
    /// As [`Pin::Helpers`], and the calling thread (worker 0) is pinned to the first allowed
    /// core when the executor is built. It stays pinned after the executor is dropped.
    All,
}

/// How an executor runs; [`Config::default`] suits tests and shared machines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Config {
    /// How workers wait (see [`Wait`] for the trade-off).
    pub wait: Wait,
    /// Which threads are pinned.
    pub pin: Pin,
    /// When set, `step` times every cycle and counts those that took longer than this period
    /// (see [`DeadlineMonitor`](super::DeadlineMonitor)); two clock reads per cycle.
    pub deadline: Option<Duration>,
}

/// The cores this process may run on, as first seen. The OS answers for the calling thread,
/// so a thread pinned before the first call would narrow it to one core; every pinning in
/// this module goes through this list, which is read before it pins anything.
pub(crate) fn cores() -> &'static [core_affinity::CoreId] {
    static CORES: OnceLock<Vec<core_affinity::CoreId>> = OnceLock::new();
    CORES.get_or_init(|| core_affinity::get_core_ids().unwrap_or_default())
}

/// The core worker `worker` is pinned to: the process's allowed cores in turn, wrapping around.
pub(crate) fn core_for(worker: usize) -> Option<core_affinity::CoreId> {
    let cores = cores();
    (!cores.is_empty()).then(|| cores[worker % cores.len()])
}

/// Pins the calling thread where an executor pins worker `worker` (0: the calling thread of
/// [`Pin::All`]), e.g. to time a serial kernel on the core an executor's worker 0 uses.
/// Returns the core, or `None` if the OS does not allow pinning.
pub fn pin_current_thread(worker: usize) -> Option<usize> {
    core_for(worker).filter(|&c| core_affinity::set_for_current(c)).map(|c| c.id)
}
