//! The C API computes the very bits the Rust library does, for every built-in robot: inverse
//! dynamics as `BuiltRobot::inverse_dynamics`, the raw law as `BuiltRobot::step`, and the
//! controller as `AdaptiveController::with_defaults` driven through the same cycles (including
//! rejected ones, new gains and new estimates).

use arcgen::robots::{BUILT, BuiltRobot, GeneratedKernel};
use arcgen_c::*;
use arcgen_controller::control::{AdaptiveController, Controller, Desired};
use arcgen_controller::law::{InputBlock, LawOutput};
use arcgen_controller::sample::{self, Rng};
use rand::RngExt;

mod common;
use common::*;

fn random_state(rng: &mut Rng, n: usize) -> [Vec<f64>; 3] {
    [sample::uniform(rng, n, 3.0), sample::uniform(rng, n, 2.0), sample::uniform(rng, n, 4.0)]
}

#[test]
fn the_robots_are_listed_by_index_with_their_joint_counts() {
    assert_eq!(arcgen_robot_count(), BUILT.len());
    for (i, robot) in BUILT.iter().enumerate() {
        assert_eq!(text(arcgen_robot_name(i)), robot.name);
        let mut n = 0;
        // SAFETY: a NUL-terminated name and a size_t.
        assert_eq!(unsafe { arcgen_robot_dof(cname(robot).as_ptr(), &mut n) }, OK);
        assert_eq!(n, robot.dof);
        let mut a = vec![f64::NAN; 10 * n];
        // SAFETY: room for 10·n doubles.
        assert_eq!(unsafe { arcgen_robot_params(cname(robot).as_ptr(), a.as_mut_ptr()) }, OK);
        assert_eq!(bits(&a), bits(&robot.model().params()));
    }
    assert!(BUILT.iter().any(|r| r.name == "puma560"));
}

#[test]
fn inverse_dynamics_is_the_generated_kernel_s_bit_for_bit() {
    for robot in BUILT {
        let name = cname(robot);
        let mut rng = sample::rng(11);
        let n = robot.dof;
        for _ in 0..200 {
            let [q, qd, qdd] = random_state(&mut rng, n);
            let mut expected = vec![0.0; n];
            robot.inverse_dynamics(&q, &qd, &qdd, &mut expected).unwrap();
            let mut tau = vec![f64::NAN; n];
            // SAFETY: n doubles each.
            let code = unsafe {
                arcgen_inverse_dynamics(name.as_ptr(), q.as_ptr(), qd.as_ptr(), qdd.as_ptr(), tau.as_mut_ptr())
            };
            assert_eq!(code, OK, "{}", last());
            assert_eq!(bits(&tau), bits(&expected), "{}", robot.name);
            // The output may be an input.
            let mut inout = qdd.clone();
            // SAFETY: n doubles each; `inout` is both qdd and tau, which the function allows.
            let code = unsafe {
                arcgen_inverse_dynamics(name.as_ptr(), q.as_ptr(), qd.as_ptr(), inout.as_ptr(), inout.as_mut_ptr())
            };
            assert_eq!(code, OK);
            assert_eq!(bits(&inout), bits(&expected));
        }
    }
}

#[test]
fn the_raw_law_is_built_robot_step_bit_for_bit() {
    for robot in BUILT {
        let name = cname(robot);
        let mut rng = sample::rng(12);
        for input in sample::control_stream(&mut rng, robot.model(), 200) {
            let mut expected = LawOutput::zeros(robot.dof);
            robot.step(&input, &mut expected).unwrap();
            let mut out = vec![f64::NAN; 11 * robot.dof];
            // SAFETY: 27·n and 11·n doubles, not overlapping.
            let code = unsafe { arcgen_law(name.as_ptr(), input.as_slice().as_ptr(), out.as_mut_ptr()) };
            assert_eq!(code, OK, "{}", last());
            assert_eq!(bits(&out), bits(expected.as_slice()), "{}", robot.name);
        }
    }
}

