//! The calibration file (`arcgen calibrate` writes it, `arcgen schedule --costs` and
//! `arcgen bench` read it): measured task times per preset and the cross-core hand-off cost,
//! with the machine they were measured on, and their conversion into scheduler inputs.
//!
//! Owns the JSON format ([`CALIBRATION_FORMAT`]), reading and atomic writing, and the check
//! that a calibration fits a graph. The measuring itself is in [`measure`](super::measure).
//!
//! Scheduler costs are in **picoseconds** ([`Calibration::task_costs_ps`],
//! [`Calibration::comm_model_ps`]): fine enough that a 3 ns task or a 2.5 ns per-scalar cost
//! keeps its precision in the integer costs of [`TaskGraph`](crate::schedule::TaskGraph).

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::measure::{
    core_kernel_times_ns, io_time_ns, kernel_time_ns, measure_handoff, resident_io_time_ns, resident_task_times_ns,
    serial_cycle_ns, task_times_ns,
};
use super::predict::CopyCosts;
use crate::law::{LawInput, LawOutput};
use crate::schedule::CommModel;
use crate::taskgraph::GeneratedGraph;

/// The `format` field of calibration files this version reads and writes.
pub const CALIBRATION_FORMAT: &str = "arcgen-calibration/1";

/// Scalar volumes of the hand-off measurement.
const VOLUMES: [u32; 5] = [1, 4, 16, 64, 256];

/// Where and when a calibration was measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// Cores the process may run on (hardware threads; from the OS's affinity list, or its
    /// available parallelism where it has none).
    pub cores: usize,
    /// Whether threads can be pinned to those cores.
    pub pinnable: bool,
    /// `std::env::consts::OS`.
    pub os: String,
    /// `std::env::consts::ARCH`.
    pub arch: String,
    /// CPU model, where the OS tells (`/proc/cpuinfo`).
    pub cpu: Option<String>,
    /// Load average over 1, 5 and 15 minutes when measuring started, where the OS tells.
    pub load_avg: Option<[f64; 3]>,
    /// Seconds since the Unix epoch when measuring started.
    pub unix_time_s: u64,
}

impl Machine {
    /// This machine, now.
    pub fn current() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu = cpuinfo
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, m)| m.trim().to_string());
        let load_avg = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| {
            let v: Vec<f64> = s.split_whitespace().take(3).filter_map(|x| x.parse().ok()).collect();
            <[f64; 3]>::try_from(v).ok()
        });
        Machine {
            cores: match super::config::cores().len() {
                0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
                n => n,
            },
            pinnable: !super::config::cores().is_empty(),
            os: std::env::consts::OS.to_string(),
            arch: std::env::consts::ARCH.to_string(),
            cpu,
            load_avg,
            unix_time_s: std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()),
        }
    }
}

/// One point of the hand-off measurement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundTrip {
    /// Scalars handed over one way.
    pub scalars: u32,
    /// Median round trip, nanoseconds.
    pub ns: f64,
}

/// The measured cross-core hand-off cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Handoff {
    /// Whether both threads were pinned (to `cores`).
    pub pinned: bool,
    /// The two cores used.
    pub cores: Vec<usize>,
    /// One-way latency of a one-scalar hand-off (half the round trip), nanoseconds.
    pub latency_ns: f64,
    /// Extra round-trip time per scalar handed over, nanoseconds.
    pub per_scalar_ns: f64,
    /// The measured points.
    pub round_trips: Vec<RoundTrip>,
    /// The caller's copy into lines the other core read last (as the executor's scatter writes a
    /// helper's inputs, in vector moves), until the stores are visible: nanoseconds per scalar
    /// ([`measure_handoff`]). Absent in files written before stop 33 (the model then charges
    /// `per_scalar_ns`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub copy_in_ns: Option<f64>,
    /// The caller's copy out of lines the other core wrote last (as the executor's gather
    /// reads a helper's outputs), nanoseconds per scalar; absent before stop 33.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub copy_out_ns: Option<f64>,
    /// The first scalar of such a copy in: one line's whole transfer, nanoseconds (the copy of
    /// one scalar less an empty one); absent before stop 33 (then `copy_in_ns`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub copy_in_first_ns: Option<f64>,
    /// The first scalar of a copy out, nanoseconds; absent before stop 33.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub copy_out_first_ns: Option<f64>,
}

