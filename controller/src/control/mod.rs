//! The controllers a user's control loop calls once per cycle: [`AdaptiveController`] (the
//! Slotine–Li law with its estimates, what the C and Python bindings wrap), and the fixed-model
//! baselines [`PdGravity`] and [`ComputedTorque`]; their [`Controller`] interface, input
//! validation with its error types, and `LawCycle`, a law kernel with its preallocated input and
//! output (the Model/Data split: the kernel and gains are fixed, the buffers are reused every
//! cycle, and a control cycle allocates nothing). Any [`LawKernel`] runs them: a generated
//! module's `Law`, or [`crate::law::ReferenceLaw`] for a robot that is not generated.
//!
//! Safe torque: when a cycle's input is rejected, the controller commands *gravity hold*, the
//! torque `ĝ(q) = Y(q, 0, 0, 0) â` that holds the arm still at the last accepted position
//! with the controller's current model, or zero torque if no input has been accepted yet.
//! The parameter estimates are left exactly as they were.

pub mod adaptive;
pub mod baselines;
pub mod parallel;

pub use adaptive::{Adaptation, AdaptiveController, Remedy, Tick};
pub use baselines::{ComputedTorque, PdGravity};
pub use parallel::ParallelAdaptiveController;

use crate::law::{EstimateUpdate, InputBlock, LawInput, LawKernel, LawOutput};
use crate::simulate::Gains;

/// The desired motion of one cycle: `q_d`, `q̇_d`, `q̈_d`, one entry per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Desired {
    /// `q_d`.
    pub q: Vec<f64>,
    /// `q̇_d`.
    pub qd: Vec<f64>,
    /// `q̈_d`.
    pub qdd: Vec<f64>,
}

impl Desired {
    /// All-zero desired motion for `n` joints.
    pub fn zeros(n: usize) -> Desired {
        Desired { q: vec![0.0; n], qd: vec![0.0; n], qdd: vec![0.0; n] }
    }

    /// Copies the three vectors in (without allocating when the lengths match).
    pub fn set(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        for (dst, src) in [(&mut self.q, q), (&mut self.qd, qd), (&mut self.qdd, qdd)] {
            dst.clear();
            dst.extend_from_slice(src);
        }
    }
}

/// Why a control cycle rejected its input (the controller then commands its safe torque).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// An input vector has the wrong number of entries.
    #[error("input `{what}` has {got} entries, the robot has {dof} joints")]
    Length {
        /// `q`, `qd`, `q_d`, `qd_d` or `qdd_d`.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Joints of the robot.
        dof: usize,
    },
    /// An input entry is NaN or infinite.
    #[error("input `{what}[{joint}]` is {value}, not a finite number")]
    NonFinite {
        /// `q`, `qd`, `q_d`, `qd_d` or `qdd_d`.
        what: &'static str,
        /// Joint index.
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// The time step is not a positive, finite number of seconds.
    #[error("time step dt = {0} s must be positive and finite")]
    TimeStep(f64),
    /// The parallel executor failed (a worker panicked); the torque is zero.
    #[error("the parallel law failed: {0}")]
    Executor(String),
}

/// A joint-torque controller run once per control cycle.
pub trait Controller {
    /// One control cycle from the measured state `(q, q̇)`, the desired motion and the time `dt`
    /// since the previous cycle (s); returns the torque to apply until the next cycle. On `Err`
    /// the input is rejected, [`Controller::tau`] holds the safe torque (gravity hold, see the
    /// module documentation) and any learned state is bit-for-bit unchanged.
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<&[f64], StepError>;

    /// The torque of the last cycle (the safe torque after a rejected one).
    fn tau(&self) -> &[f64];
}

