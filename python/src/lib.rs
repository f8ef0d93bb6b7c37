//! `arcgen._native`: the Python module over arcgen's built-in robots.
//!
//! Everything here is a thin layer over the Rust crates: the controller is
//! [`AdaptiveController::with_defaults`] on the robot's [`GeneratedKernel`] (exactly what
//! `arcgen simulate` runs), inverse dynamics is [`BuiltRobot::inverse_dynamics`] (what
//! `arcgen dynamics --engine generated` prints), and the trajectories and gains are the
//! simulator's own. This layer only converts and checks arguments: numbers come in as any
//! sequence convertible to a 1-D float64 array and go out as numpy arrays, and every bad argument
//! raises `TypeError` (not numbers) or `ValueError` (wrong length, NaN or ±inf, out of range)
//! with a message that names the argument.

use arcgen::robots::{self as registry, BuiltRobot, GeneratedKernel};
use arcgen_controller::control::{AdaptiveController, Controller as _, Desired, SetupError, StepError};
use arcgen_controller::dynamics::{self, aba, crba, gravity_torque};
use arcgen_controller::law::{InputBlock, LawInput, LawOutput, Layout};
use arcgen_controller::model::export::to_urdf;
use arcgen_controller::simulate::{Config, Gains, Trajectory as SimTrajectory, TrajectoryKind, Tuning};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use numpy::{PyArrayDescrMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PySlice, PyString, PyTuple};

/// `arcgen simulate`'s default run, whose settings are the defaults here (the signatures'
/// `text_signature`s spell them out: 1 kHz, 20 s, multi-sine, seed 1).
fn simulate_defaults() -> Config {
    Config::default()
}

fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

fn type_error(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}

/// The built-in robot called `name`, or a `ValueError` listing them.
fn built(name: &str) -> PyResult<&'static BuiltRobot> {
    registry::by_name(name).ok_or_else(|| {
        value_error(format!("unknown robot `{name}`; built-in robots: {}", registry::names().join(", ")))
    })
}

/// The name of the Python type of `obj`, for messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "an unknown type".into())
}

/// A `robot` argument: the name of a built-in robot (`TypeError` if not a str, `ValueError`
/// listing the robots if unknown).
struct RobotArg(&'static BuiltRobot);

impl<'a, 'py> FromPyObject<'a, 'py> for RobotArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<RobotArg> {
        let name = obj.cast::<PyString>().map_err(|_| {
            type_error(format!("`robot` must be the name of a built-in robot (a str), not {}", type_name(&obj)))
        })?;
        Ok(RobotArg(built(&name.to_cow()?)?))
    }
}

/// A real-number argument called `what` (`TypeError` naming it otherwise).
fn real(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    obj.extract::<f64>().map_err(|_| type_error(format!("`{what}` must be a real number, not {}", type_name(obj))))
}

