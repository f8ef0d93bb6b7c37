//! The C ABI of arcgen: the built-in robots, their inverse dynamics and generated Slotine–Li law,
//! and the adaptive controller `arcgen simulate` runs, for C and C++ programs (a ros2_control
//! hardware or controller plugin, a benchmark harness).
//!
//! Built as `libarcgen_c.a` and `libarcgen_c.so`; the header `include/arcgen.h` is generated from
//! this file by cbindgen (`cbindgen.toml`) and checked in: `tests/header.rs` fails when it is
//! stale, and `cargo test -p arcgen-c --test header -- --ignored` rewrites it. The doc comments
//! of the exported items below are the header's documentation, so they speak C.
//!
//! Every exported function runs its body under `catch_unwind` (see `boundary.rs`): no panic
//! crosses into C, NULL pointers and unknown robots are error codes, and the message is kept per
//! thread for `arcgen_last_error`. The functions are `unsafe` for Rust callers because they
//! dereference the caller's pointers; what they require is each one's `# Safety` section.

#![deny(unsafe_op_in_unsafe_fn)]

mod boundary;

use std::ffi::{CStr, CString, c_char, c_int};
use std::ptr;
use std::sync::OnceLock;

use arcgen::robots::{BUILT, BuiltRobot, GeneratedKernel};
use arcgen_controller::control::{AdaptiveController, Controller, Desired};
use arcgen_controller::law::{InputBlock, Layout};

use boundary::{Failure, Out, doubles, doubles_mut, finite, handle, handle_mut, overlap, run, status};

/// The status every function returning int gives: ARCGEN_OK (0) or a negative error code, with
/// the message in arcgen_last_error(). (An enum rather than #defines so that C++ can switch on
/// it; the functions return int, so compare directly: `if (arcgen_...(...) != ARCGEN_OK)`.)
#[repr(C)]
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArcgenStatus {
    /// Success.
    ARCGEN_OK = 0,
    /// A required pointer argument is NULL. The message names the argument.
    ARCGEN_ERROR_NULL = -1,
    /// The robot name is not a built-in robot's (or not valid UTF-8). The message lists the
    /// built-in robots.
    ARCGEN_ERROR_UNKNOWN_ROBOT = -2,
    /// An argument's value is refused: NaN or infinite input (the message names the input and
    /// the joint or index, e.g. "input `q[2]` is NaN, not a finite number"), a time step or
    /// control period that is not positive and finite, a negative adaptation gain, overlapping
    /// input and output arrays, or a misaligned pointer.
    ARCGEN_ERROR_INVALID_INPUT = -3,
    /// An internal error (a bug in arcgen; please report the message). The call did not
    /// complete; a controller it was given may be inconsistent and should be freed.
    ARCGEN_ERROR_PANIC = -4,
}

impl ArcgenStatus {
    /// The status as the int the functions return.
    pub const fn code(self) -> c_int {
        self as c_int
    }
}

/// Major version of this header (the library's is arcgen_version()).
pub const ARCGEN_VERSION_MAJOR: c_int = 0;
/// Minor version of this header.
pub const ARCGEN_VERSION_MINOR: c_int = 1;
/// Patch version of this header.
pub const ARCGEN_VERSION_PATCH: c_int = 0;

/// Inertial parameters per link, in the order {Jxx, Jyy, Jzz, Jxy, Jxz, Jyz, px, py, pz, m}:
/// the inertia tensor about the link frame's origin (kg·m²), the first moment p = m·c (kg·m),
/// the mass (kg). Links from the base; a robot with n joints has 10·n parameters.
pub const ARCGEN_PARAMS_PER_LINK: usize = 10;
/// Entries of the raw law's input per joint (see arcgen_law).
pub const ARCGEN_LAW_INPUT_PER_JOINT: usize = 27;
/// Entries of the raw law's output per joint (see arcgen_law).
pub const ARCGEN_LAW_OUTPUT_PER_JOINT: usize = 11;

/// The control period arcgen_controller_new uses (s): 1 kHz.
const DEFAULT_PERIOD: f64 = 1e-3;