/// One task's measured time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskTime {
    /// Task name (checked against the graph).
    pub name: String,
    /// Median time, nanoseconds.
    pub median_ns: f64,
    /// For a task that hosts estimate updates, its median time with the update run as a
    /// resident executor runs it, nanoseconds; absent for other tasks, and in files written
    /// before stop 26.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resident_ns: Option<f64>,
}

/// Measured times of one preset's tasks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PresetTimes {
    /// Preset name.
    pub preset: String,
    /// Median latency of one cycle of a one-worker executor on the task graph (its scatter,
    /// every task in table order, its gather), each cycle timed alone, nanoseconds (before
    /// stop 32: the tasks called in a bare loop, in batches).
    pub serial_cycle_ns: f64,
    /// Median of scatter plus gather alone, nanoseconds.
    pub io_ns: f64,
    /// The same for an executor with resident estimates (`â` not written, only `τ` read),
    /// nanoseconds; absent in files written before stop 26.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resident_io_ns: Option<f64>,
    /// Per task, in table order.
    pub tasks: Vec<TaskTime>,
}

impl PresetTimes {
    /// Factor that scales the tasks' isolated times to their in-context total
    /// (`(serial cycle − io) / Σ task times`; 1 if that is not positive, which
    /// [`Calibration::measure`] avoids by timing the pair again).
    pub fn context_factor(&self) -> f64 {
        let sum: f64 = self.tasks.iter().map(|t| t.median_ns).sum();
        let ctx = self.serial_cycle_ns - self.io_ns;
        if sum > 0.0 && ctx > 0.0 { ctx / sum } else { 1.0 }
    }
}

/// A calibration file's contents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Always [`CALIBRATION_FORMAT`].
    pub format: String,
    /// Robot name.
    pub robot: String,
    /// Where and when.
    pub machine: Machine,
    /// Cross-core hand-off cost.
    pub handoff: Handoff,
    /// Task times per preset.
    pub presets: Vec<PresetTimes>,
    /// Median time of the robot's fused kernel, taken with the task times, nanoseconds: how
    /// fast this core ran then (a VM's core can run at another speed a minute later, which is
    /// why `arcgen bench` calibrates again in every round). Absent in files written before
    /// stop 24.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel_ns: Option<f64>,
    /// The fused kernel's median time on each core that an executor pins its workers to,
    /// worker 0's first ([`core_kernel_times_ns`]), nanoseconds: the model runs each helper's
    /// tasks slower or faster by its core's time over worker 0's. Empty where threads cannot
    /// be pinned, and in files written before stop 28.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub core_kernel_ns: Vec<f64>,
}

/// Why a calibration file could not be used.
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// The file could not be read or written.
    #[error("{path}: {action} the calibration file failed: {source}")]
    Io {
        /// The file.
        path: String,
        /// `reading` or `writing`.
        action: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid calibration JSON.
    #[error("{path}: not a calibration file ({source}); write one with `arcgen calibrate`")]
    Parse {
        /// The file.
        path: String,
        /// What the JSON reader found.
        #[source]
        source: serde_json::Error,
    },
    /// The file is of another format version.
    #[error(
        "{path}: calibration format `{found}`, this arcgen reads `{CALIBRATION_FORMAT}`; run `arcgen calibrate` again"
    )]
    Format {
        /// The file.
        path: String,
        /// Its `format` field.
        found: String,
    },
    /// A measured time is negative, zero where nothing takes no time, not finite, or over 1 s.
    #[error("{path}: {what} is {} ns, not a measured time (positive, finite, at most 1 s); run `arcgen calibrate` again", crate::model::num(*value))]
    BadTime {
        /// The file.
        path: String,
        /// Which figure.
        what: String,
        /// Its value.
        value: f64,
    },
    /// The calibration is for another robot.
    #[error("the calibration is for robot `{found}`, not `{robot}`: run `arcgen calibrate --robot {robot}`")]
    Robot {
        /// The robot wanted.
        robot: String,
        /// The robot calibrated.
        found: String,
    },
    /// The calibration lacks the preset.
    #[error(
        "the calibration of `{robot}` has no preset `{preset}` (it has: {have}); run `arcgen calibrate --robot {robot} --grain {preset}`"
    )]
    NoPreset {
        /// Robot name.
        robot: String,
        /// The preset wanted.
        preset: String,
        /// Presets it has.
        have: String,
    },
    /// The calibrated tasks are not the graph's (the generator changed since).
    #[error(
        "the calibration of `{robot}`/`{preset}` does not fit the task graph ({reason}); the graph was regenerated since: run `arcgen calibrate` again"
    )]
    Stale {
        /// Robot name.
        robot: String,
        /// Preset name.
        preset: String,
        /// The first difference.
        reason: String,
    },
}