/// Arguments that are a positive, finite number of seconds, each named in its errors.
macro_rules! seconds_argument {
    ($($(#[$doc:meta])* $name:ident = $arg:literal;)*) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy)]
        struct $name(f64);

        impl<'a, 'py> FromPyObject<'a, 'py> for $name {
            type Error = PyErr;

            fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<$name> {
                check_seconds(real(&obj, $arg)?, $arg).map($name)
            }
        }
    )*};
}

seconds_argument! {
    /// `period`: a control period (s).
    Period = "period";
    /// `duration`: a length of time (s).
    Duration = "duration";
}

/// Reads `obj`, any sequence convertible to a 1-D float64 array, into `out` (cleared first).
///
/// float64 arrays are read in place; lists and tuples element by element; anything else goes
/// through `numpy.asarray(obj, dtype=float64)`. Not numbers: `TypeError`; not 1-D: `ValueError`.
fn read_vector(obj: &Bound<'_, PyAny>, what: &str, out: &mut Vec<f64>) -> PyResult<()> {
    out.clear();
    if let Ok(array) = obj.cast::<PyArray1<f64>>() {
        return read_f64_array(array, what, out);
    }
    if let Ok(array) = obj.cast::<PyUntypedArray>() {
        if array.ndim() != 1 {
            return Err(value_error(format!("`{what}` must be 1-D, got an array of shape {}", shape(array.shape()))));
        }
        let kind = array.dtype().kind();
        if !matches!(kind, b'b' | b'i' | b'u' | b'f') {
            let dtype = array.dtype().str()?.to_string();
            return Err(type_error(format!("`{what}` must hold real numbers, got an array of dtype {dtype}")));
        }
        let converted = obj.call_method1("astype", ("float64",))?;
        return read_f64_array(converted.cast::<PyArray1<f64>>()?, what, out);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut nested = false;
        for (i, item) in obj.try_iter()?.enumerate() {
            let item = item?;
            match item.extract::<f64>() {
                Ok(x) => out.push(x),
                // Nested sequences: numpy tells their shape below.
                Err(_) if item.is_instance_of::<PyList>() || item.is_instance_of::<PyTuple>() => {
                    nested = true;
                    break;
                }
                Err(_) => {
                    return Err(type_error(format!("`{what}[{i}]` must be a real number, not {}", type_name(&item))));
                }
            }
        }
        if !nested {
            return Ok(());
        }
        out.clear();
    }
    let kind = type_name(obj);
    if obj.is_instance_of::<PyString>() || obj.is_none() {
        return Err(type_error(format!("`{what}` must be a 1-D sequence of real numbers, not {kind}")));
    }
    static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let asarray = ASARRAY.import(obj.py(), "numpy", "asarray")?;
    let converted = asarray.call1((obj, "float64")).map_err(|e| {
        type_error(format!("`{what}` must be a 1-D sequence of real numbers, not {kind} ({})", e.value(obj.py())))
    })?;
    let array = converted.cast::<PyUntypedArray>()?;
    match array.ndim() {
        1 => read_f64_array(converted.cast::<PyArray1<f64>>()?, what, out),
        0 => Err(type_error(format!("`{what}` must be a 1-D sequence of real numbers, not {kind}"))),
        _ => Err(value_error(format!("`{what}` must be 1-D, got a sequence of shape {}", shape(array.shape())))),
    }
}

/// A shape as Python writes it: `(2, 3)`.
fn shape(dims: &[usize]) -> String {
    let dims: Vec<String> = dims.iter().map(usize::to_string).collect();
    format!("({})", dims.join(", "))
}

/// Copies a float64 array (contiguous or strided) into `out`.
fn read_f64_array(array: &Bound<'_, PyArray1<f64>>, what: &str, out: &mut Vec<f64>) -> PyResult<()> {
    let view: PyReadonlyArray1<f64> =
        array.try_readonly().map_err(|e| value_error(format!("`{what}` cannot be read: {e}")))?;
    match view.as_slice() {
        Ok(slice) => out.extend_from_slice(slice),
        Err(_) => out.extend(view.as_array().iter().copied()),
    }
    Ok(())
}

/// Checks that `v` has `expected` entries (described as `unit`, e.g. "joints") and is finite.
fn check_vector(v: &[f64], what: &str, expected: usize, robot: &str, unit: &str) -> PyResult<()> {
    if v.len() != expected {
        return Err(value_error(format!(
            "`{what}` has {} entries, robot `{robot}` needs {expected} ({unit})",
            v.len()
        )));
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(value_error(format!("`{what}[{i}]` is {}, not a finite number", v[i]))),
        None => Ok(()),
    }
}

/// A joint vector argument of robot `b`: read, one entry per joint, finite.
fn joint_vector(obj: &Bound<'_, PyAny>, what: &str, b: &BuiltRobot) -> PyResult<Vec<f64>> {
    let mut v = Vec::with_capacity(b.dof);
    read_vector(obj, what, &mut v)?;
    check_vector(&v, what, b.dof, b.name, "one per joint")?;
    Ok(v)
}

/// A parameter vector argument of robot `b`: ten entries per link, finite.
fn param_vector(obj: &Bound<'_, PyAny>, what: &str, b: &BuiltRobot) -> PyResult<Vec<f64>> {
    let mut v = Vec::with_capacity(10 * b.dof);
    read_vector(obj, what, &mut v)?;
    check_vector(&v, what, 10 * b.dof, b.name, "ten per link")?;
    Ok(v)
}

/// A positive, finite number of seconds.
fn check_seconds(x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(value_error(format!("`{what}` = {x} s must be positive and finite")))
    }
}

