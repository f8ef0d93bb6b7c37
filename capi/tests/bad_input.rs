//! Every bad input at the boundary is an error code with a message, never a crash: NULL for each
//! pointer, unknown and non-UTF-8 robot names, NaN and ±inf in each input, bad time steps and
//! periods, negative adaptation gains, overlapping and misaligned arrays. A rejected control
//! cycle writes the safe torque and leaves the estimates bit-identical.

use std::ffi::{CStr, c_char};
use std::ptr::{null, null_mut};

use arcgen::robots::{BUILT, BuiltRobot, GeneratedKernel, by_name};
use arcgen_c::*;
use arcgen_controller::control::{AdaptiveController, Controller, Desired};
use arcgen_controller::sample::{self, Rng};

mod common;
use common::*;

const PUMA: &CStr = c"puma560";
const N: usize = 6;

fn puma() -> &'static BuiltRobot {
    by_name("puma560").unwrap()
}

/// A C controller and the Rust `with_defaults` controller it must match, driven together.
struct Pair {
    c: Handle,
    rust: AdaptiveController<GeneratedKernel>,
    rng: Rng,
    desired: Desired,
}

impl Pair {
    fn new(seed: u64) -> Pair {
        let robot = puma();
        Pair {
            c: Handle::new(robot, 1e-3),
            rust: AdaptiveController::with_defaults(GeneratedKernel(robot), robot.model(), 1e-3).unwrap(),
            rng: sample::rng(seed),
            desired: Desired::zeros(N),
        }
    }

    /// Five random input vectors: q, qd, q_d, qd_d, qdd_d.
    fn inputs(&mut self) -> [Vec<f64>; 5] {
        [3.0, 2.0, 3.0, 2.0, 4.0].map(|scale| sample::uniform(&mut self.rng, N, scale))
    }

    /// An accepted cycle on both; the torques agree.
    fn accept(&mut self) {
        let [q, qd, q_d, qd_d, qdd_d] = self.inputs();
        let (code, tau) = self.c.step(&q, &qd, &q_d, &qd_d, &qdd_d, 1e-3);
        assert_eq!(code, OK, "{}", last());
        self.desired.set(&q_d, &qd_d, &qdd_d);
        let expected = self.rust.step(&q, &qd, &self.desired, 1e-3).unwrap();
        assert_eq!(bits(&tau), bits(expected));
    }

    /// The Rust controller's safe torque after a rejected cycle (which it now has had too).
    fn rust_rejects(&mut self) -> Vec<f64> {
        assert!(self.rust.step(&[], &[], &self.desired, 1e-3).is_err());
        self.rust.tau().to_vec()
    }
}

/// `f(robot)` fails for NULL, unknown and non-UTF-8 robot names with the right code (`f` gives
/// it, or `None` for a constructor, which gives NULL) and a message naming the problem.
fn for_bad_names(func: &str, mut f: impl FnMut(*const c_char) -> Option<i32>) {
    let cases: [(*const c_char, i32, &[&str]); 4] = [
        (null(), NULL, &["`robot` is NULL"]),
        (c"nope".as_ptr(), UNKNOWN, &["no built-in robot `nope`", "puma560", "stanford"]),
        (c"PUMA560".as_ptr(), UNKNOWN, &["no built-in robot `PUMA560`"]),
        (c"pu\xffma".as_ptr(), UNKNOWN, &["is not valid UTF-8", "puma560"]),
    ];
    for (name, code, pieces) in cases {
        if let Some(got) = f(name) {
            assert_eq!(got, code, "{func}: {}", last());
        }
        let message = last();
        assert!(message.starts_with(&format!("{func}: ")), "{message}");
        for piece in pieces {
            assert!(message.contains(piece), "{func}: {message:?} lacks {piece:?}");
        }
    }
}

