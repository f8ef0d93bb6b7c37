//! Controller gains: `Λ` and `K_d` per joint, the adaptation gain `P` per parameter and the
//! per-parameter scales the projection bounds are built from, all derived from the nominal model
//! and the desired trajectory, so that one set of tuning numbers fits any robot file.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::dynamics::crba;
use crate::inertia::PARAMS_PER_LINK;
use crate::law::regressor;
use crate::model::Robot;

use super::trajectory::Trajectory;
use crate::control::Desired;

/// The few numbers the gains are derived from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Tuning {
    /// `Λ` for every joint (1/s): the error `e = q − q_d` decays at this rate once `s = 0`.
    pub lambda: f64,
    /// `K_d,i / H_ii` (1/s): the rate at which the sliding variable `s` decays.
    pub bandwidth: f64,
    /// Adaptation rate `r` (1/s): each parameter, adapting alone, would converge at about this
    /// rate (see [`Gains::for_robot`]).
    pub adaptation: f64,
}

impl Default for Tuning {
    fn default() -> Tuning {
        Tuning { lambda: 10.0, bandwidth: 20.0, adaptation: 10.0 }
    }
}

/// Gains of all three controllers (the baselines use `Λ` and `K_d` only).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Gains {
    /// Diagonal of `Λ` (1/s).
    pub lambda: Vec<f64>,
    /// Diagonal of `K_d` (N·m·s/rad).
    pub kd: Vec<f64>,
    /// Adaptation gains `P`, one per parameter, all strictly positive.
    pub p: Vec<f64>,
    /// Typical magnitude of each parameter (its unit): `max(|a_j|, floor of its kind)`.
    pub param_scale: Vec<f64>,
    /// Largest safe change of each parameter from the nominal model (infinite for parameters no
    /// `H_ii` depends on): see [`Gains::for_robot`].
    pub safe_change: Vec<f64>,
}

/// Smallest `H_ii` used for `K_d`, as a fraction of the largest (light wrists still get a gain
/// that can carry a payload).
const INERTIA_FLOOR: f64 = 0.01;
/// Largest `K_d,i T / H_ii`: the sampled velocity loop `s_{k+1} ≈ (1 − K_d T / H) s_k` stays
/// well damped (it turns unstable at 2).
const DISCRETE_GAIN_LIMIT: f64 = 0.25;
/// Smallest mass scale, as a fraction of the robot's total mass.
const MASS_FLOOR: f64 = 0.1;
/// Smallest characteristic link length (m).
const LENGTH_FLOOR: f64 = 0.1;
/// Points of the desired trajectory the regressor is sampled at to size `P`.
const SAMPLES: usize = 100;
/// Longest stretch of the trajectory sampled (s).
const SAMPLE_HORIZON: f64 = 20.0;
/// Regressor weights below this fraction of the largest count as unexcited (and get the
/// adaptation gain of a weight this size).
const WEIGHT_FLOOR: f64 = 1e-6;