/// Checks that no gain is negative.
fn check_nonnegative(v: &[f64], what: &str) -> PyResult<()> {
    match v.iter().position(|x| *x < 0.0) {
        Some(i) => Err(value_error(format!("`{what}[{i}]` is {}; gains must not be negative", v[i]))),
        None => Ok(()),
    }
}

fn setup_error(e: SetupError) -> PyErr {
    value_error(e.to_string())
}

fn array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// The names of the built-in robots, e.g. `["puma560", "stanford", ...]`.
#[pyfunction]
fn robots() -> Vec<&'static str> {
    registry::names()
}

/// Degrees of freedom (joints) of a built-in robot.
#[pyfunction]
fn dof(robot: RobotArg) -> PyResult<usize> {
    Ok(robot.0.dof)
}

/// The joints' names, base outwards (the URDF's joint names; `joint1`, … for DH robot files).
#[pyfunction]
fn joint_names(robot: RobotArg) -> PyResult<Vec<&'static str>> {
    Ok(robot.0.model().joint_names())
}

/// The robot file's nominal inertial parameters: ten per link, link-major, each link's
/// `{Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}` about its frame's origin (`J` the inertia
/// tensor's entries, `p = m·c` the first moment). The controller's initial estimates.
#[pyfunction]
fn params<'py>(py: Python<'py>, robot: RobotArg) -> PyResult<Bound<'py, PyArray1<f64>>> {
    Ok(PyArray1::from_vec(py, robot.0.model().params()))
}

/// Joint limits from the robot file, one dict per joint:
/// `{"joint": name, "q": (lower, upper) or None, "qd": float or None, "tau": float or None}`
/// (rad or m, rad/s or m/s, N·m or N; `None` where the file gives no limit).
#[pyfunction]
fn limits<'py>(py: Python<'py>, robot: RobotArg) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for link in &robot.0.model().links {
        let d = PyDict::new(py);
        d.set_item("joint", &link.joint_name)?;
        d.set_item("q", link.limits.q.map(|[lo, hi]| (lo, hi)))?;
        d.set_item("qd", link.limits.qd)?;
        d.set_item("tau", link.limits.tau)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The files the robot was built from, as `(path, text)` pairs: the robot file (path relative to
/// the repository root) first, then the URDF it names, if any.
#[pyfunction]
fn robot_files(robot: RobotArg) -> PyResult<Vec<(&'static str, &'static str)>> {
    Ok(robot.0.files.to_vec())
}

/// The robot's model as URDF text, exactly what `arcgen export --robot ROBOT` writes (DH frames
/// become joint origins; inertias are placed in each URDF link's frame), for MuJoCo, Pinocchio
/// or RViz.
#[pyfunction]
fn export_urdf(robot: RobotArg) -> PyResult<String> {
    let b = robot.0;
    Ok(to_urdf(b.model(), b.name))
}

/// Inverse dynamics `τ(q, q̇, q̈)` through the robot's generated kernel (the adaptive law with
/// `Λ = 0`, the desired motion equal to the state and the nominal parameters, so `τ = Y a`):
/// bit-identical to `arcgen dynamics --engine generated`.
#[pyfunction]
fn inverse_dynamics<'py>(
    py: Python<'py>,
    robot: RobotArg,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    qdd: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let b = robot.0;
    let (q, qd, qdd) = (joint_vector(q, "q", b)?, joint_vector(qd, "qd", b)?, joint_vector(qdd, "qdd", b)?);
    let mut tau = vec![0.0; b.dof];
    b.inverse_dynamics(&q, &qd, &qdd, &mut tau).map_err(|e| value_error(e.to_string()))?;
    Ok(PyArray1::from_vec(py, tau))
}

/// Inverse dynamics `τ(q, q̇, q̈)` by the reference recursive Newton–Euler algorithm (nalgebra,
/// the oracle the generated code is checked against; `arcgen dynamics --engine reference`).
/// Equal to `inverse_dynamics` to rounding, not bit for bit.
#[pyfunction]
fn rnea<'py>(
    py: Python<'py>,
    robot: RobotArg,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    qdd: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let b = robot.0;
    let (q, qd, qdd) = (joint_vector(q, "q", b)?, joint_vector(qd, "qd", b)?, joint_vector(qdd, "qdd", b)?);
    Ok(array(py, dynamics::rnea(b.model(), &q, &qd, &qdd).as_slice()))
}