#[test]
fn bad_robot_names_are_errors_in_every_function_that_takes_one() {
    let (q, mut tau, mut a) = ([0.0; N], [7.0; 12], [7.0; 120]);
    let input = [0.0; 27 * 12];
    let mut output = [7.0; 11 * 12];
    let input4 = [0.0; 4 * 27 * 12];
    let mut output4 = [7.0; 4 * 11 * 12];
    let mut n = 99;
    let constructed = |c: *mut ArcgenController| {
        assert!(c.is_null(), "a controller for a bad name");
        None
    };
    // SAFETY (every call below): the arrays are longer than any built-in robot needs.
    for_bad_names("arcgen_robot_dof", |r| Some(unsafe { arcgen_robot_dof(r, &mut n) }));
    for_bad_names("arcgen_robot_params", |r| Some(unsafe { arcgen_robot_params(r, a.as_mut_ptr()) }));
    for_bad_names("arcgen_inverse_dynamics", |r| {
        Some(unsafe { arcgen_inverse_dynamics(r, q.as_ptr(), q.as_ptr(), q.as_ptr(), tau.as_mut_ptr()) })
    });
    for_bad_names("arcgen_law", |r| Some(unsafe { arcgen_law(r, input.as_ptr(), output.as_mut_ptr()) }));
    for_bad_names("arcgen_law4", |r| Some(unsafe { arcgen_law4(r, input4.as_ptr(), output4.as_mut_ptr()) }));
    for_bad_names("arcgen_controller_new", |r| constructed(unsafe { arcgen_controller_new(r) }));
    for_bad_names("arcgen_controller_new_for_period", |r| {
        constructed(unsafe { arcgen_controller_new_for_period(r, 1e-3) })
    });
    assert_eq!(n, 99, "nothing written");
    assert!(tau.iter().chain(&a).chain(&output).chain(&output4).all(|&x| x == 7.0), "nothing written");
}

#[test]
fn null_arrays_are_errors_and_nothing_is_written() {
    let q = [0.1; N];
    let mut tau = [7.0; N];
    // SAFETY (every call): non-NULL arrays have the lengths the puma560 needs.
    unsafe {
        expect(arcgen_robot_dof(PUMA.as_ptr(), null_mut()), NULL, &["arcgen_robot_dof: `n` is NULL"]);
        expect(arcgen_robot_params(PUMA.as_ptr(), null_mut()), NULL, &["`a` is NULL"]);
        let p = q.as_ptr();
        for (args, what) in
            [([null(), p, p], "`q` is NULL"), ([p, null(), p], "`qd` is NULL"), ([p, p, null()], "`qdd` is NULL")]
        {
            let code = arcgen_inverse_dynamics(PUMA.as_ptr(), args[0], args[1], args[2], tau.as_mut_ptr());
            expect(code, NULL, &["arcgen_inverse_dynamics: ", what]);
        }
        expect(arcgen_inverse_dynamics(PUMA.as_ptr(), p, p, p, null_mut()), NULL, &["`tau` is NULL"]);
        assert_eq!(tau, [7.0; N]);
        let input = [0.0; 27 * N];
        let mut output = [7.0; 11 * N];
        expect(arcgen_law(PUMA.as_ptr(), null(), output.as_mut_ptr()), NULL, &["arcgen_law: `input` is NULL"]);
        expect(arcgen_law(PUMA.as_ptr(), input.as_ptr(), null_mut()), NULL, &["`output` is NULL"]);
        assert_eq!(output, [7.0; 11 * N]);
        let input = [0.0; 4 * 27 * N];
        let mut output = [7.0; 4 * 11 * N];
        expect(arcgen_law4(PUMA.as_ptr(), null(), output.as_mut_ptr()), NULL, &["arcgen_law4: `input` is NULL"]);
        expect(arcgen_law4(PUMA.as_ptr(), input.as_ptr(), null_mut()), NULL, &["`output` is NULL"]);
        assert_eq!(output, [7.0; 4 * 11 * N]);
    }
}