#[test]
fn the_four_state_law_gives_each_state_its_law_within_1e_14() {
    for robot in BUILT {
        let name = cname(robot);
        let mut rng = sample::rng(13);
        let inputs = sample::control_stream(&mut rng, robot.model(), 200);
        for four in inputs.chunks_exact(4) {
            let interleaved: Vec<f64> =
                (0..27 * robot.dof).flat_map(|i| four.iter().map(move |input| input.as_slice()[i])).collect();
            let mut out = vec![f64::NAN; 4 * 11 * robot.dof];
            // SAFETY: 4·27·n and 4·11·n doubles, not overlapping.
            let code = unsafe { arcgen_law4(name.as_ptr(), interleaved.as_ptr(), out.as_mut_ptr()) };
            assert_eq!(code, OK, "{}", last());
            for (j, input) in four.iter().enumerate() {
                let mut expected = vec![0.0; 11 * robot.dof];
                // SAFETY: 27·n and 11·n doubles, not overlapping.
                assert_eq!(unsafe { arcgen_law(name.as_ptr(), input.as_slice().as_ptr(), expected.as_mut_ptr()) }, OK);
                let lane: Vec<f64> = out.iter().skip(j).step_by(4).copied().collect();
                let scale = expected.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                let e = lane.iter().zip(&expected).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs())) / scale;
                assert!(e <= 1e-14, "{}: state {j} of arcgen_law4 is {e:e} from arcgen_law", robot.name);
            }
        }
    }
}

#[test]
fn the_flat_law_refuses_wrong_lengths() {
    let puma = arcgen::robots::by_name("puma560").unwrap();
    let (input, mut output) = (vec![0.0; 27 * 6], vec![0.0; 11 * 6]);
    assert!(puma.step_flat(&input, &mut output).is_ok());
    let e = puma.step_flat(&input[1..], &mut output).unwrap_err().to_string();
    assert_eq!(e, "robot `puma560` has 6 joints, so the flat law input needs 162 entries, not 161");
    let e = puma.step_flat(&input, &mut output[..65]).unwrap_err().to_string();
    assert_eq!(e, "robot `puma560` has 6 joints, so the flat law output needs 66 entries, not 65");
}