/// Gravity torque `g(q)` with the nominal parameters (the torque that holds the arm still at `q`).
#[pyfunction]
fn gravity<'py>(py: Python<'py>, robot: RobotArg, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let b = robot.0;
    let q = joint_vector(q, "q", b)?;
    Ok(array(py, gravity_torque(b.model(), &q).as_slice()))
}

/// The joint-space mass matrix `H(q)` (n × n, symmetric positive definite) by the composite
/// rigid-body algorithm, with the nominal parameters.
#[pyfunction]
fn mass_matrix<'py>(py: Python<'py>, robot: RobotArg, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let b = robot.0;
    let q = joint_vector(q, "q", b)?;
    let h = crba(b.model(), &q);
    let rows: Vec<Vec<f64>> = (0..b.dof).map(|i| (0..b.dof).map(|j| h[(i, j)]).collect()).collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| value_error(e.to_string()))
}

/// Forward dynamics `q̈(q, q̇, τ)` by the articulated-body algorithm with the nominal parameters
/// (what `arcgen simulate`'s plant integrates, there with the payload added).
#[pyfunction]
fn forward_dynamics<'py>(
    py: Python<'py>,
    robot: RobotArg,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let b = robot.0;
    let (q, qd, tau) = (joint_vector(q, "q", b)?, joint_vector(qd, "qd", b)?, joint_vector(tau, "tau", b)?);
    Ok(array(py, aba(b.model(), &q, &qd, &tau).as_slice()))
}

/// One raw run of the robot's generated adaptive law on the flat input (27·n entries:
/// `q, qd, q_d, qd_d, qdd_d, lambda, kd` with n each, then `p` and `a` with 10·n each; see
/// `law_layout`). Returns the flat output (11·n entries): `τ = Y(q, q̇, q̇_r, q̈_r) â − K_d s`
/// (n), then `ȧ = −P Yᵀ s` (10·n). No integration, no estimates kept: `Controller` does that.
#[pyfunction]
fn law<'py>(py: Python<'py>, robot: RobotArg, input: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let b = robot.0;
    let layout = Layout { n: b.dof };
    let mut v = Vec::with_capacity(layout.input_len());
    read_vector(input, "input", &mut v)?;
    check_vector(&v, "input", layout.input_len(), b.name, "27 per joint")?;
    let mut flat = LawInput::zeros(b.dof);
    flat.as_mut_slice().copy_from_slice(&v);
    let mut out = LawOutput::zeros(b.dof);
    b.step(&flat, &mut out).map_err(|e| value_error(e.to_string()))?;
    Ok(array(py, out.as_slice()))
}