#[test]
fn a_null_controller_is_an_error_in_every_function_that_takes_one() {
    let (v, mut w, mut a) = ([0.0; N], [7.0; N], [7.0; 10 * N]);
    let p = v.as_ptr();
    let mut n = 99;
    // SAFETY (every call): non-NULL arrays have the lengths the puma560 needs.
    unsafe {
        expect(arcgen_controller_dof(null(), &mut n), NULL, &["arcgen_controller_dof: `c` is NULL"]);
        assert!(arcgen_controller_robot(null()).is_null());
        assert_eq!(last(), "arcgen_controller_robot: `c` is NULL");
        let code = arcgen_controller_gains(null(), w.as_mut_ptr(), w.as_mut_ptr(), a.as_mut_ptr());
        expect(code, NULL, &["arcgen_controller_gains: `c` is NULL"]);
        let code = arcgen_controller_set_gains(null_mut(), p, p, a.as_ptr());
        expect(code, NULL, &["arcgen_controller_set_gains: `c` is NULL"]);
        let code = arcgen_controller_step(null_mut(), p, p, p, p, p, 1e-3, w.as_mut_ptr());
        expect(code, NULL, &["arcgen_controller_step: `c` is NULL"]);
        expect(arcgen_controller_estimates(null(), a.as_mut_ptr()), NULL, &["arcgen_controller_estimates: `c`"]);
        expect(
            arcgen_controller_set_estimates(null_mut(), a.as_ptr()),
            NULL,
            &["arcgen_controller_set_estimates: `c`"],
        );
    }
    assert_eq!(n, 99);
    assert_eq!(w, [7.0; N]);
    assert_eq!(a, [7.0; 10 * N]);
}

#[test]
fn null_gain_and_estimate_arrays_are_errors_and_change_nothing() {
    let mut pair = Pair::new(1);
    pair.accept();
    let c = pair.c.ptr;
    let (lambda, kd, p) = pair.c.gains();
    let before = pair.c.estimates();
    let (mut l, mut k, mut pp) = ([7.0; N], [7.0; N], [7.0; 10 * N]);
    // SAFETY (every call): a live controller; non-NULL arrays have the puma560's lengths.
    unsafe {
        expect(arcgen_controller_gains(c, null_mut(), k.as_mut_ptr(), pp.as_mut_ptr()), NULL, &["`lambda` is NULL"]);
        expect(arcgen_controller_gains(c, l.as_mut_ptr(), null_mut(), pp.as_mut_ptr()), NULL, &["`kd` is NULL"]);
        expect(arcgen_controller_gains(c, l.as_mut_ptr(), k.as_mut_ptr(), null_mut()), NULL, &["`p` is NULL"]);
        assert!(l.iter().chain(&k).chain(&pp).all(|&x| x == 7.0), "nothing written on error");
        let zeros = [0.0; 10 * N];
        let z = zeros.as_ptr();
        expect(arcgen_controller_set_gains(c, null(), z, z), NULL, &["`lambda` is NULL"]);
        expect(arcgen_controller_set_gains(c, z, null(), z), NULL, &["`kd` is NULL"]);
        expect(arcgen_controller_set_gains(c, z, z, null()), NULL, &["`p` is NULL"]);
        expect(arcgen_controller_estimates(c, null_mut()), NULL, &["`a` is NULL"]);
        expect(arcgen_controller_set_estimates(c, null()), NULL, &["`a` is NULL"]);
        expect(arcgen_controller_dof(c, null_mut()), NULL, &["`n` is NULL"]);
    }
    let (l2, k2, p2) = pair.c.gains();
    assert_eq!((bits(&l2), bits(&k2), bits(&p2)), (bits(&lambda), bits(&kd), bits(&p)));
    assert_eq!(bits(&pair.c.estimates()), bits(&before));
}

