//! What every exported function shares: the thread-local error message, the panic guard, and
//! the checked conversions of C arguments (robot names, arrays, controller handles).
//!
//! All unsafe code of the crate that dereferences a caller's pointer is in this module; each
//! `unsafe fn` states what its caller must guarantee, and each `unsafe` block why it holds.

use std::cell::RefCell;
use std::ffi::{CStr, c_char, c_int};
use std::fmt::Display;
use std::panic::{AssertUnwindSafe, catch_unwind};

use arcgen::robots::{self, BuiltRobot};

use crate::ArcgenStatus::{
    ARCGEN_ERROR_INVALID_INPUT, ARCGEN_ERROR_NULL, ARCGEN_ERROR_PANIC, ARCGEN_ERROR_UNKNOWN_ROBOT, ARCGEN_OK,
};

/// Why a call failed: its error code and message (without the function's name).
#[derive(Debug)]
pub(crate) struct Failure {
    pub(crate) code: c_int,
    pub(crate) message: String,
}

impl Failure {
    /// A required pointer argument is NULL.
    pub(crate) fn null(what: &str) -> Failure {
        Failure { code: ARCGEN_ERROR_NULL.code(), message: format!("`{what}` is NULL") }
    }

    /// An argument's value is refused.
    pub(crate) fn invalid(message: impl Display) -> Failure {
        Failure { code: ARCGEN_ERROR_INVALID_INPUT.code(), message: message.to_string() }
    }

    /// A robot name that names no built-in robot.
    fn unknown_robot(message: String) -> Failure {
        Failure { code: ARCGEN_ERROR_UNKNOWN_ROBOT.code(), message }
    }
}

thread_local! {
    /// The message of the last failed call on this thread, NUL-terminated; empty (no bytes at
    /// all) after a successful call. Clearing keeps the capacity, so a successful call never
    /// allocates.
    static LAST_ERROR: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

/// The calling thread's last error message (`""` when the last call succeeded). The pointer
/// stays valid until the next call of this library on the same thread.
pub(crate) fn last_error() -> *const c_char {
    LAST_ERROR
        .try_with(|e| {
            let e = e.borrow();
            if e.is_empty() { c"".as_ptr() } else { e.as_ptr().cast() }
        })
        .unwrap_or(c"".as_ptr())
}

/// Records `func: message` as this thread's last error (interior NULs dropped).
fn set_error(func: &str, message: &str) {
    let _ = LAST_ERROR.try_with(|e| {
        let mut e = e.borrow_mut();
        e.clear();
        e.extend(func.bytes().chain(*b": ").chain(message.bytes()).filter(|&b| b != 0));
        e.push(0);
    });
}

/// Clears this thread's last error (no allocation).
fn clear_error() {
    let _ = LAST_ERROR.try_with(|e| e.borrow_mut().clear());
}

/// The text of a panic's payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s
    } else {
        "no message"
    }
}

/// Runs the body of the exported function `func`: no panic gets out (it becomes
/// `ARCGEN_ERROR_PANIC` with a message), a failure sets the thread's message and gives its code,
/// a success clears the message.
pub(crate) fn run<T>(func: &str, body: impl FnOnce() -> Result<T, Failure>) -> Result<T, c_int> {
    // AssertUnwindSafe: after a panic the caller is told that the state this call touched (a
    // controller) may be inconsistent and must be freed; nothing else is shared.
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(value)) => {
            clear_error();
            Ok(value)
        }
        Ok(Err(failure)) => {
            set_error(func, &failure.message);
            Err(failure.code)
        }
        Err(payload) => {
            let message = format!(
                "internal error (Rust panic: {}); please report it. A controller passed to this call may be inconsistent: free it",
                panic_text(&*payload)
            );
            // A payload whose destructor panics must not unwind out of here either.
            if let Err(again) = catch_unwind(AssertUnwindSafe(move || drop(payload))) {
                std::mem::forget(again);
            }
            set_error(func, &message);
            Err(ARCGEN_ERROR_PANIC.code())
        }
    }
}