impl Gains {
    /// Gains for `robot` (the controller's nominal model) following `trajectory` over
    /// `duration` seconds at control period `period`:
    ///
    /// - `Λ_i = λ`;
    /// - `K_d,i = min(bandwidth · max(H_ii, 1 % of max H_ii), 0.25 H_ii / T)` at the trajectory's
    ///   centre: a light wrist gets a gain that can carry a payload, as far as the sampling
    ///   allows (a payload only adds inertia, so the bound holds for the true robot too); then
    ///   lowered where the joints' coupling needs it, until `T λ_max(H⁻¹ K_d) ≤ 0.25` along the
    ///   trajectory (see `limit_coupled_gains`);
    /// - `P_j = r / w_j` with `w_j = mean Y_jᵀ K_d⁻¹ Y_j` over the desired trajectory (`Y_j` the
    ///   regressor column of parameter `j` at `q = q_d, q̇ = q̇_r = q̇_d, q̈_r = q̈_d`). While `s`
    ///   settles faster than the estimates (`s ≈ K_d⁻¹ Y ã`), `ã̇_j = −P_j Y_jᵀ K_d⁻¹ Y_j ã_j`:
    ///   every parameter converges at about the rate `r` whatever its unit and whichever joints
    ///   it moves, using only the gains (not the inertia, which the payload changes). Parameters
    ///   the trajectory hardly excites get the gain of `w_j = 10⁻⁶ max w`.
    ///
    /// `param_scale_j = max(|a_j|, floor)` with floors `m̄ = 10 %` of the total mass for masses,
    /// `m̄ ℓ` for first moments and `m̄ ℓ²` for inertias, `ℓ` the mean link length ([`crate::model::Link::length`]).
    ///
    /// `safe_change_j = min_i H_ii / (2 T Λ_i |∂H_ii/∂a_j|)` over the trajectory. The law's
    /// feed-forward `Ĥ q̈_r` with `q̈_r = q̈_d − Λ(q̇ − q̇_d)` feeds the measured velocity back
    /// with gain `Λ Ĥ`; sampled at period `T` with the torque held, joint `i`'s velocity loop has
    /// gain about `T (K_d,i + Λ_i Ĥ_ii) / H_ii` and turns unstable at 2. An estimate within its
    /// safe change of the nominal value moves that gain by at most ½ (a payload only adds to
    /// `H_ii`, so the true loop has more margin) — the bound [`super::Robust::Projection`]
    /// enforces. On the PUMA 560's wrist (`H_66 = 4·10⁻⁵ kg·m²`) the plain law can raise `Ĵ_zz` of
    /// link 6 a hundredfold within a second of a heavy payload's transient, and the loop then
    /// oscillates at the sampling frequency.
    pub fn for_robot(robot: &Robot, trajectory: &Trajectory, duration: f64, period: f64, tuning: &Tuning) -> Gains {
        let n = robot.dof();
        let h = crba(robot, &trajectory.centre());
        let h_max = (0..n).map(|i| h[(i, i)]).fold(0.0_f64, f64::max);
        let mut kd: Vec<f64> = (0..n)
            .map(|i| {
                let hii = h[(i, i)];
                (tuning.bandwidth * hii.max(INERTIA_FLOOR * h_max)).min(DISCRETE_GAIN_LIMIT * hii / period)
            })
            .collect();
        let horizon = duration.min(SAMPLE_HORIZON);
        limit_coupled_gains(robot, trajectory, horizon, period, &mut kd);
        let weights = regressor_weights(robot, trajectory, horizon, &kd);
        let w_max = weights.iter().copied().fold(0.0_f64, f64::max);
        let w_floor = (WEIGHT_FLOOR * w_max).max(f64::MIN_POSITIVE);
        let p: Vec<f64> = weights.iter().map(|&w| tuning.adaptation / w.max(w_floor)).collect();
        let total_mass: f64 = robot.links.iter().map(|l| l.inertia.mass()).sum();
        let length = (robot.links.iter().map(|l| l.length()).sum::<f64>() / n as f64).max(LENGTH_FLOOR);
        let mass = (MASS_FLOOR * total_mass).max(f64::MIN_POSITIVE);
        let param_scale: Vec<f64> = robot
            .params()
            .iter()
            .enumerate()
            .map(|(j, a)| {
                let floor = match j % PARAMS_PER_LINK {
                    0..=5 => mass * length * length,
                    6..=8 => mass * length,
                    _ => mass,
                };
                a.abs().max(floor)
            })
            .collect();
        let safe_change = safe_changes(robot, trajectory, horizon, period * tuning.lambda);
        Gains { lambda: vec![tuning.lambda; n], kd, p, param_scale, safe_change }
    }
}