/// Largest calibration file read (16 MiB).
pub const MAX_CALIBRATION_BYTES: u64 = 16 << 20;
/// Largest time a calibration may hold (1 s, in ns): a task or a hand-off of a 1 kHz law.
pub const MAX_TIME_NS: f64 = 1e9;

/// Times a preset's serial cycle and its scatter and gather, again (up to
/// [`CONSISTENT_ATTEMPTS`] times) while the copies measure at least the whole cycle that
/// contains them: a VM core whose speed changed between the two timings, which would leave
/// [`PresetTimes::context_factor`] nothing to scale by. The last pair if none is consistent.
fn serial_and_io_ns(g: &'static GeneratedGraph, input: &LawInput) -> (f64, f64) {
    let mut pair = (serial_cycle_ns(g, input), io_time_ns(g, input));
    for _ in 1..CONSISTENT_ATTEMPTS {
        if pair.1 < pair.0 {
            break;
        }
        pair = (serial_cycle_ns(g, input), io_time_ns(g, input));
    }
    pair
}

/// How many times [`Calibration::measure`] times a preset's serial cycle and copies to get
/// copies shorter than the cycle.
const CONSISTENT_ATTEMPTS: usize = 3;

impl Calibration {
    /// Measures `graphs` (one robot's presets) on this machine: task times on `input`, the
    /// serial cycle, scatter/gather, the robot's fused `kernel` on `input` (writing its output),
    /// and the hand-off between two pinned threads.
    pub fn measure(
        graphs: &[&'static GeneratedGraph],
        input: &LawInput,
        kernel: impl Fn(&LawInput, &mut LawOutput) + Sync,
    ) -> Calibration {
        let machine = Machine::current();
        let kernel_ns = graphs.first().map(|g| kernel_time_ns(g.dof, input, &kernel));
        let core_kernel_ns = graphs.first().map_or_else(Vec::new, |g| core_kernel_times_ns(g.dof, input, &kernel));
        let presets = graphs
            .iter()
            .map(|g| {
                let (serial_cycle_ns, io_ns) = serial_and_io_ns(g, input);
                PresetTimes {
                    preset: g.preset.to_string(),
                    serial_cycle_ns,
                    io_ns,
                    resident_io_ns: Some(resident_io_time_ns(g, input)),
                    tasks: g
                        .tasks
                        .iter()
                        .zip(task_times_ns(g, input))
                        .zip(resident_task_times_ns(g, input))
                        .map(|((t, ns), resident_ns)| TaskTime { name: t.name.to_string(), median_ns: ns, resident_ns })
                        .collect(),
                }
            })
            .collect();
        Calibration {
            format: CALIBRATION_FORMAT.to_string(),
            robot: graphs.first().map_or_else(String::new, |g| g.robot.to_string()),
            machine,
            handoff: measure_handoff(&VOLUMES),
            presets,
            kernel_ns,
            core_kernel_ns,
        }
    }

    /// Reads and checks a calibration file (at most [`MAX_CALIBRATION_BYTES`]; every time
    /// finite, non-negative and at most [`MAX_TIME_NS`], task, cycle and hand-off times
    /// positive).
    ///
    /// # Errors
    /// The file cannot be read, is not calibration JSON, has another format version, or
    /// holds a time that is negative or not finite.
    pub fn read(path: impl AsRef<Path>) -> Result<Calibration, CalibrationError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let text = crate::input_file::read_capped(path, MAX_CALIBRATION_BYTES)
            .map_err(|source| CalibrationError::Io { path: shown.clone(), action: "reading", source })?;
        let c: Calibration =
            serde_json::from_str(&text).map_err(|source| CalibrationError::Parse { path: shown.clone(), source })?;
        if c.format != CALIBRATION_FORMAT {
            return Err(CalibrationError::Format { path: shown, found: c.format });
        }
        let mut times = vec![
            ("handoff.latency_ns".to_string(), c.handoff.latency_ns),
            ("handoff.per_scalar_ns".to_string(), c.handoff.per_scalar_ns),
        ];
        let h = &c.handoff;
        let copies = [
            ("copy_in_ns", h.copy_in_ns),
            ("copy_out_ns", h.copy_out_ns),
            ("copy_in_first_ns", h.copy_in_first_ns),
            ("copy_out_first_ns", h.copy_out_first_ns),
        ];
        times.extend(copies.iter().filter_map(|&(what, t)| Some((format!("handoff.{what}"), t?))));
        times.extend(c.kernel_ns.map(|k| ("kernel_ns".to_string(), k)));
        times.extend(c.core_kernel_ns.iter().enumerate().map(|(w, &k)| (format!("core_kernel_ns[{w}]"), k)));
        for p in &c.presets {
            times.push((format!("{}: serial_cycle_ns", p.preset), p.serial_cycle_ns));
            times.push((format!("{}: io_ns", p.preset), p.io_ns));
            times.extend(p.resident_io_ns.map(|t| (format!("{}: resident_io_ns", p.preset), t)));
            times.extend(p.tasks.iter().map(|t| (format!("{}: task `{}`", p.preset, t.name), t.median_ns)));
            let resident = p
                .tasks
                .iter()
                .filter_map(|t| Some((format!("{}: task `{}` resident_ns", p.preset, t.name), t.resident_ns?)));
            times.extend(resident);
        }
        if let Some((what, value)) = times.iter().find(|(_, v)| !v.is_finite() || *v < 0.0 || *v > MAX_TIME_NS) {
            return Err(CalibrationError::BadTime { path: shown, what: what.clone(), value: *value });
        }
        // A measured median is never zero: a task, a cycle or a hand-off takes some time (a
        // per-scalar slope can be, and so can the copies' figures, which are differences).
        let may_be_zero = |what: &str| what.ends_with("per_scalar_ns") || what.starts_with("handoff.copy_");
        let zero = times.iter().find(|(what, v)| *v == 0.0 && !may_be_zero(what) && !what.ends_with("io_ns"));
        if let Some((what, value)) = zero {
            return Err(CalibrationError::BadTime { path: shown, what: what.clone(), value: *value });
        }
        Ok(c)
    }

