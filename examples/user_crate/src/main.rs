//! One second of 1 kHz adaptive control of `my_arm` carrying a 1 kg payload its model does not
//! know, on arcgen's reference plant (RK4 on the articulated-body algorithm), against the same law
//! with its estimates frozen (computed torque with the nominal model). Prints both tracking
//! errors; exits non-zero unless adapting does better, so CI can run it as a check.

use std::process::ExitCode;

use arcgen_controller::control::{AdaptiveController, Controller, Desired};
use arcgen_controller::model::Robot;
use arcgen_controller::simulate::plant::with_payload;
use arcgen_controller::simulate::{Payload, Plant, Trajectory};

// The generated controller of robots/my_arm.toml (see build.rs): `my_arm::step`, `my_arm::Law`,
// `my_arm::tasks_coarse`, `my_arm::robot()`, …
arcgen_controller::include_robot!(my_arm);

const PERIOD: f64 = 1e-3;

/// RMS tracking error (rad) over the last half of a 1 s run; `adapt = false` freezes `â`.
fn run(robot: &Robot, adapt: bool) -> Result<f64, Box<dyn std::error::Error>> {
    // The gains `arcgen simulate` would choose for this robot; `set_gains` replaces them.
    let mut controller = AdaptiveController::with_defaults(my_arm::Law, robot, PERIOD)?;
    if !adapt {
        let (lambda, kd) = (controller.lambda().to_vec(), controller.kd().to_vec());
        controller.set_gains(&lambda, &kd, &vec![0.0; 10 * my_arm::DOF])?;
    }
    let trajectory = Trajectory::multisine(robot);
    let mut desired = Desired::zeros(my_arm::DOF);
    trajectory.eval(0.0, &mut desired);
    let truth = with_payload(robot, &Payload { mass: 1.0, offset: [0.0, 0.0, 0.05] });
    let mut plant = Plant::new(truth, &desired.q, &desired.qd);
    let mut sum = 0.0;
    for k in 0..1000 {
        trajectory.eval(k as f64 * PERIOD, &mut desired);
        // A real loop reads the encoders here, and sends `tau` to the drives.
        let tau = match controller.step(plant.q(), plant.qd(), &desired, PERIOD) {
            Ok(tau) => tau.to_vec(),
            // Non-finite sensor data: the controller commands its safe torque (gravity hold).
            Err(e) => {
                eprintln!("cycle {k}: {e}");
                controller.tau().to_vec()
            }
        };
        if k >= 500 {
            sum += plant.q().iter().zip(&desired.q).map(|(q, d)| (q - d).powi(2)).sum::<f64>();
        }
        plant.advance(&tau, PERIOD, 2);
    }
    Ok((sum / 500.0).sqrt())
}

/// Both runs of the generated robot.
fn compare() -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let robot = my_arm::robot()?;
    Ok((run(&robot, true)?, run(&robot, false)?))
}

fn main() -> ExitCode {
    match compare() {
        Ok((adaptive, frozen)) => {
            println!("my_arm, 1 s at 1 kHz, an unknown 1 kg payload; RMS tracking error over the last 0.5 s:");
            println!("  adaptive       {:.2} mrad", 1e3 * adaptive);
            println!("  frozen model   {:.2} mrad", 1e3 * frozen);
            println!("generated law: {:?} operations per cycle (mul, add, neg, sin/cos)", my_arm::OPS);
            if adaptive < frozen { ExitCode::SUCCESS } else { ExitCode::FAILURE }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