/// An adaptive controller for one built-in robot: the Slotine–Li law with its parameter
/// estimates, gains, and its own buffers (a control cycle allocates nothing). Opaque; create it
/// with arcgen_controller_new or arcgen_controller_new_for_period, free it with
/// arcgen_controller_free.
pub struct ArcgenController {
    robot: &'static BuiltRobot,
    law: AdaptiveController<GeneratedKernel>,
    desired: Desired,
}

/// The message of the last failed call on the calling thread, e.g.
/// "arcgen_controller_step: input `qd[3]` is NaN, not a finite number"; "" if the last call
/// succeeded (or none was made).
///
/// Every function that returns a status code or a pointer that may be NULL sets or clears the
/// message; arcgen_last_error, arcgen_version, arcgen_robot_count and arcgen_controller_free
/// leave it as it is (so it can be read after freeing a controller). The string belongs to the
/// library: it stays valid until the next call of an arcgen function on the same thread (copy it
/// to keep it). Never NULL. Thread-safe: each thread has its own message.
#[unsafe(no_mangle)]
pub extern "C" fn arcgen_last_error() -> *const c_char {
    boundary::last_error()
}

/// The library's version, "MAJOR.MINOR.PATCH" (static string, never NULL). Compare with
/// ARCGEN_VERSION_MAJOR etc. to check that the header and library match.
#[unsafe(no_mangle)]
pub extern "C" fn arcgen_version() -> *const c_char {
    const VERSION: &CStr = match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
        Ok(v) => v,
        Err(_) => panic!("the package version has no NUL"),
    };
    VERSION.as_ptr()
}

/// Number of robots built into the library (each with its generated kernel).
#[unsafe(no_mangle)]
pub extern "C" fn arcgen_robot_count() -> usize {
    BUILT.len()
}

/// The NUL-terminated names of the built-in robots (`BUILT` order), made once.
fn robot_names() -> &'static [CString] {
    static NAMES: OnceLock<Vec<CString>> = OnceLock::new();
    NAMES.get_or_init(|| {
        BUILT.iter().map(|r| CString::new(r.name).expect("robot names are identifiers, without NUL")).collect()
    })
}

/// The name of built-in robot i (0 ≤ i < arcgen_robot_count()), e.g. "puma560": a static string
/// owned by the library, valid for the life of the program. NULL past the end (the message says
/// so).
#[unsafe(no_mangle)]
pub extern "C" fn arcgen_robot_name(i: usize) -> *const c_char {
    run("arcgen_robot_name", || {
        robot_names().get(i).map(|name| name.as_ptr()).ok_or_else(|| {
            Failure::invalid(format_args!("index {i} is past the last robot ({} built in)", BUILT.len()))
        })
    })
    .unwrap_or(ptr::null())
}

/// Writes the joint count of the built-in robot `robot` (a NUL-terminated name such as
/// "puma560") to *n. Every array argument of this library is sized by it.
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL or ARCGEN_ERROR_UNKNOWN_ROBOT (then *n is not written).
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; `n` is NULL or points to a writable size_t.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_robot_dof(robot: *const c_char, n: *mut usize) -> c_int {
    status("arcgen_robot_dof", || {
        // SAFETY: the caller passes NULL or a NUL-terminated string.
        let robot = unsafe { boundary::robot(robot) }?;
        // SAFETY: the caller passes NULL or a writable size_t.
        unsafe { boundary::write_size(n, robot.dof, "n") }
    })
}

/// Writes the inertial parameters of the robot file `robot` was built from (its nominal model,
/// 10·n doubles, ARCGEN_PARAMS_PER_LINK order per link) to `a`: the estimates a new controller
/// starts from, and what arcgen_inverse_dynamics uses.
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL or ARCGEN_ERROR_UNKNOWN_ROBOT (then `a` is not written).
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; `a` is NULL or has room for 10·n doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_robot_params(robot: *const c_char, a: *mut f64) -> c_int {
    status("arcgen_robot_params", || {
        // SAFETY: the caller passes NULL or a NUL-terminated string.
        let robot = unsafe { boundary::robot(robot) }?;
        let out = Out::new(a, "a")?;
        // SAFETY: the caller guarantees room for 10·n doubles at `a`; no reference covers them.
        unsafe { out.write(&robot.model().params()) };
        Ok(())
    })
}