/// [`run`] for a function that returns a status code.
pub(crate) fn status(func: &str, body: impl FnOnce() -> Result<(), Failure>) -> c_int {
    match run(func, body) {
        Ok(()) => ARCGEN_OK.code(),
        Err(code) => code,
    }
}

/// A pointer argument that must be non-NULL and aligned.
fn check<T>(p: *const T, what: &str) -> Result<(), Failure> {
    if p.is_null() {
        Err(Failure::null(what))
    } else if !p.is_aligned() {
        Err(Failure::invalid(format_args!("`{what}` ({p:p}) is not aligned for its type")))
    } else {
        Ok(())
    }
}

/// The `n` doubles at `p`, checked for NULL and alignment.
///
/// # Safety
/// `p` is NULL or points to `n` initialised doubles that nothing writes while the slice lives.
pub(crate) unsafe fn doubles<'a>(p: *const f64, n: usize, what: &str) -> Result<&'a [f64], Failure> {
    check(p, what)?;
    // SAFETY: `p` is non-NULL and aligned (checked); the caller guarantees `n` readable,
    // initialised doubles that are not written while the slice lives.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The `n` doubles at `p`, writable, checked for NULL and alignment.
///
/// # Safety
/// `p` is NULL or points to `n` writable doubles that nothing else reads or writes while the
/// slice lives.
pub(crate) unsafe fn doubles_mut<'a>(p: *mut f64, n: usize, what: &str) -> Result<&'a mut [f64], Failure> {
    check(p, what)?;
    // SAFETY: `p` is non-NULL and aligned (checked); the caller guarantees `n` writable doubles
    // not otherwise accessed while the slice lives.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A checked output array: written only by [`Out::write`], after every argument is checked.
pub(crate) struct Out {
    p: *mut f64,
}

impl Out {
    /// Checks `p` (non-NULL, aligned) without touching what it points to.
    pub(crate) fn new(p: *mut f64, what: &str) -> Result<Out, Failure> {
        check(p, what)?;
        Ok(Out { p })
    }

    /// Copies `src` to the array. Through the raw pointer, so an output that overlaps an
    /// input the call has already read (the caller's `tau` and `q` the same array, say) is fine.
    ///
    /// # Safety
    /// The array has room for `src.len()` doubles, and no live reference covers it.
    pub(crate) unsafe fn write(&self, src: &[f64]) {
        // SAFETY: `p` is non-NULL and aligned (checked in `new`), the caller guarantees room for
        // `src.len()` doubles and no live reference to them; `src` is this library's memory
        // (a controller's or a local buffer), which the caller's array cannot overlap.
        unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), self.p, src.len()) }
    }
}

/// Writes `value` to the `size_t` at `p`, checked for NULL and alignment.
///
/// # Safety
/// `p` is NULL or points to a writable `size_t`.
pub(crate) unsafe fn write_size(p: *mut usize, value: usize, what: &str) -> Result<(), Failure> {
    check(p, what)?;
    // SAFETY: non-NULL and aligned (checked); the caller guarantees it is writable.
    unsafe { p.write(value) };
    Ok(())
}

/// The names of the built-in robots, for messages.
fn robot_names() -> String {
    robots::names().join(", ")
}

/// The built-in robot named by the C string `name`.
///
/// # Safety
/// `name` is NULL or points to a NUL-terminated string.
pub(crate) unsafe fn robot(name: *const c_char) -> Result<&'static BuiltRobot, Failure> {
    if name.is_null() {
        return Err(Failure::null("robot"));
    }
    // SAFETY: non-NULL, and the caller guarantees a NUL-terminated string.
    let name = unsafe { CStr::from_ptr(name) };
    // The names are ASCII: their bytes are compared as they are, and UTF-8 is checked only to
    // word the error (this lookup runs on every `arcgen_law` call).
    if let Some(robot) = robots::BUILT.iter().find(|r| r.name.as_bytes() == name.to_bytes()) {
        return Ok(robot);
    }
    let Ok(text) = name.to_str() else {
        return Err(Failure::unknown_robot(format!(
            "robot name {name:?} is not valid UTF-8 (built-in robots: {})",
            robot_names()
        )));
    };
    Err(Failure::unknown_robot(format!("no built-in robot `{text}` (built-in: {})", robot_names())))
}