/// Where each block sits in `law`'s flat input and output, as slices:
/// `{"input": {"q": slice, "qd": …, "q_d": …, "qd_d": …, "qdd_d": …, "lambda": …, "kd": …,
/// "p": …, "a": …}, "output": {"tau": slice, "a_dot": slice}}`.
#[pyfunction]
fn law_layout<'py>(py: Python<'py>, robot: RobotArg) -> PyResult<Bound<'py, PyDict>> {
    let layout = Layout { n: robot.0.dof };
    let slice = |r: std::ops::Range<usize>| PySlice::new(py, r.start as isize, r.end as isize, 1);
    let input = PyDict::new(py);
    for block in InputBlock::ALL {
        input.set_item(block.ident(), slice(layout.block(block)))?;
    }
    let output = PyDict::new(py);
    output.set_item("tau", slice(layout.tau()))?;
    output.set_item("a_dot", slice(layout.a_dot()))?;
    let d = PyDict::new(py);
    d.set_item("input", input)?;
    d.set_item("output", output)?;
    Ok(d)
}

/// The gains `arcgen simulate` derives for the robot: `{"lambda_": Λ (n), "kd": K_d (n),
/// "p": P (10·n)}` from the nominal model along the default multi-sine trajectory over
/// `duration` seconds at control period `period` (default tuning: λ = 10/s, bandwidth 20/s,
/// adaptation 10/s). `Controller(robot, period=period)` starts with exactly these.
#[pyfunction]
#[pyo3(
    signature = (robot, period = Period(simulate_defaults().period()), duration = Duration(simulate_defaults().duration)),
    text_signature = "(robot, period=0.001, duration=20.0)"
)]
fn default_gains<'py>(
    py: Python<'py>,
    robot: RobotArg,
    period: Period,
    duration: Duration,
) -> PyResult<Bound<'py, PyDict>> {
    let (b, period, duration) = (robot.0, period.0, duration.0);
    let model = b.model();
    let trajectory = SimTrajectory::multisine(model);
    let gains = py.detach(|| Gains::for_robot(model, &trajectory, duration, period, &Tuning::default()));
    let d = PyDict::new(py);
    d.set_item("lambda_", array(py, &gains.lambda))?;
    d.set_item("kd", array(py, &gains.kd))?;
    d.set_item("p", array(py, &gains.p))?;
    Ok(d)
}

/// The Slotine–Li adaptive controller of a built-in robot, run by its generated kernel:
/// `τ = Y(q, q̇, q̇_r, q̈_r) â − K_d s`, `ȧ = −P Yᵀ s` integrated by the trapezoidal rule over
/// each step's `dt`, the estimates kept in the default projection box about the nominal
/// parameters. With no gains given it is exactly the adaptive controller `arcgen simulate`
/// runs (gains from `default_gains(robot, period)`); `lambda_`, `kd` and `p` replace those
/// gains (any left `None` keep their default).
///
/// One `Controller` must not be stepped from two threads at once: use one per thread, or a
/// lock (concurrent use raises `RuntimeError`, it never corrupts the state). Stepping releases
/// the GIL while the kernel runs.
#[pyclass(module = "arcgen")]
struct Controller {
    robot: &'static BuiltRobot,
    inner: AdaptiveController<GeneratedKernel>,
    period: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    desired: Desired,
}

impl Controller {
    /// Rejects the cycle: the controller commands its safe torque (gravity hold at the last
    /// accepted position, or zero), the estimates stay as they are, and `err` is raised.
    fn reject(&mut self, err: PyErr) -> PyErr {
        // A NaN time step is rejected before any input is looked at.
        let _ = self.inner.step(&[], &[], &self.desired, f64::NAN);
        err
    }

    /// Reads the five vectors of a step into the controller's buffers.
    fn load(
        &mut self,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        q_d: &Bound<'_, PyAny>,
        qd_d: &Bound<'_, PyAny>,
        qdd_d: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        read_vector(q, "q", &mut self.q)?;
        read_vector(qd, "qd", &mut self.qd)?;
        read_vector(q_d, "q_d", &mut self.desired.q)?;
        read_vector(qd_d, "qd_d", &mut self.desired.qd)?;
        read_vector(qdd_d, "qdd_d", &mut self.desired.qdd)
    }