/// Rigid-body inverse dynamics of the built-in robot `robot` through its generated kernel:
/// tau = H(q) qdd + C(q, qd) qd + g(q) with the robot file's parameters, exactly (bit for bit)
/// what `arcgen dynamics --engine generated` prints.
///
/// q (rad; m for a prismatic joint), qd (rad/s), qdd (rad/s²): n doubles each, read only;
/// tau (N·m; N for a prismatic joint): n doubles, written on success only (it may be the same
/// array as an input). Allocates (a few small buffers); thread-safe.
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL, ARCGEN_ERROR_UNKNOWN_ROBOT, or
/// ARCGEN_ERROR_INVALID_INPUT for a NaN or infinite entry (the message names it, e.g.
/// "input `qdd[4]` is inf, not a finite number").
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; each of `q`, `qd`, `qdd` is NULL or points to n
/// readable doubles; `tau` is NULL or has room for n doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_inverse_dynamics(
    robot: *const c_char,
    q: *const f64,
    qd: *const f64,
    qdd: *const f64,
    tau: *mut f64,
) -> c_int {
    status("arcgen_inverse_dynamics", || {
        // SAFETY: the caller passes NULL or a NUL-terminated string.
        let robot = unsafe { boundary::robot(robot) }?;
        let n = robot.dof;
        let mut result = vec![0.0; n];
        {
            // SAFETY (all three): the caller passes NULL or n readable doubles, which this call
            // does not write while the slices live (tau is written after this block).
            let q = unsafe { doubles(q, n, "q") }?;
            let qd = unsafe { doubles(qd, n, "qd") }?;
            let qdd = unsafe { doubles(qdd, n, "qdd") }?;
            Out::new(tau, "tau")?;
            for (what, v) in [("q", q), ("qd", qd), ("qdd", qdd)] {
                finite(what, v)?;
            }
            robot.inverse_dynamics(q, qd, qdd, &mut result).map_err(Failure::invalid)?;
        }
        // SAFETY: the caller guarantees room for n doubles at `tau`; the input slices are dead.
        unsafe { Out::new(tau, "tau")?.write(&result) };
        Ok(())
    })
}

/// One evaluation of the raw generated Slotine–Li law of the built-in robot `robot`, on flat
/// arrays, with no copy and no allocation: the kernel a benchmark times (the controller calls
/// it once or twice per cycle). Bit for bit the Rust `BuiltRobot::step`.
///
/// input: 27·n doubles (ARCGEN_LAW_INPUT_PER_JOINT), read only, in this order: q, qd, q_d,
/// qd_d, qdd_d, lambda (1/s), kd (N·m·s/rad), n each; then P (adaptation gains) and â (the
/// parameter estimates), 10·n each, ARCGEN_PARAMS_PER_LINK order per link.
/// output: 11·n doubles (ARCGEN_LAW_OUTPUT_PER_JOINT), written: tau = Y â − K_d s (n), then
/// ȧ = −P Yᵀ s (10·n), with s = qd − qd_d + lambda (q − q_d).
///
/// This is the unchecked law: values are not validated (NaN in gives NaN out); the arrays are
/// checked for NULL, alignment and overlap. The robot is looked up by name on every call (a
/// few string comparisons). Thread-safe (no state).
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL, ARCGEN_ERROR_UNKNOWN_ROBOT, or
/// ARCGEN_ERROR_INVALID_INPUT when `input` and `output` overlap.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; `input` is NULL or points to 27·n readable
/// doubles; `output` is NULL or has room for 11·n doubles; neither changes during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_law(robot: *const c_char, input: *const f64, output: *mut f64) -> c_int {
    status("arcgen_law", || {
        // SAFETY: the caller's promises are `law_arrays`' (27·n and 11·n doubles).
        let (robot, input, output) = unsafe { law_arrays(robot, input, output, 1) }?;
        robot.step_flat(input, output).map_err(Failure::invalid)
    })
}