/// Lowers `kd` until the sampled velocity loop is well damped with the joints coupled, at every
/// sampled configuration of the trajectory: `T λ_max(H⁻¹ K_d) ≤ 0.25`.
///
/// The per-joint rule `K_d,i ≤ 0.25 H_ii / T` only bounds the diagonal: with `Ĥ = H` the error
/// obeys `H ṡ ≈ −K_d s` between samples, so `s_{k+1} ≈ (1 − T H⁻¹K_d) s_k`, and on a strongly
/// coupled arm (a long chain, or a light wrist riding on a heavy forearm) `H⁻¹` has eigenvalues
/// far above `1/H_ii`: arm12 diverged within five control periods with the diagonal rule alone.
/// The largest eigenvalue is that of `K^{½} H⁻¹ K^{½}`; each round lowers every joint's gain by
/// the excess, weighted by its share of the dominant eigenvector, until the bound holds.
fn limit_coupled_gains(robot: &Robot, trajectory: &Trajectory, horizon: f64, period: f64, kd: &mut [f64]) {
    let n = robot.dof();
    let mut d = Desired::zeros(n);
    let inverses: Vec<DMatrix<f64>> = (0..GAIN_SAMPLES)
        .filter_map(|k| {
            trajectory.eval(horizon * k as f64 / GAIN_SAMPLES as f64, &mut d);
            crba(robot, &d.q).cholesky().map(|c| c.inverse())
        })
        .collect();
    for _ in 0..400 {
        let mut worst: Option<(f64, DVector<f64>)> = None;
        for h_inv in &inverses {
            let m = DMatrix::from_fn(n, n, |i, j| kd[i].sqrt() * h_inv[(i, j)] * kd[j].sqrt());
            let eig = SymmetricEigen::new(m);
            let (i, &lambda) =
                eig.eigenvalues.iter().enumerate().fold((0, &f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
            if worst.as_ref().is_none_or(|(w, _)| lambda > *w) {
                worst = Some((lambda, eig.eigenvectors.column(i).into_owned()));
            }
        }
        let Some((lambda, v)) = worst else { return };
        let excess = period * lambda / DISCRETE_GAIN_LIMIT;
        if excess <= 1.0 + 1e-9 {
            return;
        }
        // Small steps, so that a joint loses gain only while it takes part in the worst mode.
        let share = v.amax().powi(2);
        for (k, x) in kd.iter_mut().zip(v.iter()) {
            *k /= excess.powf(0.5 * x * x / share);
        }
    }
}

/// Configurations along the trajectory where the coupled gain bound is enforced (every 0.1 s of
/// the default 20 s horizon: the bound changes fast near wrist singularities).
const GAIN_SAMPLES: usize = 200;

/// Configurations along the trajectory where the safe changes are evaluated.
const SAFETY_SAMPLES: usize = 20;

/// `min_i H_ii / (2 T Λ |∂H_ii/∂a_j|)` over the first `horizon` seconds of the trajectory.
fn safe_changes(robot: &Robot, trajectory: &Trajectory, horizon: f64, t_lambda: f64) -> Vec<f64> {
    let n = robot.dof();
    let m = PARAMS_PER_LINK * n;
    let mut safe = vec![f64::INFINITY; m];
    let mut d = Desired::zeros(n);
    // `H` is linear in the parameters: `∂H/∂a_j` is `H` of the robot whose only parameter is `a_j = 1`.
    let mut unit = robot.clone();
    for k in 0..SAFETY_SAMPLES {
        trajectory.eval(horizon * k as f64 / SAFETY_SAMPLES as f64, &mut d);
        let h = crba(robot, &d.q);
        for (j, safe) in safe.iter_mut().enumerate() {
            for (l, link) in unit.links.iter_mut().enumerate() {
                for (i, a) in link.inertia.0.iter_mut().enumerate() {
                    *a = if PARAMS_PER_LINK * l + i == j { 1.0 } else { 0.0 };
                }
            }
            let hj = crba(&unit, &d.q);
            for i in 0..n {
                let c = hj[(i, i)].abs();
                if c > 0.0 {
                    *safe = safe.min(h[(i, i)] / (2.0 * t_lambda * c));
                }
            }
        }
    }
    safe
}

/// `w_j = mean Y_jᵀ K_d⁻¹ Y_j` over `SAMPLES` points of the first `horizon` seconds of the
/// desired trajectory.
fn regressor_weights(robot: &Robot, trajectory: &Trajectory, horizon: f64, kd: &[f64]) -> Vec<f64> {
    let n = robot.dof();
    let mut weights = vec![0.0; PARAMS_PER_LINK * n];
    let mut d = Desired::zeros(n);
    for k in 0..SAMPLES {
        trajectory.eval(horizon * k as f64 / SAMPLES as f64, &mut d);
        let y = regressor(robot, &d.q, &d.qd, &d.qd, &d.qdd).matrix(robot);
        for (j, w) in weights.iter_mut().enumerate() {
            *w += (0..n).map(|i| y[(i, j)] * y[(i, j)] / kd[i]).sum::<f64>() / SAMPLES as f64;
        }
    }
    weights
}
