//! The adaptive controller as a user's control loop calls it: a variable time step, gains and
//! estimates replaced between cycles, bad values refused with the estimates untouched, and the
//! default controller tracking on the reference plant with the reference law.

use arcgen_controller::control::{AdaptiveController, Controller, Desired, Remedy, SetupError};
use arcgen_controller::law::ReferenceLaw;
use arcgen_controller::simulate::{Gains, Plant, Trajectory};

mod common;
use common::robot as load;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Two cycles at `(q, q̇)` with the desired motion `d`: the second integrates with time step `h`.
fn two_cycles(h: f64) -> (Vec<f64>, Vec<f64>) {
    let robot = load("planar2");
    let gains = Gains { lambda: vec![5.0; 2], kd: vec![10.0; 2], p: vec![0.5; 20], ..Gains::default() };
    let mut c = AdaptiveController::new(ReferenceLaw(robot.clone()), &gains, &robot.params(), Remedy::None).unwrap();
    let d = Desired { q: vec![0.3, -0.2], qd: vec![0.1, 0.4], qdd: vec![1.0, -0.5] };
    c.step(&[0.1, 0.1], &[0.0, 0.2], &d, 1e-3).unwrap();
    let first = c.estimates().to_vec();
    c.step(&[0.12, 0.08], &[0.05, 0.25], &d, h).unwrap();
    (first, c.estimates().to_vec())
}

#[test]
fn the_estimates_integrate_over_each_cycle_s_own_time_step() {
    let (first, after_h) = two_cycles(1e-3);
    let (first2, after_2h) = two_cycles(2e-3);
    assert_eq!(bits(&first), bits(&first2), "the first cycle only records ȧ");
    assert_eq!(bits(&first), bits(&load("planar2").params()));
    for j in 0..first.len() {
        let (d1, d2) = (after_h[j] - first[j], after_2h[j] - first[j]);
        assert!((d2 - 2.0 * d1).abs() <= 1e-12 * d1.abs().max(1e-300), "parameter {j}: {d1:e} over h, {d2:e} over 2h");
    }
    assert!(after_h.iter().zip(&first).any(|(a, b)| a != b), "the estimates move");
}

#[test]
fn gains_and_estimates_can_be_replaced_between_cycles() {
    let robot = load("planar2");
    let mut c = AdaptiveController::with_defaults(ReferenceLaw(robot.clone()), &robot, 1e-3).unwrap();
    let d = Desired { q: vec![0.3, -0.2], qd: vec![0.0; 2], qdd: vec![0.0; 2] };
    let err = |r: Result<(), SetupError>| r.unwrap_err().to_string();
    assert_eq!(
        err(c.set_gains(&[1.0], &[1.0; 2], &[0.0; 20])),
        "the law kernel is for 2 joints, so `lambda` needs 2 entries, not 1"
    );
    assert_eq!(err(c.set_gains(&[1.0; 2], &[f64::NAN, 1.0], &[0.0; 20])), "`kd[0]` is NaN, not a finite number");
    assert_eq!(err(c.set_gains(&[1.0; 2], &[1.0; 2], &[-0.1; 20])), "`p[0]` is -0.1; gains must not be negative");
    assert_eq!(
        err(c.set_estimates(&[0.0; 19])),
        "the law kernel is for 2 joints, so `estimates` needs 20 entries, not 19"
    );
    assert_eq!(bits(c.estimates()), bits(&robot.params()), "refused settings change nothing");

    // P = 0 freezes the estimates: the controller is computed torque.
    c.set_gains(&[10.0; 2], &[20.0; 2], &[0.0; 20]).unwrap();
    for _ in 0..5 {
        c.step(&[0.0, 0.0], &[0.1, 0.0], &d, 1e-3).unwrap();
    }
    assert_eq!(bits(c.estimates()), bits(&robot.params()));
    let doubled: Vec<f64> = robot.params().iter().map(|a| 2.0 * a).collect();
    c.set_estimates(&doubled).unwrap();
    assert_eq!(bits(c.estimates()), bits(&doubled));
    let tau_doubled = c.step(&[0.0, 0.0], &[0.0, 0.0], &Desired::zeros(2), 1e-3).unwrap().to_vec();
    c.set_estimates(&robot.params()).unwrap();
    let tau = c.step(&[0.0, 0.0], &[0.0, 0.0], &Desired::zeros(2), 1e-3).unwrap();
    // At rest with no error the torque is gravity: linear in the parameters.
    for (a, b) in tau_doubled.iter().zip(tau) {
        assert!((a - 2.0 * b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs 2·{b}");
    }
    assert!(AdaptiveController::with_defaults(ReferenceLaw(robot.clone()), &robot, 0.0).is_err());
}

#[test]
fn the_default_controller_tracks_on_the_reference_plant() {
    let robot = load("planar2");
    let period = 1e-3;
    let mut c = AdaptiveController::with_defaults(ReferenceLaw(robot.clone()), &robot, period).unwrap();
    let trajectory = Trajectory::multisine(&robot);
    let mut d = Desired::zeros(2);
    trajectory.eval(0.0, &mut d);
    let mut plant = Plant::new(robot.clone(), &[d.q[0] + 0.05, d.q[1] - 0.05], &d.qd);
    let mut worst_late = 0.0_f64;
    for k in 0..1000 {
        trajectory.eval(k as f64 * period, &mut d);
        let tau = c.step(plant.q(), plant.qd(), &d, period).unwrap().to_vec();
        if k >= 900 {
            worst_late = worst_late.max((plant.q()[0] - d.q[0]).abs()).max((plant.q()[1] - d.q[1]).abs());
        }
        plant.advance(&tau, period, 2);
    }
    assert!(worst_late < 5e-3, "tracking error after 0.9 s: {worst_late} rad (started at 0.05)");
}