#[test]
fn a_null_step_argument_rejects_the_cycle_with_the_safe_torque() {
    let mut pair = Pair::new(2);
    for which in 0..6 {
        pair.accept();
        pair.accept();
        let before = pair.c.estimates();
        let inputs = pair.inputs();
        let mut tau = [f64::NAN; N];
        let mut ptrs: [*const f64; 5] = std::array::from_fn(|i| inputs[i].as_ptr());
        let tau_ptr = if which == 5 { null_mut() } else { tau.as_mut_ptr() };
        let name = ["q", "qd", "q_d", "qd_d", "qdd_d", "tau"][which];
        if which < 5 {
            ptrs[which] = null();
        }
        // SAFETY: a live controller; the non-NULL arrays have 6 doubles.
        let code =
            unsafe { arcgen_controller_step(pair.c.ptr, ptrs[0], ptrs[1], ptrs[2], ptrs[3], ptrs[4], 1e-3, tau_ptr) };
        expect(code, NULL, &["arcgen_controller_step: ", &format!("`{name}` is NULL")]);
        let safe = pair.rust_rejects();
        if which < 5 {
            assert_eq!(bits(&tau), bits(&safe), "`{name}` NULL: tau is the safe torque");
        }
        assert_eq!(bits(&pair.c.estimates()), bits(&before), "`{name}` NULL: the estimates are untouched");
    }
    pair.accept(); // and the integration restarted as after any rejected cycle
}

#[test]
fn non_finite_step_inputs_are_refused_naming_the_input_and_joint() {
    let mut pair = Pair::new(3);
    let names = ["q", "qd", "q_d", "qd_d", "qdd_d"];
    for (which, name) in names.iter().enumerate() {
        for joint in 0..N {
            for (bad, shown) in [(f64::NAN, "NaN"), (f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf")] {
                pair.accept();
                let before = pair.c.estimates();
                let mut inputs = pair.inputs();
                inputs[which][joint] = bad;
                let [q, qd, q_d, qd_d, qdd_d] = &inputs;
                let (code, tau) = pair.c.step(q, qd, q_d, qd_d, qdd_d, 1e-3);
                let piece = format!("input `{name}[{joint}]` is {shown}, not a finite number");
                expect(code, INVALID, &["arcgen_controller_step: ", &piece]);
                assert_eq!(bits(&tau), bits(&pair.rust_rejects()), "{piece}: tau is the safe torque");
                assert!(tau.iter().all(|x| x.is_finite()) && tau.iter().any(|x| *x != 0.0), "gravity hold: {tau:?}");
                assert_eq!(bits(&pair.c.estimates()), bits(&before), "{piece}: the estimates are untouched");
            }
        }
    }
}

#[test]
fn bad_time_steps_are_refused_with_the_safe_torque() {
    let mut pair = Pair::new(4);
    for dt in [0.0, -0.0, -1e-3, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        pair.accept();
        let before = pair.c.estimates();
        let [q, qd, q_d, qd_d, qdd_d] = pair.inputs();
        let (code, tau) = pair.c.step(&q, &qd, &q_d, &qd_d, &qdd_d, dt);
        expect(code, INVALID, &["arcgen_controller_step: time step dt = ", "must be positive and finite"]);
        assert_eq!(bits(&tau), bits(&pair.rust_rejects()), "dt = {dt}");
        assert_eq!(bits(&pair.c.estimates()), bits(&before), "dt = {dt}");
    }
}

/// Before any accepted cycle the safe torque is zero; after one, with the estimates frozen at
/// the robot file's parameters (P = 0), it is the gravity torque at the last accepted q.
#[test]
fn the_safe_torque_is_zero_then_gravity_hold_at_the_last_accepted_q() {
    let mut c = Handle::new(puma(), 1e-3);
    let nan = [f64::NAN; N];
    let zero = [0.0; N];
    let (code, tau) = c.step(&nan, &zero, &zero, &zero, &zero, 1e-3);
    assert_eq!(code, INVALID);
    assert_eq!(bits(&tau), bits(&zero), "no accepted cycle yet: zero torque");

    let (lambda, kd, p) = c.gains();
    assert_eq!(c.set_gains(&lambda, &kd, &vec![0.0; p.len()]), OK);
    let q0 = [0.3, -0.8, 0.5, 0.2, -0.4, 0.9];
    let q_d = [0.35, -0.7, 0.4, 0.1, -0.3, 1.0];
    let (code, _) = c.step(&q0, &[0.2; N], &q_d, &[0.1; N], &[0.5; N], 1e-3);
    assert_eq!(code, OK);
    let (code, tau) = c.step(&q0, &nan, &q_d, &zero, &zero, 1e-3);
    assert_eq!(code, INVALID);
    let mut gravity = [0.0; N];
    // SAFETY: 6 doubles each.
    let code = unsafe {
        arcgen_inverse_dynamics(PUMA.as_ptr(), q0.as_ptr(), zero.as_ptr(), zero.as_ptr(), gravity.as_mut_ptr())
    };
    assert_eq!(code, OK);
    assert!(sample::rel_err(&tau, &gravity) < 1e-12, "gravity hold {tau:?} vs g(q) {gravity:?}");
    assert_eq!(bits(&c.estimates()), bits(&puma().model().params()), "P = 0 froze the estimates");
}

#[test]
fn bad_gains_are_refused_naming_the_entry_and_change_nothing() {
    let mut c = Handle::new(puma(), 1e-3);
    let (lambda, kd, p) = c.gains();
    for (which, name) in ["lambda", "kd", "p"].iter().enumerate() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut g = [lambda.clone(), kd.clone(), p.clone()];
            let index = if which == 2 { 37 } else { 4 };
            g[which][index] = bad;
            let code = c.set_gains(&g[0], &g[1], &g[2]);
            expect(code, INVALID, &["arcgen_controller_set_gains: ", &format!("`{name}[{index}]` is"), "not a finite"]);
        }
    }
    let mut negative = p.clone();
    negative[7] = -0.1;
    expect(c.set_gains(&lambda, &kd, &negative), INVALID, &["`p[7]` is -0.1; gains must not be negative"]);
    let (l2, k2, p2) = c.gains();
    assert_eq!((bits(&l2), bits(&k2), bits(&p2)), (bits(&lambda), bits(&kd), bits(&p)), "unchanged");
}

