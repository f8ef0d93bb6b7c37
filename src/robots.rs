//! The robots built into this binary: each robot file with its generated kernel and listing.
//!
//! `build.rs` writes the table [`BUILT`] (and one module per robot, e.g. [`puma560`]);
//! this module gives it a safe, by-name interface.

use std::sync::OnceLock;

use arcgen_controller::executor::Calibration;
use arcgen_controller::law::{EstimateUpdate, LawInput, LawKernel, LawOutput};
use arcgen_controller::model::{ModelError, Robot};
use arcgen_controller::taskgraph::GeneratedGraph;

include!(concat!(env!("OUT_DIR"), "/robots.rs"));

/// A robot compiled into this binary.
#[derive(Debug)]
pub struct BuiltRobot {
    /// Robot name (module name), e.g. `puma560`.
    pub name: &'static str,
    /// Path of the robot file, relative to the workspace root.
    pub source: &'static str,
    /// The files the robot was read from, as built: `(path, text)`, the robot file first, then
    /// the URDF it names (if any).
    pub files: &'static [(&'static str, &'static str)],
    /// The generated `EQUATIONS.md`.
    pub equations: &'static str,
    /// Degrees of freedom.
    pub dof: usize,
    /// Operations of the generated kernel: mul, add, neg, sin/cos.
    pub ops: [u64; 4],
    /// Operations of the naive dense formulation: mul, add, neg, sin/cos.
    pub naive_ops: [u64; 4],
    /// Generated task graphs, one per preset (`coarse`, `fine`).
    pub graphs: &'static [&'static GeneratedGraph],
    kernel: fn(&[f64], &mut [f64]),
    plain: fn(&[f64], &mut [f64]),
    batch: fn(&[[f64; 4]], &mut [[f64; 4]]),
    updating: fn(&mut [f64], &mut [f64], &mut EstimateUpdate<'_>),
}

/// A vector, law input or output whose joint count does not match the kernel.
#[derive(Debug, thiserror::Error)]
#[error("robot `{robot}` has {dof} joints, but the {what} is laid out for {got}")]
pub struct DofMismatch {
    /// The robot.
    pub robot: &'static str,
    /// Its joints.
    pub dof: usize,
    /// `input`, `output`, or the vector (`q`, `qd`, `qdd`, `tau`).
    pub what: &'static str,
    /// The joint count of the buffer.
    pub got: usize,
}

impl BuiltRobot {
    /// The robot model, parsed from the embedded robot file (and URDF).
    pub fn robot(&self) -> Result<Robot, ModelError> {
        Robot::from_embedded(self.files)
    }

    /// The robot file's text, as built.
    pub fn robot_file(&self) -> &'static str {
        self.files[0].1
    }

    /// Calibrates `graphs` (this robot's presets, or some of them) on this machine, this
    /// robot's fused kernel timed with them (see [`Calibration::measure`]).
    pub fn calibrate(&self, graphs: &[&'static GeneratedGraph], input: &LawInput) -> Calibration {
        Calibration::measure(graphs, input, |i, o| self.step(i, o).expect("buffers sized for the robot"))
    }

    /// Runs the generated kernel: one control cycle of the adaptive law (fused multiply-adds
    /// where the CPU has FMA).
    pub fn step(&self, input: &LawInput, out: &mut LawOutput) -> Result<(), DofMismatch> {
        self.check(input, out)?;
        (self.kernel)(input.as_slice(), out.as_mut_slice());
        Ok(())
    }

    /// One adaptive cycle in one pass (the generated `step_updating`): `ȧ`, then `update(ȧ, â)`
    /// on the input's estimates in place, then `τ` from them; the bits of `step`, `update`, `step`.
    pub fn step_updating(
        &self,
        input: &mut LawInput,
        out: &mut LawOutput,
        update: &mut EstimateUpdate<'_>,
    ) -> Result<(), DofMismatch> {
        self.check(input, out)?;
        (self.updating)(input.as_mut_slice(), out.as_mut_slice(), update);
        Ok(())
    }

    /// The kernel in plain arithmetic: what [`BuiltRobot::step`] computes on a CPU without FMA.
    pub fn step_plain(&self, input: &LawInput, out: &mut LawOutput) -> Result<(), DofMismatch> {
        self.check(input, out)?;
        (self.plain)(input.as_slice(), out.as_mut_slice());
        Ok(())
    }

    /// Four cycles at once, one per SIMD lane: `input[i][j]` is input scalar `i` of state `j`
    /// (`27·dof` rows), likewise `out` (`11·dof` rows).
    pub fn step4(&self, input: &[[f64; 4]], out: &mut [[f64; 4]]) -> Result<(), DofMismatch> {
        let layout = arcgen_controller::law::Layout { n: self.dof };
        let mismatch = |what, got| DofMismatch { robot: self.name, dof: self.dof, what, got };
        if input.len() != layout.input_len() {
            return Err(mismatch("batched input", input.len() / 27));
        }
        if out.len() != layout.output_len() {
            return Err(mismatch("batched output", out.len() / 11));
        }
        (self.batch)(input, out);
        Ok(())
    }

    fn check(&self, input: &LawInput, out: &LawOutput) -> Result<(), DofMismatch> {
        let mismatch = |what, got| DofMismatch { robot: self.name, dof: self.dof, what, got };
        if input.layout().n != self.dof {
            return Err(mismatch("input", input.layout().n));
        }
        if out.layout().n != self.dof {
            return Err(mismatch("output", out.layout().n));
        }
        Ok(())
    }
}

