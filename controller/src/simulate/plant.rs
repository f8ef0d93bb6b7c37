//! The plant: the *true* robot (the nominal model plus a payload the controller does not know),
//! integrated by classical RK4 on its articulated-body forward dynamics, with the joint torque
//! held constant over each control period (zero-order hold, as a real drive does).

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::aba;
use crate::inertia::{PARAMS_PER_LINK, from_mass_com_inertia};
use crate::model::Robot;

/// A point mass rigidly attached to the last link.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Payload {
    /// Mass (kg).
    pub mass: f64,
    /// Position in the last link's frame (m).
    pub offset: [f64; 3],
}

/// `robot` with `payload` added to its last link's inertial parameters.
pub fn with_payload(robot: &Robot, payload: &Payload) -> Robot {
    let mut truth = robot.clone();
    let extra = from_mass_com_inertia(payload.mass, &Vector3::from(payload.offset), &Matrix3::zeros());
    if let Some(last) = truth.links.last_mut() {
        for i in 0..PARAMS_PER_LINK {
            last.inertia.0[i] += extra.0[i];
        }
    }
    truth
}

/// The simulated arm: its true model, its state `(q, q̇)` and RK4 scratch space.
#[derive(Clone, Debug)]
pub struct Plant {
    robot: Robot,
    q: Vec<f64>,
    qd: Vec<f64>,
    stage_q: Vec<f64>,
    stage_qd: Vec<f64>,
    sum_qd: Vec<f64>,
    sum_qdd: Vec<f64>,
}

impl Plant {
    /// A plant of the true model `robot` at state `(q, q̇)`. The forward dynamics panic later if
    /// `q`, `q̇` or a torque do not have one entry per joint.
    pub fn new(robot: Robot, q: &[f64], qd: &[f64]) -> Plant {
        let n = robot.dof();
        Plant {
            robot,
            q: q.to_vec(),
            qd: qd.to_vec(),
            stage_q: vec![0.0; n],
            stage_qd: vec![0.0; n],
            sum_qd: vec![0.0; n],
            sum_qdd: vec![0.0; n],
        }
    }

    /// The true model.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// Whether the state is finite (a diverging closed loop ends as NaN or infinity).
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(&self.qd).all(|x| x.is_finite())
    }

    /// Advances the state by `period` seconds under the constant torque `tau`, in `substeps`
    /// classical Runge–Kutta steps of `period / substeps` each.
    pub fn advance(&mut self, tau: &[f64], period: f64, substeps: usize) {
        let h = period / substeps as f64;
        for _ in 0..substeps {
            self.rk4_step(tau, h);
        }
    }

    /// One RK4 step of `ẋ = (q̇, ABA(q, q̇, τ))`.
    fn rk4_step(&mut self, tau: &[f64], h: f64) {
        let n = self.q.len();
        self.sum_qd.fill(0.0);
        self.sum_qdd.fill(0.0);
        self.stage_q.copy_from_slice(&self.q);
        self.stage_qd.copy_from_slice(&self.qd);
        for (weight, next) in [(1.0, 0.5), (2.0, 0.5), (2.0, 1.0), (1.0, 0.0)] {
            let qdd = aba(&self.robot, &self.stage_q, &self.stage_qd, tau);
            for i in 0..n {
                let (v, a) = (self.stage_qd[i], qdd[i]);
                self.sum_qd[i] += weight * v;
                self.sum_qdd[i] += weight * a;
                self.stage_q[i] = self.q[i] + next * h * v;
                self.stage_qd[i] = self.qd[i] + next * h * a;
            }
        }
        for i in 0..n {
            self.q[i] += h / 6.0 * self.sum_qd[i];
            self.qd[i] += h / 6.0 * self.sum_qdd[i];
        }
    }
}