    /// A copy of one gain block of the law input.
    fn gains_of(&self, block: InputBlock) -> Vec<f64> {
        self.inner.input().get(block).to_vec()
    }
}

#[pymethods]
impl Controller {
    /// `Controller(robot, lambda_=None, kd=None, p=None, period=0.001)`: `lambda_` (Λ, 1/s) and
    /// `kd` (K_d) have one entry per joint, `p` (adaptation gains) ten per link; all finite and
    /// not negative. `period` (s) is the control period the default gains are tuned for.
    #[new]
    #[pyo3(
        signature = (robot, lambda_ = None, kd = None, p = None, period = Period(simulate_defaults().period())),
        text_signature = "(robot, lambda_=None, kd=None, p=None, period=0.001)"
    )]
    fn new(
        py: Python<'_>,
        robot: RobotArg,
        lambda_: Option<&Bound<'_, PyAny>>,
        kd: Option<&Bound<'_, PyAny>>,
        p: Option<&Bound<'_, PyAny>>,
        period: Period,
    ) -> PyResult<Controller> {
        let (b, period) = (robot.0, period.0);
        let lambda_ = lambda_.map(|v| joint_vector(v, "lambda_", b)).transpose()?;
        let kd = kd.map(|v| joint_vector(v, "kd", b)).transpose()?;
        let p = p.map(|v| param_vector(v, "p", b)).transpose()?;
        for (v, what) in [(&lambda_, "lambda_"), (&kd, "kd"), (&p, "p")] {
            if let Some(v) = v {
                check_nonnegative(v, what)?;
            }
        }
        let inner = py
            .detach(|| AdaptiveController::with_defaults(GeneratedKernel(b), b.model(), period))
            .map_err(setup_error)?;
        let mut c = Controller { robot: b, inner, period, q: vec![], qd: vec![], desired: Desired::zeros(b.dof) };
        if lambda_.is_some() || kd.is_some() || p.is_some() {
            let lambda_ = lambda_.unwrap_or_else(|| c.gains_of(InputBlock::Lambda));
            let kd = kd.unwrap_or_else(|| c.gains_of(InputBlock::Kd));
            let p = p.unwrap_or_else(|| c.gains_of(InputBlock::P));
            c.inner.set_gains(&lambda_, &kd, &p).map_err(setup_error)?;
        }
        Ok(c)
    }

    /// One control cycle: the measured state `q`, `qd`, the desired motion `q_d`, `qd_d`,
    /// `qdd_d` (one entry per joint each) and the time `dt` (s) since the previous cycle.
    /// Returns the torque τ (n) to apply until the next cycle.
    ///
    /// Raises `ValueError` (wrong length, NaN or ±inf, `dt` not positive and finite) or
    /// `TypeError` (not numbers) naming the argument; the cycle is then rejected: `tau` holds
    /// the safe torque (gravity hold at the last accepted position with the current estimates,
    /// zero if no cycle was accepted yet) and the estimates are left bit-for-bit unchanged.
    #[pyo3(signature = (q, qd, q_d, qd_d, qdd_d, dt))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        qd_d: &Bound<'py, PyAny>,
        qdd_d: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dt = match real(dt, "dt") {
            Ok(dt) => dt,
            Err(e) => return Err(self.reject(e)),
        };
        if let Err(e) = self.load(q, qd, q_d, qd_d, qdd_d) {
            return Err(self.reject(e));
        }
        let Controller { inner, q, qd, desired, .. } = self;
        match py.detach(|| inner.step(q, qd, desired, dt).map(|_| ())) {
            Ok(()) => Ok(array(py, self.inner.tau())),
            Err(e) => Err(value_error(step_message(&e, self.robot))),
        }
    }

    /// Replaces the gains: `lambda_` and `kd` one per joint, `p` ten per link (finite, not
    /// negative). The estimates and their integration carry on.
    #[pyo3(signature = (lambda_, kd, p))]
    fn set_gains(&mut self, lambda_: &Bound<'_, PyAny>, kd: &Bound<'_, PyAny>, p: &Bound<'_, PyAny>) -> PyResult<()> {
        let b = self.robot;
        let (lambda_, kd, p) =
            (joint_vector(lambda_, "lambda_", b)?, joint_vector(kd, "kd", b)?, param_vector(p, "p", b)?);
        check_nonnegative(&lambda_, "lambda_")?;
        check_nonnegative(&kd, "kd")?;
        check_nonnegative(&p, "p")?;
        self.inner.set_gains(&lambda_, &kd, &p).map_err(setup_error)
    }

    /// The parameter estimates â (10·n, the order of `params`), a copy. Settable: ten finite
    /// entries per link (`ValueError` otherwise, the estimates then unchanged); the
    /// integration restarts at the next step.
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.estimates())
    }

    #[setter]
    fn set_estimates(&mut self, estimates: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = param_vector(estimates, "estimates", self.robot)?;
        self.inner.set_estimates(&v).map_err(setup_error)
    }

    /// The torque of the last step (the safe torque after a rejected one; zeros before the
    /// first), a copy.
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.tau())
    }

    /// The flat law input (27·n, see `law_layout`) of the last kernel run: the state, desired
    /// motion, gains and the estimates that step's torque used, so that
    /// `law(robot, c.last_input)[:n]` equals `c.tau` bit for bit. A copy.
    #[getter]
    fn last_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.input().as_slice())
    }

    /// Degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.robot.dof
    }

    /// The robot's name.
    #[getter]
    fn robot(&self) -> &'static str {
        self.robot.name
    }

    /// The control period (s) the default gains were tuned for.
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }

    /// Λ (n, 1/s), a copy.
    #[getter]
    fn lambda_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.input().get(InputBlock::Lambda))
    }

    /// K_d (n), a copy.
    #[getter]
    fn kd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.input().get(InputBlock::Kd))
    }

    /// The adaptation gains P (10·n), a copy.
    #[getter]
    fn p<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.input().get(InputBlock::P))
    }

    fn __repr__(&self) -> String {
        format!("arcgen.Controller('{}', dof={}, period={:?})", self.robot.name, self.robot.dof, self.period)
    }
}