/// Four evaluations of the raw generated law at once, one per SIMD lane (the batched kernel,
/// for users who evaluate many states: sampling-based MPC, fleets, Monte Carlo). The arrays
/// are arcgen_law's with every entry replaced by four, one per state: entry i of state j is
/// input[4·i + j] (27·n·4 doubles), likewise output (11·n·4). Each state's output is
/// arcgen_law's for that state bit for bit (each lane runs the same operations, sines and
/// cosines included, as arcgen_law on the same CPU). About three times arcgen_law's throughput
/// on a CPU with AVX2 and FMA. The checks and return codes are arcgen_law's.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; `input` is NULL or points to 108·n readable
/// doubles; `output` is NULL or has room for 44·n doubles; neither changes during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_law4(robot: *const c_char, input: *const f64, output: *mut f64) -> c_int {
    status("arcgen_law4", || {
        // SAFETY: the caller's promises are `law_arrays`' (4·27·n and 4·11·n doubles).
        let (robot, input, output) = unsafe { law_arrays(robot, input, output, 4) }?;
        robot.step4(input.as_chunks().0, output.as_chunks_mut().0).map_err(Failure::invalid)
    })
}

/// The robot and the checked input and output slices of `states` laws side by side.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string; `input` is NULL or points to 27·n·`states`
/// readable doubles; `output` is NULL or has room for 11·n·`states` doubles; neither changes
/// while the slices live.
unsafe fn law_arrays<'a>(
    robot: *const c_char,
    input: *const f64,
    output: *mut f64,
    states: usize,
) -> Result<(&'static BuiltRobot, &'a [f64], &'a mut [f64]), Failure> {
    // SAFETY: the caller passes NULL or a NUL-terminated string.
    let robot = unsafe { boundary::robot(robot) }?;
    let layout = Layout { n: robot.dof };
    let (n_in, n_out) = (states * layout.input_len(), states * layout.output_len());
    // SAFETY: the caller passes NULL or `n_in` readable doubles; the output is checked not to
    // overlap them before it becomes a slice.
    let input_slice = unsafe { doubles(input, n_in, "input") }?;
    Out::new(output, "output")?;
    if overlap(input, n_in, output, n_out) {
        return Err(Failure::invalid("`input` and `output` overlap"));
    }
    // SAFETY: the caller passes room for `n_out` doubles, which overlap no other argument
    // (checked) and are used by this call alone.
    let output = unsafe { doubles_mut(output, n_out, "output") }?;
    Ok((robot, input_slice, output))
}

/// A new adaptive controller for the built-in robot `robot` at a 1 kHz control period: the
/// same as arcgen_controller_new_for_period(robot, 0.001).
///
/// Returns NULL on error (ARCGEN_ERROR_NULL or ARCGEN_ERROR_UNKNOWN_ROBOT in
/// arcgen_last_error's message). The caller owns the controller: free it with
/// arcgen_controller_free. Allocates; call it outside the real-time loop.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_new(robot: *const c_char) -> *mut ArcgenController {
    // SAFETY: forwarded; the caller passes NULL or a NUL-terminated string.
    unsafe { new_controller("arcgen_controller_new", robot, DEFAULT_PERIOD) }
}

/// A new adaptive controller for the built-in robot `robot`, with the defaults of
/// `arcgen simulate` for control period `period_s` (seconds, > 0): Λ, K_d and P derived from the
/// nominal model (K_d is limited by what the sampled loop at this period can carry, so the
/// defaults depend on the period), the estimates starting at the robot file's parameters
/// (arcgen_robot_params), and projection of the estimates onto a box around them. Read the
/// gains with arcgen_controller_gains, change them with arcgen_controller_set_gains.
///
/// Returns NULL on error: ARCGEN_ERROR_NULL, ARCGEN_ERROR_UNKNOWN_ROBOT, or
/// ARCGEN_ERROR_INVALID_INPUT for a period that is not positive and finite (see
/// arcgen_last_error). The caller owns the controller: free it with arcgen_controller_free.
/// Allocates and takes a while (the gains sample the model along a trajectory; about a
/// millisecond): call it outside the real-time loop.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_new_for_period(
    robot: *const c_char,
    period_s: f64,
) -> *mut ArcgenController {
    // SAFETY: forwarded; the caller passes NULL or a NUL-terminated string.
    unsafe { new_controller("arcgen_controller_new_for_period", robot, period_s) }
}

