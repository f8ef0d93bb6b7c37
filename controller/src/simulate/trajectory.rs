//! Desired joint trajectories with exact first and second derivatives, kept within the robot
//! file's joint limits: a smooth multi-sine per joint (the default, persistently exciting) and
//! quintic point-to-point moves between seeded random waypoints.
//!
//! Both start at rest (`q̇_d(0) = 0`), so the plant can start on the trajectory at rest.

use std::f64::consts::PI;

use rand::RngExt;

use crate::control::Desired;
use crate::model::{JointType, Robot};
use crate::sample;

/// Which kind of desired trajectory to follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryKind {
    /// Three cosines per joint with distinct frequencies (0.2–1.1 Hz).
    MultiSine,
    /// Quintic point-to-point moves (zero velocity and acceleration at each waypoint).
    Quintic,
}

impl TrajectoryKind {
    /// The option value naming this kind: `multisine` or `quintic`.
    pub fn name(self) -> &'static str {
        match self {
            TrajectoryKind::MultiSine => "multisine",
            TrajectoryKind::Quintic => "quintic",
        }
    }
}

/// Frequency multipliers of the three components of every joint (incommensurate).
const MULTIPLIERS: [f64; 3] = [1.0, 2.3, 3.7];
/// Share of a joint's amplitude per component.
const WEIGHTS: [f64; 3] = [0.5, 0.3, 0.2];
/// Base frequency of joint 0 (Hz); joint `i` uses `BASE_HZ · (1 + 0.11 i)`.
const BASE_HZ: f64 = 0.2;
/// Fraction of a joint's half-range a trajectory may use on each side of the centre.
const RANGE_FRACTION: f64 = 0.35;
/// Largest excursion from the centre (rad for revolute joints).
const MAX_AMPLITUDE_REVOLUTE: f64 = 1.0;
/// Largest excursion from the centre (m for prismatic joints).
const MAX_AMPLITUDE_PRISMATIC: f64 = 0.1;
/// Fraction of a joint's speed limit a trajectory may use.
const SPEED_FRACTION: f64 = 0.8;
/// Duration of one quintic move (s), before stretching for speed limits.
const QUINTIC_MOVE_SECONDS: f64 = 1.5;
/// Peak speed of a quintic move, as a multiple of distance over duration.
const QUINTIC_PEAK_SPEED: f64 = 1.875;

/// A desired trajectory for every joint, evaluated exactly at any time.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory {
    /// `q_d,i(t) = c_i − Σ_k A_ik cos(ω_ik t)`.
    MultiSine {
        /// Centre `c_i` per joint.
        centre: Vec<f64>,
        /// Amplitudes `A_ik` per joint.
        amplitude: Vec<[f64; 3]>,
        /// Angular frequencies `ω_ik` (rad/s) per joint.
        omega: Vec<[f64; 3]>,
    },
    /// Quintic moves of `segment` seconds from `waypoints[j]` to `waypoints[j + 1]`; the last
    /// waypoint is held after the end.
    Quintic {
        /// Poses to pass through at rest, the first at `t = 0`.
        waypoints: Vec<Vec<f64>>,
        /// Duration of one move (s).
        segment: f64,
    },
}

/// Centre and largest usable excursion of each joint, from its limits (or a default range).
fn joint_ranges(robot: &Robot) -> Vec<(f64, f64)> {
    robot
        .links
        .iter()
        .map(|link| {
            let cap = match link.joint {
                JointType::Revolute => MAX_AMPLITUDE_REVOLUTE,
                JointType::Prismatic => MAX_AMPLITUDE_PRISMATIC,
            };
            match link.limits.q {
                Some([lo, hi]) => (0.5 * (lo + hi), (RANGE_FRACTION * 0.5 * (hi - lo)).min(cap)),
                None => (0.0, cap.min(RANGE_FRACTION * PI)),
            }
        })
        .collect()
}