#[test]
fn bad_estimates_are_refused_and_change_nothing() {
    let mut c = Handle::new(puma(), 1e-3);
    let before = c.estimates();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut a = before.clone();
        a[23] = bad;
        expect(c.set_estimates(&a), INVALID, &["arcgen_controller_set_estimates: `estimates[23]` is"]);
    }
    assert_eq!(bits(&c.estimates()), bits(&before));
}

#[test]
fn bad_control_periods_are_refused() {
    for period in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        // SAFETY: a NUL-terminated name.
        let c = unsafe { arcgen_controller_new_for_period(PUMA.as_ptr(), period) };
        assert!(c.is_null(), "period {period}");
        let m = last();
        assert!(m.starts_with("arcgen_controller_new_for_period: control period"), "{m}");
        assert!(m.contains("must be positive and finite"), "{m}");
    }
}

#[test]
fn inverse_dynamics_refuses_non_finite_input_naming_it() {
    for (which, name) in ["q", "qd", "qdd"].iter().enumerate() {
        for (bad, shown) in [(f64::NAN, "NaN"), (f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf")] {
            let mut v = [[0.1; N]; 3];
            v[which][3] = bad;
            let mut tau = [7.0; N];
            // SAFETY: 6 doubles each.
            let code = unsafe {
                arcgen_inverse_dynamics(PUMA.as_ptr(), v[0].as_ptr(), v[1].as_ptr(), v[2].as_ptr(), tau.as_mut_ptr())
            };
            expect(code, INVALID, &["arcgen_inverse_dynamics: ", &format!("input `{name}[3]` is {shown}")]);
            assert_eq!(tau, [7.0; N], "tau untouched");
        }
    }
}

#[test]
fn overlapping_and_misaligned_arrays_are_refused() {
    let mut buffer = vec![0.0_f64; 38 * N + 1];
    let base = buffer.as_mut_ptr();
    // SAFETY (every call): the buffer holds every range used; overlapping ones are refused
    // before any slice is made.
    unsafe {
        let code = arcgen_law(PUMA.as_ptr(), base, base.add(27 * N - 1));
        expect(code, INVALID, &["arcgen_law: `input` and `output` overlap"]);
        expect(arcgen_law(PUMA.as_ptr(), base.add(11 * N - 1), base), INVALID, &["overlap"]);
        expect(arcgen_law(PUMA.as_ptr(), base, base), INVALID, &["overlap"]);
        assert_eq!(arcgen_law(PUMA.as_ptr(), base, base.add(27 * N)), OK, "adjacent arrays are fine");
        assert_eq!(arcgen_law(PUMA.as_ptr(), base.add(11 * N), base), OK, "adjacent arrays are fine");
    }
    let mut buffer = vec![0.0_f64; 4 * 38 * N];
    let base = buffer.as_mut_ptr();
    // SAFETY (every call): as above, four states' worth.
    unsafe {
        let code = arcgen_law4(PUMA.as_ptr(), base, base.add(4 * 27 * N - 1));
        expect(code, INVALID, &["arcgen_law4: `input` and `output` overlap"]);
        expect(arcgen_law4(PUMA.as_ptr(), base.add(4 * 11 * N - 1), base), INVALID, &["overlap"]);
        assert_eq!(arcgen_law4(PUMA.as_ptr(), base, base.add(4 * 27 * N)), OK, "adjacent arrays are fine");
    }
    let mut bytes = vec![7_u8; 8 * 10 * N + 8];
    let misaligned = bytes.as_mut_ptr().wrapping_add(1 + bytes.as_ptr().align_offset(8)).cast::<f64>();
    // SAFETY: a misaligned pointer is refused before it is used.
    let code = unsafe { arcgen_robot_params(PUMA.as_ptr(), misaligned) };
    expect(code, INVALID, &["arcgen_robot_params: `a`", "is not aligned"]);
    assert!(bytes.iter().all(|&b| b == 7), "nothing written");
}

#[test]
fn robot_names_past_the_end_are_null() {
    for i in [BUILT.len(), BUILT.len() + 1, usize::MAX] {
        assert!(arcgen_robot_name(i).is_null());
        let m = last();
        assert!(m.starts_with(&format!("arcgen_robot_name: index {i} is past the last robot")), "{m}");
    }
    assert!(!arcgen_robot_name(0).is_null());
    assert_eq!(last(), "", "a success clears the message");
}

#[test]
fn free_accepts_null_and_leaves_the_message() {
    // SAFETY: a NUL-terminated name.
    assert!(unsafe { arcgen_controller_new(c"nope".as_ptr()) }.is_null());
    let message = last();
    // SAFETY: NULL is allowed.
    unsafe { arcgen_controller_free(null_mut()) };
    assert_eq!(last(), message);
    // SAFETY: a NUL-terminated name; the controller is freed once.
    unsafe { arcgen_controller_free(arcgen_controller_new(PUMA.as_ptr())) };
    assert_eq!(last(), "", "new succeeded, and free left that as it was");
    assert_eq!(text(arcgen_version()), env!("CARGO_PKG_VERSION"));
}

#[test]
fn messages_are_per_thread_and_a_success_clears_them() {
    // SAFETY: NULL robot is refused.
    assert!(unsafe { arcgen_controller_new(null()) }.is_null());
    assert_eq!(last(), "arcgen_controller_new: `robot` is NULL");
    std::thread::spawn(|| {
        assert_eq!(last(), "", "a new thread has no message");
        assert!(arcgen_robot_name(usize::MAX).is_null());
        assert!(last().starts_with("arcgen_robot_name: "));
    })
    .join()
    .unwrap();
    assert_eq!(last(), "arcgen_controller_new: `robot` is NULL", "the other thread's error is its own");
    let mut n = 0;
    // SAFETY: a NUL-terminated name and a size_t.
    assert_eq!(unsafe { arcgen_robot_dof(PUMA.as_ptr(), &mut n) }, OK);
    assert_eq!(last(), "");
}