/// The body of both constructors.
///
/// # Safety
/// `robot` is NULL or a NUL-terminated string.
unsafe fn new_controller(func: &str, robot: *const c_char, period: f64) -> *mut ArcgenController {
    run(func, || {
        // SAFETY: the caller passes NULL or a NUL-terminated string.
        let robot = unsafe { boundary::robot(robot) }?;
        let law = AdaptiveController::with_defaults(GeneratedKernel(robot), robot.model(), period)
            .map_err(Failure::invalid)?;
        Ok(Box::into_raw(Box::new(ArcgenController { robot, law, desired: Desired::zeros(robot.dof) })))
    })
    .unwrap_or(ptr::null_mut())
}

/// Frees a controller made by arcgen_controller_new or arcgen_controller_new_for_period.
/// NULL is allowed (nothing happens). Leaves arcgen_last_error's message as it is.
///
/// # Safety
/// `c` is NULL or a controller from this library that has not been freed; it must not be used
/// afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_free(c: *mut ArcgenController) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` came from `Box::into_raw` in `new_controller` and is freed once (the caller's
    // promise). Dropping a controller frees vectors only; a panic there would be a bug, and is
    // still kept from unwinding into C.
    let _ = std::panic::catch_unwind(|| drop(unsafe { Box::from_raw(c) }));
}

/// Writes the controller's joint count to *n.
///
/// Returns ARCGEN_OK or ARCGEN_ERROR_NULL.
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; `n` is NULL or
/// points to a writable size_t.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_dof(c: *const ArcgenController, n: *mut usize) -> c_int {
    status("arcgen_controller_dof", || {
        // SAFETY: the caller passes NULL or a live controller.
        let c = unsafe { handle(c, "c") }?;
        // SAFETY: the caller passes NULL or a writable size_t.
        unsafe { boundary::write_size(n, c.law.dof(), "n") }
    })
}

/// The name of the controller's robot (a static string, as arcgen_robot_name gives); NULL if
/// `c` is NULL.
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_robot(c: *const ArcgenController) -> *const c_char {
    run("arcgen_controller_robot", || {
        // SAFETY: the caller passes NULL or a live controller.
        let c = unsafe { handle(c, "c") }?;
        let index = BUILT.iter().position(|b| ptr::eq(b, c.robot)).expect("a controller's robot is in BUILT");
        Ok(robot_names()[index].as_ptr())
    })
    .unwrap_or(ptr::null())
}

/// Writes the controller's gains: lambda = diag Λ (n doubles, 1/s), kd = diag K_d (n doubles,
/// N·m·s/rad), p = the adaptation gains P (10·n doubles, one per parameter). All three must be
/// non-NULL; nothing is written on error.
///
/// Returns ARCGEN_OK or ARCGEN_ERROR_NULL.
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; `lambda`, `kd`
/// are NULL or have room for n doubles, `p` NULL or room for 10·n.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_gains(
    c: *const ArcgenController,
    lambda: *mut f64,
    kd: *mut f64,
    p: *mut f64,
) -> c_int {
    status("arcgen_controller_gains", || {
        // SAFETY: the caller passes NULL or a live controller.
        let c = unsafe { handle(c, "c") }?;
        // All three are checked before any is written.
        let outs = [
            (Out::new(lambda, "lambda")?, InputBlock::Lambda),
            (Out::new(kd, "kd")?, InputBlock::Kd),
            (Out::new(p, "p")?, InputBlock::P),
        ];
        for (out, block) in &outs {
            // SAFETY: the caller guarantees room for the block's length at each pointer.
            unsafe { out.write(c.law.input().get(*block)) };
        }
        Ok(())
    })
}

