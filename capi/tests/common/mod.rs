//! Helpers shared by the C API tests: robot names as C strings, the status codes, messages.

#![allow(dead_code)]

use std::ffi::{CStr, CString, c_char, c_int};

use arcgen::robots::BuiltRobot;
use arcgen_c::ArcgenStatus;

pub const OK: c_int = ArcgenStatus::ARCGEN_OK.code();
pub const NULL: c_int = ArcgenStatus::ARCGEN_ERROR_NULL.code();
pub const UNKNOWN: c_int = ArcgenStatus::ARCGEN_ERROR_UNKNOWN_ROBOT.code();
pub const INVALID: c_int = ArcgenStatus::ARCGEN_ERROR_INVALID_INPUT.code();

/// The robot's name as a C string.
pub fn cname(robot: &BuiltRobot) -> CString {
    CString::new(robot.name).unwrap()
}

/// A C string from the library (non-NULL).
pub fn text(p: *const c_char) -> String {
    assert!(!p.is_null());
    // SAFETY: the library returns NUL-terminated strings, valid until its next call.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_string()
}

/// This thread's last error message.
pub fn last() -> String {
    text(arcgen_c::arcgen_last_error())
}

/// The bit patterns of a vector, for exact comparisons.
pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Asserts a status and that the message contains every piece.
#[track_caller]
pub fn expect(code: c_int, expected: c_int, pieces: &[&str]) {
    let message = last();
    assert_eq!(code, expected, "status (message: {message})");
    for piece in pieces {
        assert!(message.contains(piece), "message {message:?} lacks {piece:?}");
    }
}

/// A C API controller, freed on drop; its methods call the exported functions.
pub struct Handle {
    pub ptr: *mut arcgen_c::ArcgenController,
    pub n: usize,
}

impl Handle {
    /// `arcgen_controller_new_for_period` for a built-in robot.
    pub fn new(robot: &BuiltRobot, period: f64) -> Handle {
        let name = cname(robot);
        // SAFETY: a NUL-terminated name.
        let ptr = unsafe { arcgen_c::arcgen_controller_new_for_period(name.as_ptr(), period) };
        assert!(!ptr.is_null(), "{}", last());
        Handle { ptr, n: robot.dof }
    }

    /// One cycle; the status and the torque written.
    pub fn step(
        &mut self,
        q: &[f64],
        qd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        dt: f64,
    ) -> (c_int, Vec<f64>) {
        let mut tau = vec![f64::NAN; self.n];
        for v in [q, qd, q_d, qd_d, qdd_d] {
            assert_eq!(v.len(), self.n, "the test passes n entries");
        }
        // SAFETY: a live controller and arrays of n doubles.
        let code = unsafe {
            arcgen_c::arcgen_controller_step(
                self.ptr,
                q.as_ptr(),
                qd.as_ptr(),
                q_d.as_ptr(),
                qd_d.as_ptr(),
                qdd_d.as_ptr(),
                dt,
                tau.as_mut_ptr(),
            )
        };
        (code, tau)
    }

    /// The estimates.
    pub fn estimates(&self) -> Vec<f64> {
        let mut a = vec![f64::NAN; 10 * self.n];
        // SAFETY: a live controller and room for 10·n doubles.
        assert_eq!(unsafe { arcgen_c::arcgen_controller_estimates(self.ptr, a.as_mut_ptr()) }, OK);
        a
    }

    /// Λ, K_d and P.
    pub fn gains(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut l, mut k, mut p) = (vec![f64::NAN; self.n], vec![f64::NAN; self.n], vec![f64::NAN; 10 * self.n]);
        // SAFETY: a live controller and arrays of the right lengths.
        let code =
            unsafe { arcgen_c::arcgen_controller_gains(self.ptr, l.as_mut_ptr(), k.as_mut_ptr(), p.as_mut_ptr()) };
        assert_eq!(code, OK);
        (l, k, p)
    }

    /// Replaces the gains; the status.
    pub fn set_gains(&mut self, lambda: &[f64], kd: &[f64], p: &[f64]) -> c_int {
        assert_eq!((lambda.len(), kd.len(), p.len()), (self.n, self.n, 10 * self.n));
        // SAFETY: a live controller and arrays of the right lengths.
        unsafe { arcgen_c::arcgen_controller_set_gains(self.ptr, lambda.as_ptr(), kd.as_ptr(), p.as_ptr()) }
    }

    /// Replaces the estimates; the status.
    pub fn set_estimates(&mut self, a: &[f64]) -> c_int {
        assert_eq!(a.len(), 10 * self.n);
        // SAFETY: a live controller and 10·n doubles.
        unsafe { arcgen_c::arcgen_controller_set_estimates(self.ptr, a.as_ptr()) }
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { arcgen_c::arcgen_controller_free(self.ptr) }
    }
}