/// Drives a C controller and the Rust `with_defaults` controller through the same random
/// cycles, with a variable time step, a rejected cycle every so often (each kind: NaN, inf, a
/// bad dt), new gains and new estimates; every torque and the estimates agree bit for bit.
fn drive(robot: &'static BuiltRobot, period: f64, cycles: usize, seed: u64) {
    let n = robot.dof;
    let mut c = Handle::new(robot, period);
    let mut rust = AdaptiveController::with_defaults(GeneratedKernel(robot), robot.model(), period).unwrap();
    let (lambda, kd, p) = c.gains();
    assert_eq!(bits(&lambda), bits(rust.input().get(InputBlock::Lambda)), "default gains as in simulate");
    assert_eq!(bits(&kd), bits(rust.input().get(InputBlock::Kd)));
    assert_eq!(bits(&p), bits(rust.input().get(InputBlock::P)));
    let mut rng = sample::rng(seed);
    let mut desired = Desired::zeros(n);
    let mut rejected = 0;
    for k in 0..cycles {
        let [q_d, qd_d, qdd_d] = random_state(&mut rng, n);
        let q: Vec<f64> = q_d.iter().map(|x| x + rng.random_range(-0.05..0.05)).collect();
        let mut qd: Vec<f64> = qd_d.iter().map(|x| x + rng.random_range(-0.2..0.2)).collect();
        let mut dt = period * rng.random_range(0.5..1.5);
        match k % 97 {
            13 => qd[k % n] = f64::NAN,
            42 => qd[k % n] = f64::NEG_INFINITY,
            71 => dt = -dt,
            _ => {}
        }
        if k % 250 == 249 {
            let scale = rng.random_range(0.5..2.0);
            let new_lambda: Vec<f64> = lambda.iter().map(|x| x * scale).collect();
            let new_kd: Vec<f64> = kd.iter().map(|x| x * scale).collect();
            let new_p: Vec<f64> = p.iter().map(|x| x / scale).collect();
            assert_eq!(c.set_gains(&new_lambda, &new_kd, &new_p), OK, "{}", last());
            rust.set_gains(&new_lambda, &new_kd, &new_p).unwrap();
        }
        if k == cycles / 2 {
            let a: Vec<f64> = c.estimates().iter().map(|x| x * 1.1).collect();
            assert_eq!(c.set_estimates(&a), OK);
            rust.set_estimates(&a).unwrap();
        }
        let (code, tau) = c.step(&q, &qd, &q_d, &qd_d, &qdd_d, dt);
        desired.set(&q_d, &qd_d, &qdd_d);
        let expected = rust.step(&q, &qd, &desired, dt);
        assert_eq!(code == OK, expected.is_ok(), "cycle {k}: {}", last());
        rejected += usize::from(code != OK);
        assert_eq!(bits(&tau), bits(rust.tau()), "{} cycle {k}", robot.name);
        if k % 100 == 0 {
            assert_eq!(bits(&c.estimates()), bits(rust.estimates()), "{} cycle {k}", robot.name);
        }
    }
    assert_eq!(bits(&c.estimates()), bits(rust.estimates()), "{}", robot.name);
    assert!(rejected >= 3 * (cycles / 97), "{rejected} rejected cycles");
    assert!(c.estimates() != robot.model().params(), "the estimates adapted");
}

#[test]
fn the_controller_is_with_defaults_bit_for_bit_for_every_robot() {
    for (i, robot) in BUILT.iter().enumerate() {
        drive(robot, 1e-3, 1500, 100 + i as u64);
    }
}

#[test]
fn the_default_gains_follow_the_period() {
    let puma = arcgen::robots::by_name("puma560").unwrap();
    drive(puma, 2e-3, 500, 7);
    let (_, kd_1k, _) = Handle::new(puma, 1e-3).gains();
    let (_, kd_500, _) = Handle::new(puma, 2e-3).gains();
    assert!(kd_1k != kd_500, "K_d is limited by the sampling period");
    let name = cname(puma);
    // SAFETY: a NUL-terminated name.
    let c = unsafe { arcgen_controller_new(name.as_ptr()) };
    let default = Handle { ptr: c, n: 6 };
    assert_eq!(bits(&default.gains().1), bits(&kd_1k), "arcgen_controller_new is 1 kHz");
    let mut n = 0;
    // SAFETY: a live controller and a size_t.
    assert_eq!(unsafe { arcgen_controller_dof(default.ptr, &mut n) }, OK);
    assert_eq!(n, 6);
    // SAFETY: a live controller.
    assert_eq!(text(unsafe { arcgen_controller_robot(default.ptr) }), "puma560");
}

/// Distinct controllers on distinct threads do not interfere: each gives the bits it gives
/// alone.
#[test]
fn distinct_controllers_run_concurrently() {
    let puma = arcgen::robots::by_name("puma560").unwrap();
    let run = || {
        let mut c = Handle::new(puma, 1e-3);
        let mut rng = sample::rng(5);
        let mut all = Vec::new();
        for _ in 0..2000 {
            let [q, qd, qdd] = random_state(&mut rng, 6);
            let (code, tau) = c.step(&q, &qd, &q, &qd, &qdd, 1e-3);
            assert_eq!(code, OK);
            all.extend(bits(&tau));
        }
        all.extend(bits(&c.estimates()));
        all
    };
    let alone = run();
    let together: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(run)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for t in together {
        assert!(t == alone, "a controller on its own thread gives the same bits");
    }
}