/// Why a controller could not be set up.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// A gain, estimate or bound vector does not fit the kernel's joint count.
    #[error("the law kernel is for {dof} joints, so `{what}` needs {expected} entries, not {got}")]
    Length {
        /// Joints of the kernel.
        dof: usize,
        /// Name of the vector.
        what: &'static str,
        /// Entries needed.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A gain or estimate is NaN or infinite.
    #[error("`{what}[{index}]` is {value}, not a finite number")]
    NotFinite {
        /// Name of the vector.
        what: &'static str,
        /// Index of the entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The control period is not a positive, finite number of seconds.
    #[error("control period {0} s must be positive and finite")]
    Period(f64),
    /// A gain that must not be negative is.
    #[error("`{what}[{index}]` is {value}; gains must not be negative")]
    Negative {
        /// Name of the vector.
        what: &'static str,
        /// Index of the entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A robustness remedy's settings are unusable.
    #[error("robustness remedy: {0}")]
    Remedy(String),
    /// The parallel executor could not be built.
    #[error("parallel executor: {0}")]
    Executor(String),
}

/// Checks that `v` has `expected` finite entries.
pub(crate) fn check_len(dof: usize, what: &'static str, v: &[f64], expected: usize) -> Result<(), SetupError> {
    if v.len() != expected {
        return Err(SetupError::Length { dof, what, expected, got: v.len() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SetupError::NotFinite { what, index, value: v[index] }),
        None => Ok(()),
    }
}

/// Checks that `v` has `n` finite entries.
fn check(what: &'static str, v: &[f64], n: usize) -> Result<(), StepError> {
    if v.len() != n {
        return Err(StepError::Length { what, got: v.len(), dof: n });
    }
    if all_finite(v) {
        return Ok(());
    }
    let joint = v.iter().position(|x| !x.is_finite()).expect("a non-finite entry");
    Err(StepError::NonFinite { what, joint, value: v[joint] })
}

/// Whether every entry is finite: a reduction without an early exit, which compiles to packed
/// compares (the position of a bad entry is looked for only when there is one).
#[inline(always)]
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// A law kernel with its reusable input and output buffers.
#[derive(Clone, Debug)]
pub(crate) struct LawCycle<K> {
    kernel: K,
    input: LawInput,
    output: LawOutput,
    /// Whether `q` in the input is an accepted measurement (gravity hold needs one).
    accepted: bool,
}

impl<K: LawKernel> LawCycle<K> {
    /// A cycle with gains `Λ, K_d`, adaptation gains `p` and estimates `a`.
    pub(crate) fn new(kernel: K, gains: &Gains, p: &[f64], a: &[f64]) -> Result<LawCycle<K>, SetupError> {
        let n = kernel.dof();
        check_len(n, "lambda", &gains.lambda, n)?;
        check_len(n, "kd", &gains.kd, n)?;
        check_len(n, "p", p, 10 * n)?;
        check_len(n, "estimates", a, 10 * n)?;
        if let Some(index) = p.iter().position(|x| *x < 0.0) {
            return Err(SetupError::Negative { what: "p", index, value: p[index] });
        }
        let mut input = LawInput::zeros(n);
        input.get_mut(InputBlock::Lambda).copy_from_slice(&gains.lambda);
        input.get_mut(InputBlock::Kd).copy_from_slice(&gains.kd);
        input.get_mut(InputBlock::P).copy_from_slice(p);
        input.get_mut(InputBlock::AHat).copy_from_slice(a);
        Ok(LawCycle { kernel, input, output: LawOutput::zeros(n), accepted: false })
    }

    /// Joints.
    pub(crate) fn dof(&self) -> usize {
        self.input.layout().n
    }

    /// The input of the last cycle.
    pub(crate) fn input(&self) -> &LawInput {
        &self.input
    }

    /// The output of the last kernel run.
    pub(crate) fn output(&self) -> &LawOutput {
        &self.output
    }

    /// The kernel.
    pub(crate) fn kernel(&self) -> &K {
        &self.kernel
    }

    /// The kernel, to change its state.
    pub(crate) fn kernel_mut(&mut self) -> &mut K {
        &mut self.kernel
    }

    /// The kernel, the loaded input and the output, for a kernel run of the caller's own.
    pub(crate) fn parts(&mut self) -> (&mut K, &LawInput, &mut LawOutput) {
        (&mut self.kernel, &self.input, &mut self.output)
    }

    /// The estimates `â` inside the input.
    pub(crate) fn estimates_mut(&mut self) -> &mut [f64] {
        self.input.get_mut(InputBlock::AHat)
    }

    /// One adaptive cycle on the loaded input: `ȧ`, `update(ȧ, â)` on the estimates inside
    /// the input, then `τ` with them ([`LawKernel::run_updating`]).
    pub(crate) fn run_updating(&mut self, update: &mut EstimateUpdate<'_>) {
        self.kernel.run_updating(&mut self.input, &mut self.output, update);
    }

    /// Validates a cycle's input and, only if all of it is valid, loads it.
    pub(crate) fn load(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<(), StepError> {
        use InputBlock::*;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::TimeStep(dt));
        }
        let n = self.dof();
        let blocks = [
            (Q, "q", q),
            (Qd, "qd", qd),
            (QDes, "q_d", &desired.q[..]),
            (QdDes, "qd_d", &desired.qd[..]),
            (QddDes, "qdd_d", &desired.qdd[..]),
        ];
        // Lengths, then a packed finiteness reduction per block; `check` looks for the
        // culprit only when there is one. (Each block checked and searched at once, the five
        // calls' fixed costs were a tenth of a 6-joint cycle.)
        if let Some(&(_, what, v)) = blocks.iter().find(|(_, _, v)| v.len() != n) {
            return Err(StepError::Length { what, got: v.len(), dof: n });
        }
        if !blocks.iter().all(|(_, _, v)| all_finite(v)) {
            for &(_, what, v) in &blocks {
                check(what, v, n)?;
            }
        }
        for &(b, _, v) in &blocks {
            self.input.get_mut(b).copy_from_slice(v);
        }
        self.accepted = true;
        Ok(())
    }

    /// Replaces `Λ`, `K_d` and `P` (lengths and finiteness checked by the caller).
    pub(crate) fn set_gains(&mut self, lambda: &[f64], kd: &[f64], p: &[f64]) {
        self.input.get_mut(InputBlock::Lambda).copy_from_slice(lambda);
        self.input.get_mut(InputBlock::Kd).copy_from_slice(kd);
        self.input.get_mut(InputBlock::P).copy_from_slice(p);
    }

    /// Runs the kernel on the loaded input.
    pub(crate) fn run(&mut self) {
        self.kernel.run(&self.input, &mut self.output);
    }

    /// Runs the kernel for the torque that holds the arm still at the input's `q`:
    /// `q̇ = 0`, `q_d = q`, `q̇_d = q̈_d = 0`, so `τ = ĝ(q)` (and `ȧ = 0`).
    pub(crate) fn run_gravity(&mut self) {
        use InputBlock::*;
        for b in [Qd, QdDes, QddDes] {
            self.input.get_mut(b).fill(0.0);
        }
        let layout = self.input.layout();
        self.input.as_mut_slice().copy_within(layout.block(Q), layout.block(QDes).start);
        self.kernel.run(&self.input, &mut self.output);
    }

    /// Writes the safe torque into `tau`: gravity hold at the last accepted `q`, or zero.
    pub(crate) fn safe_torque(&mut self, tau: &mut [f64]) {
        if self.accepted {
            self.run_gravity();
            tau.copy_from_slice(self.output.tau());
        } else {
            tau.fill(0.0);
        }
    }

    /// The sliding variable `s = q̇ − q̇_d + Λ(q − q_d)` of the loaded input, entry `k`.
    pub(crate) fn s(&self, k: usize) -> f64 {
        sliding(&self.input, k)
    }
}

/// The sliding variable `s_k = q̇_k − q̇_d,k + Λ_k(q_k − q_d,k)` of a law input.
fn sliding(i: &LawInput, k: usize) -> f64 {
    use InputBlock::*;
    (i.get(Qd)[k] - i.get(QdDes)[k]) + i.get(Lambda)[k] * (i.get(Q)[k] - i.get(QDes)[k])
}

/// `‖s‖` of a law input: what the dead zone gates on.
pub(crate) fn s_norm(i: &LawInput) -> f64 {
    (0..i.layout().n).map(|k| sliding(i, k).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::{StepError, check};

    /// The finiteness check names the first non-finite entry wherever it is (the packed
    /// reduction only says whether there is one), and accepts finite vectors of any length.
    #[test]
    fn check_names_the_first_non_finite_entry() {
        for n in [1, 3, 4, 7, 12, 48] {
            let v: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
            assert!(check("q", &v, n).is_ok(), "{n} entries");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..n {
                    let mut w = v.clone();
                    w[at] = bad;
                    if at + 1 < n {
                        w[n - 1] = f64::NAN;
                    }
                    match check("qd", &w, n) {
                        Err(StepError::NonFinite { what: "qd", joint, value }) => {
                            assert_eq!((joint, value.to_bits()), (at, bad.to_bits()), "{n} entries, {bad} at {at}");
                        }
                        other => panic!("{n} entries, {bad} at {at}: {other:?}"),
                    }
                }
            }
        }
        assert!(matches!(check("q", &[0.0; 3], 4), Err(StepError::Length { what: "q", got: 3, dof: 4 })));
    }

    /// A controller step names the block and joint of a bad entry in any of its five inputs,
    /// and leaves the estimates as they were.
    #[test]
    fn a_step_names_the_bad_entry_of_every_input() {
        use crate::control::{AdaptiveController, Controller, Desired, Remedy};
        use crate::law::ReferenceLaw;
        use crate::model::Robot;
        use crate::simulate::Gains;
        let robot = Robot::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/planar2.toml")).unwrap();
        let gains = Gains { lambda: vec![5.0; 2], kd: vec![10.0; 2], p: vec![0.1; 20], ..Gains::default() };
        let mut c =
            AdaptiveController::new(ReferenceLaw(robot.clone()), &gains, &robot.params(), Remedy::None).unwrap();
        let ok = Desired { q: vec![0.1, 0.2], qd: vec![0.3, 0.4], qdd: vec![0.5, 0.6] };
        c.step(&[0.0, 0.1], &[0.2, 0.3], &ok, 1e-3).unwrap();
        let estimates = c.estimates().to_vec();
        for (what, joint) in [("q", 1), ("qd", 0), ("q_d", 1), ("qd_d", 0), ("qdd_d", 1)] {
            let (mut q, mut qd, mut desired) = (vec![0.0, 0.1], vec![0.2, 0.3], ok.clone());
            let v = match what {
                "q" => &mut q,
                "qd" => &mut qd,
                "q_d" => &mut desired.q,
                "qd_d" => &mut desired.qd,
                _ => &mut desired.qdd,
            };
            v[joint] = f64::INFINITY;
            match c.step(&q, &qd, &desired, 1e-3) {
                Err(StepError::NonFinite { what: w, joint: j, .. }) => assert_eq!((w, j), (what, joint)),
                other => panic!("{what}[{joint}] = inf: {other:?}"),
            }
            assert_eq!(c.estimates(), &estimates[..], "{what}");
        }
    }
}