impl Trajectory {
    /// The default multi-sine for `robot`: joint `i` moves about the middle of its range by at
    /// most 35 % of its half-range (and 1 rad or 0.1 m), at most 80 % of its speed limit.
    pub fn multisine(robot: &Robot) -> Trajectory {
        let ranges = joint_ranges(robot);
        let mut centre = Vec::with_capacity(ranges.len());
        let mut amplitude = Vec::with_capacity(ranges.len());
        let mut omega = Vec::with_capacity(ranges.len());
        for (i, &(c, reach)) in ranges.iter().enumerate() {
            let base = 2.0 * PI * BASE_HZ * (1.0 + 0.11 * i as f64);
            let w: [f64; 3] = MULTIPLIERS.map(|m| base * m);
            let mut a: [f64; 3] = WEIGHTS.map(|s| s * reach);
            if let Some(limit) = robot.links[i].limits.qd {
                let peak: f64 = a.iter().zip(&w).map(|(a, w)| a * w).sum();
                if peak > SPEED_FRACTION * limit {
                    a = a.map(|x| x * SPEED_FRACTION * limit / peak);
                }
            }
            centre.push(c);
            amplitude.push(a);
            omega.push(w);
        }
        Trajectory::MultiSine { centre, amplitude, omega }
    }

    /// Quintic moves through seeded random waypoints spanning `duration` seconds, within the same
    /// ranges as [`Trajectory::multisine`]; a move lasts 1.5 s, longer if a speed limit needs it.
    pub fn quintic(robot: &Robot, duration: f64, seed: u64) -> Trajectory {
        let ranges = joint_ranges(robot);
        let mut rng = sample::rng(seed);
        let mut segment = QUINTIC_MOVE_SECONDS;
        for (link, &(_, reach)) in robot.links.iter().zip(&ranges) {
            if let Some(limit) = link.limits.qd {
                segment = segment.max(QUINTIC_PEAK_SPEED * 2.0 * reach / (SPEED_FRACTION * limit));
            }
        }
        let moves = (duration / segment).ceil().max(1.0) as usize;
        let waypoints = (0..=moves)
            .map(|_| ranges.iter().map(|&(c, reach)| c + reach * rng.random_range(-1.0..=1.0)).collect())
            .collect();
        Trajectory::Quintic { waypoints, segment }
    }

    /// Builds the trajectory of `kind` for `robot` (the seed only matters for quintic moves).
    pub fn new(kind: TrajectoryKind, robot: &Robot, duration: f64, seed: u64) -> Trajectory {
        match kind {
            TrajectoryKind::MultiSine => Trajectory::multisine(robot),
            TrajectoryKind::Quintic => Trajectory::quintic(robot, duration, seed),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Trajectory::MultiSine { centre, .. } => centre.len(),
            Trajectory::Quintic { waypoints, .. } => waypoints[0].len(),
        }
    }

    /// The centre of the motion: the point gains are tuned about.
    pub fn centre(&self) -> Vec<f64> {
        match self {
            Trajectory::MultiSine { centre, .. } => centre.clone(),
            Trajectory::Quintic { waypoints, .. } => {
                let n = waypoints.len() as f64;
                (0..self.dof()).map(|i| waypoints.iter().map(|w| w[i]).sum::<f64>() / n).collect()
            }
        }
    }

    /// Writes `q_d(t), q̇_d(t), q̈_d(t)` into `out`, which must be laid out for
    /// [`Trajectory::dof`] joints (see [`Desired::zeros`]; shorter vectors panic).
    pub fn eval(&self, t: f64, out: &mut Desired) {
        match self {
            Trajectory::MultiSine { centre, amplitude, omega } => {
                for i in 0..centre.len() {
                    let (mut q, mut qd, mut qdd) = (centre[i], 0.0, 0.0);
                    for (a, w) in amplitude[i].iter().zip(&omega[i]) {
                        let (s, c) = (w * t).sin_cos();
                        q -= a * c;
                        qd += a * w * s;
                        qdd += a * w * w * c;
                    }
                    out.q[i] = q;
                    out.qd[i] = qd;
                    out.qdd[i] = qdd;
                }
            }
            Trajectory::Quintic { waypoints, segment } => {
                let last = waypoints.len() - 1;
                let j = ((t / segment).floor().max(0.0) as usize).min(last);
                let (from, to) = (&waypoints[j], &waypoints[(j + 1).min(last)]);
                let tau = if j == last { 0.0 } else { (t / segment - j as f64).clamp(0.0, 1.0) };
                // s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its derivatives in τ.
                let (t2, t3) = (tau * tau, tau * tau * tau);
                let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
                let ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
                let dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2);
                for i in 0..from.len() {
                    let d = to[i] - from[i];
                    out.q[i] = from[i] + d * s;
                    out.qd[i] = d * ds / segment;
                    out.qdd[i] = d * dds / (segment * segment);
                }
            }
        }
    }
}