    /// Writes the calibration as JSON, atomically (a temporary file renamed over `path`).
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), CalibrationError> {
        let path = path.as_ref();
        let io = |source| CalibrationError::Io { path: path.display().to_string(), action: "writing", source };
        let mut text = serde_json::to_string_pretty(self).expect("a calibration serialises");
        text.push('\n');
        crate::atomic_file::write_atomically(path, text).map_err(io)
    }

    /// The measured times of `graph`'s preset, checked against the graph's task names.
    ///
    /// # Errors
    /// The calibration is for another robot, lacks the preset, or its tasks differ.
    pub fn preset(&self, graph: &GeneratedGraph) -> Result<&PresetTimes, CalibrationError> {
        if self.robot != graph.robot {
            return Err(CalibrationError::Robot { robot: graph.robot.to_string(), found: self.robot.clone() });
        }
        let Some(p) = self.presets.iter().find(|p| p.preset == graph.preset) else {
            return Err(CalibrationError::NoPreset {
                robot: graph.robot.to_string(),
                preset: graph.preset.to_string(),
                have: self.presets.iter().map(|p| p.preset.as_str()).collect::<Vec<_>>().join(", "),
            });
        };
        let stale = |reason| CalibrationError::Stale {
            robot: graph.robot.to_string(),
            preset: graph.preset.to_string(),
            reason,
        };
        if p.tasks.len() != graph.tasks.len() {
            return Err(stale(format!("{} tasks calibrated, the graph has {}", p.tasks.len(), graph.tasks.len())));
        }
        if let Some((i, (c, t))) = p.tasks.iter().zip(graph.tasks).enumerate().find(|(_, (c, t))| c.name != t.name) {
            return Err(stale(format!("task {i} is `{}` in the calibration and `{}` in the graph", c.name, t.name)));
        }
        Ok(p)
    }

    /// Task costs for the scheduler, in picoseconds, in table order: each task's median time
    /// scaled by [`PresetTimes::context_factor`], so that they add up to the measured serial
    /// cycle without scatter and gather.
    ///
    /// # Errors
    /// As [`Calibration::preset`].
    pub fn task_costs_ps(&self, graph: &GeneratedGraph) -> Result<Vec<u64>, CalibrationError> {
        self.costs_ps(graph, |t| t.median_ns)
    }

    /// As [`Calibration::task_costs_ps`] for an executor with resident estimates: a task that
    /// hosts updates costs its time with the update ([`TaskTime::resident_ns`], its plain time
    /// in a file without one), scaled by the same factor.
    ///
    /// # Errors
    /// As [`Calibration::preset`].
    pub fn resident_task_costs_ps(&self, graph: &GeneratedGraph) -> Result<Vec<u64>, CalibrationError> {
        self.costs_ps(graph, |t| t.resident_ns.unwrap_or(t.median_ns))
    }

    /// Each task's `time` (ns) scaled by its preset's [`PresetTimes::context_factor`], ps.
    fn costs_ps(&self, graph: &GeneratedGraph, time: impl Fn(&TaskTime) -> f64) -> Result<Vec<u64>, CalibrationError> {
        let p = self.preset(graph)?;
        let k = p.context_factor();
        Ok(p.tasks.iter().map(|t| (time(t) * k * 1000.0).round() as u64).collect())
    }

    /// Per worker (`workers` of them), how much longer its tasks take than the calibrated task
    /// times: 1 for worker 0, which runs on the core the task times were taken on; for a
    /// helper, its core's kernel time over worker 0's ([`Calibration::core_kernel_ns`]; the
    /// cores in turn, as the executor pins them). All 1 without per-core times.
    pub fn worker_slowdowns(&self, workers: usize) -> Vec<f64> {
        let cores = &self.core_kernel_ns;
        (0..workers)
            .map(|w| match (w, cores.first()) {
                (1.., Some(&first)) if first > 0.0 => cores[w % cores.len()] / first,
                _ => 1.0,
            })
            .collect()
    }

    /// The measured communication model in picoseconds: one-way latency and per-scalar cost.
    pub fn comm_model_ps(&self) -> CommModel {
        CommModel {
            latency: (self.handoff.latency_ns * 1000.0).round() as u64,
            per_scalar: (self.handoff.per_scalar_ns * 1000.0).round() as u64,
        }
    }

    /// The caller's copy costs, picoseconds per scalar, for the executor's model
    /// ([`predicted_breakdown_with`](super::predicted_breakdown_with)): the measured ones, or
    /// the hand-off's per-scalar cost in files that lack them.
    pub fn copy_costs_ps(&self) -> CopyCosts {
        let h = &self.handoff;
        let ps = |ns: Option<f64>| (ns.unwrap_or(h.per_scalar_ns) * 1000.0).round() as u64;
        CopyCosts {
            scatter: ps(h.copy_in_ns),
            gather: ps(h.copy_out_ns),
            scatter_first: ps(h.copy_in_first_ns.or(h.copy_in_ns)),
            gather_first: ps(h.copy_out_first_ns.or(h.copy_out_ns)),
        }
    }
}