/// Replaces the gains: lambda = diag Λ (n doubles, 1/s), kd = diag K_d (n doubles,
/// N·m·s/rad), p = the adaptation gains P (10·n doubles, ≥ 0; P = 0 freezes the estimates and
/// makes the controller computed torque with the current model). The arrays are copied; the
/// estimates are kept. Takes effect at the next cycle. On error nothing changes.
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL, or ARCGEN_ERROR_INVALID_INPUT for a NaN or infinite
/// entry or a negative P (the message names it, e.g. "`p[7]` is -0.1; gains must not be
/// negative"). Does not allocate on success.
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; `lambda`, `kd`
/// are NULL or point to n readable doubles, `p` NULL or 10·n.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_set_gains(
    c: *mut ArcgenController,
    lambda: *const f64,
    kd: *const f64,
    p: *const f64,
) -> c_int {
    status("arcgen_controller_set_gains", || {
        // SAFETY: the caller passes NULL or a live controller used by this call alone.
        let c = unsafe { handle_mut(c, "c") }?;
        let n = c.law.dof();
        // SAFETY (all three): the caller passes NULL or readable arrays of these lengths; they
        // are the caller's, not the controller's, so the controller can be written meanwhile.
        let lambda = unsafe { doubles(lambda, n, "lambda") }?;
        let kd = unsafe { doubles(kd, n, "kd") }?;
        let p = unsafe { doubles(p, 10 * n, "p") }?;
        c.law.set_gains(lambda, kd, p).map_err(Failure::invalid)
    })
}

/// One control cycle: from the measured state (q in rad or m, qd in rad/s or m/s) and the
/// desired motion (q_d, qd_d, qdd_d), all n doubles, and dt, the time since the previous cycle
/// (s, > 0; normally the control period), writes the joint torque to apply until the next cycle
/// to tau (n doubles, N·m or N) and integrates the estimates (trapezoidal rule over dt, then
/// projection). The input arrays are only read (tau may be one of them).
///
/// On error the cycle is rejected: tau (if not NULL) is still written, with the safe torque:
/// gravity hold, the torque that holds the arm at the last accepted q with the current
/// estimates (zero torque if no cycle has been accepted yet); the estimates stay bit-identical,
/// and the integration restarts at the next accepted cycle. Apply that torque (or brake).
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL (any pointer; the message names it), or
/// ARCGEN_ERROR_INVALID_INPUT for a NaN or infinite entry (the message names the input and the
/// joint, e.g. "input `q_d[2]` is NaN, not a finite number") or a dt that is not positive and
/// finite.
///
/// Real-time: an accepted cycle does not allocate, lock or make a system call (a rejected one
/// formats its message, which allocates). A controller is not thread-safe: call it from one
/// thread at a time (distinct controllers may run on distinct threads concurrently).
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; each of `q`,
/// `qd`, `q_d`, `qd_d`, `qdd_d` is NULL or points to n readable doubles; `tau` is NULL or has
/// room for n doubles.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn arcgen_controller_step(
    c: *mut ArcgenController,
    q: *const f64,
    qd: *const f64,
    q_d: *const f64,
    qd_d: *const f64,
    qdd_d: *const f64,
    dt: f64,
    tau: *mut f64,
) -> c_int {
    status("arcgen_controller_step", || {
        // SAFETY: the caller passes NULL or a live controller used by this call alone.
        let c = unsafe { handle_mut(c, "c") }?;
        let n = c.law.dof();
        let mut refused: Option<Failure> = None;
        let mut arrays: [&[f64]; 5] = [&[]; 5];
        for (slot, (p, what)) in
            arrays.iter_mut().zip([(q, "q"), (qd, "qd"), (q_d, "q_d"), (qd_d, "qd_d"), (qdd_d, "qdd_d")])
        {
            // SAFETY: the caller passes NULL or n readable doubles; the controller copies them
            // in before tau is written.
            match unsafe { doubles(p, n, what) } {
                Ok(v) => *slot = v,
                Err(f) => {
                    refused.get_or_insert(f);
                }
            }
        }
        let out = match Out::new(tau, "tau") {
            Ok(out) => Some(out),
            Err(f) => {
                refused.get_or_insert(f);
                None
            }
        };
        let [q, qd, q_d, qd_d, qdd_d] = arrays;
        // A bad pointer rejects the cycle like a bad value: an empty `q` makes the controller
        // refuse the input, command its safe torque and keep its estimates.
        let q = if refused.is_some() { &[][..] } else { q };
        c.desired.set(q_d, qd_d, qdd_d);
        let stepped = c.law.step(q, qd, &c.desired, dt).map(|_| ()).map_err(Failure::invalid);
        if let Some(out) = out {
            // SAFETY: the caller guarantees room for n doubles at `tau`; the input slices are no
            // longer used, so `tau` may be one of them.
            unsafe { out.write(c.law.tau()) };
        }
        match refused {
            Some(f) => Err(f),
            None => stepped,
        }
    })
}