/// A flat law input or output (see [`arcgen_controller::law::Layout`]) of the wrong length.
#[derive(Debug, thiserror::Error)]
#[error("robot `{robot}` has {dof} joints, so the flat law {what} needs {expected} entries, not {got}")]
pub struct FlatLengthMismatch {
    /// The robot.
    pub robot: &'static str,
    /// Its joints.
    pub dof: usize,
    /// `input` or `output`.
    pub what: &'static str,
    /// Entries needed: `27·dof` for the input, `11·dof` for the output.
    pub expected: usize,
    /// Entries given.
    pub got: usize,
}

impl BuiltRobot {
    /// Runs the generated kernel on flat arrays laid out as [`arcgen_controller::law::Layout`]
    /// says (input `27·dof`, output `11·dof`), with no copy: the same function, and so the same
    /// bits, as [`BuiltRobot::step`]. What the C API's `arcgen_law` calls on the caller's arrays.
    pub fn step_flat(&self, input: &[f64], out: &mut [f64]) -> Result<(), FlatLengthMismatch> {
        let layout = arcgen_controller::law::Layout { n: self.dof };
        for (what, expected, got) in
            [("input", layout.input_len(), input.len()), ("output", layout.output_len(), out.len())]
        {
            if got != expected {
                return Err(FlatLengthMismatch { robot: self.name, dof: self.dof, what, expected, got });
            }
        }
        (self.kernel)(input, out);
        Ok(())
    }

    /// The robot model, parsed once from the embedded files and kept (the files were validated
    /// when the robot was generated, so this cannot fail for a robot in [`BUILT`]).
    pub fn model(&'static self) -> &'static Robot {
        static MODELS: OnceLock<Vec<OnceLock<Robot>>> = OnceLock::new();
        let models = MODELS.get_or_init(|| BUILT.iter().map(|_| OnceLock::new()).collect());
        let index = BUILT.iter().position(|b| std::ptr::eq(b, self)).expect("a BuiltRobot comes from BUILT");
        models[index].get_or_init(|| self.robot().unwrap_or_else(|e| panic!("built-in robot `{}`: {e}", self.name)))
    }

    /// Inverse dynamics `τ(q, q̇, q̈)` through the generated kernel: with `Λ = 0`, the desired
    /// motion equal to the state (`q̇_r = q̇`, `q̈_r = q̈`, `s = 0`) and `â` the robot file's
    /// parameters, the law's torque is `Y a`, the rigid-body inverse dynamics. What
    /// `arcgen dynamics --engine generated`, the C API and Python compute.
    pub fn inverse_dynamics(
        &'static self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) -> Result<(), DofMismatch> {
        use arcgen_controller::law::InputBlock::*;
        for (what, v) in [("q", q), ("qd", qd), ("qdd", qdd), ("tau", &*tau)] {
            if v.len() != self.dof {
                return Err(DofMismatch { robot: self.name, dof: self.dof, what, got: v.len() });
            }
        }
        let mut input = LawInput::zeros(self.dof);
        for (b, v) in [(Q, q), (QDes, q), (Qd, qd), (QdDes, qd), (QddDes, qdd)] {
            input.get_mut(b).copy_from_slice(v);
        }
        input.get_mut(AHat).copy_from_slice(&self.model().params());
        let mut out = LawOutput::zeros(self.dof);
        self.step(&input, &mut out)?;
        tau.copy_from_slice(out.tau());
        Ok(())
    }

    /// The task graph of a preset.
    pub fn graph(&self, preset: &str) -> Option<&'static GeneratedGraph> {
        self.graphs.iter().copied().find(|g| g.preset == preset)
    }
}

/// The built-in robot called `name`.
pub fn by_name(name: &str) -> Option<&'static BuiltRobot> {
    BUILT.iter().find(|r| r.name == name)
}

/// Names of all built-in robots.
pub fn names() -> Vec<&'static str> {
    BUILT.iter().map(|r| r.name).collect()
}

/// A built-in robot's generated kernel, as the simulator and executor use it. Lengths are
/// checked once by the caller ([`BuiltRobot::step`] checks them on every call).
#[derive(Clone, Copy, Debug)]
pub struct GeneratedKernel(pub &'static BuiltRobot);

impl LawKernel for GeneratedKernel {
    fn dof(&self) -> usize {
        self.0.dof
    }
    fn run(&mut self, input: &LawInput, out: &mut LawOutput) {
        if let Err(e) = self.0.step(input, out) {
            panic!("{e}");
        }
    }
    fn run_updating(&mut self, input: &mut LawInput, out: &mut LawOutput, update: &mut EstimateUpdate<'_>) {
        if let Err(e) = self.0.step_updating(input, out, update) {
            panic!("{e}");
        }
    }
}