/// A rejected step's message, naming the argument (and the robot for a wrong length).
fn step_message(e: &StepError, robot: &BuiltRobot) -> String {
    match e {
        StepError::Length { what, got, dof } => {
            format!("`{what}` has {got} entries, robot `{}` needs {dof} (one per joint)", robot.name)
        }
        StepError::NonFinite { what, joint, value } => format!("`{what}[{joint}]` is {value}, not a finite number"),
        StepError::TimeStep(dt) => format!("`dt` = {dt} s must be positive and finite"),
        // Only the parallel controller, which this module does not wrap, fails so.
        StepError::Executor(_) => e.to_string(),
    }
}

/// A `kind` argument: `"multisine"` or `"quintic"`.
struct Kind(TrajectoryKind);

impl<'a, 'py> FromPyObject<'a, 'py> for Kind {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Kind> {
        let name = obj.cast::<PyString>().map_err(|_| {
            type_error(format!("`kind` must be \"multisine\" or \"quintic\" (a str), not {}", type_name(&obj)))
        })?;
        match &*name.to_cow()? {
            "multisine" => Ok(Kind(TrajectoryKind::MultiSine)),
            "quintic" => Ok(Kind(TrajectoryKind::Quintic)),
            other => Err(value_error(format!("unknown trajectory `kind` {other:?}; kinds: multisine, quintic"))),
        }
    }
}

/// A `seed` argument: an integer in `[0, 2**64)`.
struct Seed(u64);

impl<'a, 'py> FromPyObject<'a, 'py> for Seed {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Seed> {
        if let Ok(seed) = obj.extract::<u64>() {
            return Ok(Seed(seed));
        }
        if obj.extract::<i128>().is_ok() {
            return Err(value_error(format!("`seed` = {} must be an integer in [0, 2**64)", &*obj)));
        }
        Err(type_error(format!("`seed` must be an integer, not {}", type_name(&obj))))
    }
}