/// Writes the current parameter estimates â (10·n doubles, ARCGEN_PARAMS_PER_LINK order per
/// link) to `a`: those the last cycle's torque used. Save them to start the next run where this
/// one ended (arcgen_controller_set_estimates).
///
/// Returns ARCGEN_OK or ARCGEN_ERROR_NULL (then `a` is not written).
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; `a` is NULL or
/// has room for 10·n doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_estimates(c: *const ArcgenController, a: *mut f64) -> c_int {
    status("arcgen_controller_estimates", || {
        // SAFETY: the caller passes NULL or a live controller.
        let c = unsafe { handle(c, "c") }?;
        let out = Out::new(a, "a")?;
        // SAFETY: the caller guarantees room for 10·n doubles at `a`.
        unsafe { out.write(c.law.estimates()) };
        Ok(())
    })
}

/// Replaces the parameter estimates â (10·n doubles, ARCGEN_PARAMS_PER_LINK order per link,
/// copied); the integration restarts at the next cycle. The projection box stays where the
/// controller was made (around the robot file's parameters). On error nothing changes.
///
/// Returns ARCGEN_OK, ARCGEN_ERROR_NULL, or ARCGEN_ERROR_INVALID_INPUT for a NaN or infinite
/// entry (the message names its index). Does not allocate on success.
///
/// # Safety
/// `c` is NULL or a live controller not used by another thread during the call; `a` is NULL or
/// points to 10·n readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn arcgen_controller_set_estimates(c: *mut ArcgenController, a: *const f64) -> c_int {
    status("arcgen_controller_set_estimates", || {
        // SAFETY: the caller passes NULL or a live controller used by this call alone.
        let c = unsafe { handle_mut(c, "c") }?;
        let n = c.law.dof();
        // SAFETY: the caller passes NULL or 10·n readable doubles (the caller's, not the
        // controller's).
        let a = unsafe { doubles(a, 10 * n, "a") }?;
        c.law.set_estimates(a).map_err(Failure::invalid)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_version_is_the_package_version() {
        let v = format!("{ARCGEN_VERSION_MAJOR}.{ARCGEN_VERSION_MINOR}.{ARCGEN_VERSION_PATCH}");
        assert_eq!(v, env!("CARGO_PKG_VERSION"));
        // SAFETY: a static NUL-terminated string.
        assert_eq!(unsafe { CStr::from_ptr(arcgen_version()) }.to_str().unwrap(), v);
    }

    #[test]
    fn the_law_layout_constants_are_the_layout() {
        let layout = Layout { n: 1 };
        assert_eq!(layout.input_len(), ARCGEN_LAW_INPUT_PER_JOINT);
        assert_eq!(layout.output_len(), ARCGEN_LAW_OUTPUT_PER_JOINT);
        assert_eq!(ARCGEN_PARAMS_PER_LINK, arcgen_controller::inertia::PARAMS_PER_LINK);
    }
}
