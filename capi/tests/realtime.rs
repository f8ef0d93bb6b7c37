//! An accepted control cycle through the C API allocates nothing (the real-time claim of the
//! header): counted by a global allocator, per thread, over many cycles of every robot, after
//! the controller is made and the thread's first call.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use arcgen::robots::BUILT;
use arcgen_controller::sample;

mod common;
use common::*;

/// The system allocator, counting this thread's allocations.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn accepted_cycles_getters_and_setters_do_not_allocate() {
    for robot in BUILT {
        let n = robot.dof;
        let mut c = Handle::new(robot, 1e-3);
        let (lambda, kd, p) = c.gains();
        let mut rng = sample::rng(9);
        let states: Vec<[Vec<f64>; 5]> =
            (0..300).map(|_| [3.0, 2.0, 3.0, 2.0, 4.0].map(|s| sample::uniform(&mut rng, n, s))).collect();
        let mut tau = vec![0.0; n];
        // A first rejected cycle and its message: the thread's message buffer exists from now on.
        let nan = vec![f64::NAN; n];
        let [_, qd, q_d, qd_d, qdd_d] = &states[0];
        let mut a = vec![0.0; 10 * n];
        let input = vec![0.0; 27 * n];
        let mut output = vec![0.0; 11 * n];
        let input4 = vec![0.0; 4 * 27 * n];
        let mut output4 = vec![0.0; 4 * 11 * n];
        let name = cname(robot);
        let (mut l2, mut k2, mut p2) = (lambda.clone(), kd.clone(), p.clone());
        // SAFETY (all calls): a live controller and arrays of the robot's lengths.
        unsafe {
            arcgen_c::arcgen_controller_step(
                c.ptr,
                nan.as_ptr(),
                qd.as_ptr(),
                q_d.as_ptr(),
                qd_d.as_ptr(),
                qdd_d.as_ptr(),
                1e-3,
                tau.as_mut_ptr(),
            );
            let before = allocations();
            for [q, qd, q_d, qd_d, qdd_d] in &states {
                let code = arcgen_c::arcgen_controller_step(
                    c.ptr,
                    q.as_ptr(),
                    qd.as_ptr(),
                    q_d.as_ptr(),
                    qd_d.as_ptr(),
                    qdd_d.as_ptr(),
                    1e-3,
                    tau.as_mut_ptr(),
                );
                assert_eq!(code, OK);
            }
            assert_eq!(c.set_gains(&lambda, &kd, &p), OK);
            let code = arcgen_c::arcgen_controller_gains(c.ptr, l2.as_mut_ptr(), k2.as_mut_ptr(), p2.as_mut_ptr());
            assert_eq!(code, OK);
            let mut dof = 0;
            assert_eq!(arcgen_c::arcgen_controller_dof(c.ptr, &mut dof), OK);
            assert_eq!(arcgen_c::arcgen_controller_estimates(c.ptr, a.as_mut_ptr()), OK);
            assert_eq!(c.set_estimates(&a), OK);
            let after_steps = allocations();
            let before_law = allocations();
            assert_eq!(arcgen_c::arcgen_law(name.as_ptr(), input.as_ptr(), output.as_mut_ptr()), OK);
            assert_eq!(arcgen_c::arcgen_law4(name.as_ptr(), input4.as_ptr(), output4.as_mut_ptr()), OK);
            let after_law = allocations();
            assert_eq!(
                after_steps - before,
                0,
                "{}: 300 accepted cycles, the getters and setters allocated",
                robot.name
            );
            assert_eq!(after_law - before_law, 0, "{}: arcgen_law or arcgen_law4 allocated", robot.name);
        }
    }
}