/// A desired joint trajectory of `arcgen simulate`, with exact derivatives, within the robot
/// file's joint limits: `kind="multisine"` (the default: three cosines per joint, persistently
/// exciting) or `"quintic"` (point-to-point moves through waypoints drawn from `seed` over
/// `duration` seconds). Immutable; safe to share between threads.
#[pyclass(module = "arcgen", frozen)]
struct Trajectory {
    robot: &'static BuiltRobot,
    kind: TrajectoryKind,
    duration: f64,
    seed: u64,
    inner: SimTrajectory,
}

#[pymethods]
impl Trajectory {
    /// `Trajectory(robot, kind="multisine", duration=20.0, seed=1)`: the trajectory
    /// `arcgen simulate --robot ROBOT --trajectory KIND --duration DURATION --seed SEED` follows.
    #[new]
    #[pyo3(
        signature = (robot, kind = Kind(simulate_defaults().trajectory), duration = Duration(simulate_defaults().duration), seed = Seed(simulate_defaults().seed)),
        text_signature = "(robot, kind='multisine', duration=20.0, seed=1)"
    )]
    fn new(robot: RobotArg, kind: Kind, duration: Duration, seed: Seed) -> PyResult<Trajectory> {
        let (b, kind, duration, seed) = (robot.0, kind.0, duration.0, seed.0);
        let inner = SimTrajectory::new(kind, b.model(), duration, seed);
        Ok(Trajectory { robot: b, kind, duration, seed, inner })
    }

    /// `(q_d, qd_d, qdd_d)` at time `t` (s), each an array of n: the desired position, velocity
    /// and acceleration.
    #[allow(clippy::type_complexity)]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let t = real(t, "t")?;
        if !t.is_finite() {
            return Err(value_error(format!("`t` = {t} s must be finite")));
        }
        let mut d = Desired::zeros(self.robot.dof);
        self.inner.eval(t, &mut d);
        Ok((PyArray1::from_vec(py, d.q), PyArray1::from_vec(py, d.qd), PyArray1::from_vec(py, d.qdd)))
    }

    /// The centre of the motion (n), the configuration the default gains are tuned about.
    fn centre<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.centre())
    }

    /// The robot's name.
    #[getter]
    fn robot(&self) -> &'static str {
        self.robot.name
    }

    /// Degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.robot.dof
    }

    /// `"multisine"` or `"quintic"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.name()
    }

    /// The duration (s) the waypoints span (quintic; a multi-sine goes on for ever).
    #[getter]
    fn duration(&self) -> f64 {
        self.duration
    }

    /// The seed of the quintic waypoints.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    fn __repr__(&self) -> String {
        format!(
            "arcgen.Trajectory('{}', kind='{}', duration={:?}, seed={})",
            self.robot.name,
            self.kind.name(),
            self.duration,
            self.seed
        )
    }
}

/// arcgen's built-in robots from Python: the generated Slotine–Li adaptive controller, the
/// simulator's trajectories and gains, and the robots' dynamics and files.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Controller>()?;
    m.add_class::<Trajectory>()?;
    m.add_function(wrap_pyfunction!(robots, m)?)?;
    m.add_function(wrap_pyfunction!(dof, m)?)?;
    m.add_function(wrap_pyfunction!(joint_names, m)?)?;
    m.add_function(wrap_pyfunction!(params, m)?)?;
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    m.add_function(wrap_pyfunction!(robot_files, m)?)?;
    m.add_function(wrap_pyfunction!(export_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(rnea, m)?)?;
    m.add_function(wrap_pyfunction!(gravity, m)?)?;
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(law, m)?)?;
    m.add_function(wrap_pyfunction!(law_layout, m)?)?;
    m.add_function(wrap_pyfunction!(default_gains, m)?)?;
    Ok(())
}