/// A shared reference to the object behind a handle.
///
/// # Safety
/// `p` is NULL or a live handle from this library that no other thread uses meanwhile.
pub(crate) unsafe fn handle<'a, T>(p: *const T, what: &str) -> Result<&'a T, Failure> {
    check(p, what)?;
    // SAFETY: non-NULL and aligned (checked); the caller guarantees a live handle (a `Box` this
    // library made and has not freed) that is not mutated meanwhile.
    Ok(unsafe { &*p })
}

/// An exclusive reference to the object behind a handle.
///
/// # Safety
/// `p` is NULL or a live handle from this library that nothing else uses meanwhile.
pub(crate) unsafe fn handle_mut<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    check(p, what)?;
    // SAFETY: non-NULL and aligned (checked); the caller guarantees a live handle (a `Box` this
    // library made and has not freed) used by this call alone.
    Ok(unsafe { &mut *p })
}

/// Refuses `what` unless every entry is finite, naming the first bad entry.
pub(crate) fn finite(what: &str, v: &[f64]) -> Result<(), Failure> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(j) => Err(Failure::invalid(format_args!("input `{what}[{j}]` is {}, not a finite number", v[j]))),
        None => Ok(()),
    }
}

/// Whether `a` and `b` (lengths in doubles) share memory.
pub(crate) fn overlap(a: *const f64, a_len: usize, b: *const f64, b_len: usize) -> bool {
    let (a0, b0) = (a as usize, b as usize);
    let (a1, b1) = (a0 + a_len * size_of::<f64>(), b0 + b_len * size_of::<f64>());
    a0 < b1 && b0 < a1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message() -> String {
        // SAFETY: `last_error` returns a NUL-terminated string valid until the next call.
        unsafe { CStr::from_ptr(last_error()) }.to_str().unwrap().to_string()
    }

    #[test]
    fn a_panic_becomes_an_error_code_and_a_message() {
        let code = status("arcgen_test", || panic!("boom {}", 42));
        assert_eq!(code, ARCGEN_ERROR_PANIC.code());
        let m = message();
        assert!(m.starts_with("arcgen_test: internal error (Rust panic: boom 42)"), "{m}");
        assert_eq!(status("arcgen_test", || std::panic::panic_any(7_u8)), ARCGEN_ERROR_PANIC.code());
        assert!(message().contains("no message"));
        assert_eq!(status("arcgen_test", || Ok(())), ARCGEN_OK.code());
        assert_eq!(message(), "", "success clears the message");
    }

    #[test]
    fn a_panicking_payload_destructor_does_not_escape() {
        struct Bomb;
        impl Drop for Bomb {
            fn drop(&mut self) {
                panic!("destructor");
            }
        }
        assert_eq!(status("arcgen_test", || std::panic::panic_any(Bomb)), ARCGEN_ERROR_PANIC.code());
    }

    #[test]
    fn messages_are_per_thread_and_interior_nuls_are_dropped() {
        let _ = status("arcgen_test", || Err(Failure::invalid("a\0b")));
        assert_eq!(message(), "arcgen_test: ab");
        std::thread::spawn(|| assert_eq!(message(), "")).join().unwrap();
        assert_eq!(message(), "arcgen_test: ab");
    }

    #[test]
    fn overlap_is_exact_at_the_edges() {
        let v = [0.0_f64; 8];
        let p = v.as_ptr();
        assert!(overlap(p, 4, p.wrapping_add(3), 4));
        assert!(!overlap(p, 4, p.wrapping_add(4), 4));
        assert!(!overlap(p.wrapping_add(4), 4, p, 4));
        assert!(overlap(p.wrapping_add(2), 1, p, 8));
    }
}
