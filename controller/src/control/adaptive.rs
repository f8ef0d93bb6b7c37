//! The adaptive controller: the Slotine–Li law run by any [`LawKernel`] (a generated module's
//! `Law`, or the reference law), owning its estimates `â`, integrating `ȧ = −P Yᵀ s` over the
//! time between cycles, and applying one of the standard robustness remedies against parameter
//! drift. This is the one controller type the CLI, the C API and the Python module all run.
//!
//! The integrator is the trapezoidal (Tustin) rule: at tick `k` the kernel gives `ȧ_k` from the
//! new measurement (`ȧ` does not depend on `â`), then `â_k = â_{k−1} + T/2 (ȧ_{k−1} + ȧ_k)` with
//! `T` the cycle's `dt`, and the torque uses `â_k` ([`LawKernel::run_updating`]: the generated
//! kernels compute it in the same pass, the update called between `ȧ` and the force sums;
//! other kernels run twice). The first cycle (and
//! the first after a rejected input or new estimates) only records `ȧ`. Explicit Euler, `â_k = â_{k−1} + T ȧ_{k−1}`,
//! lags the velocity it integrates by half a period; the energy this leaks into the Lyapunov
//! function is first order in `T` (with a payload, `V` visibly rises at the start of a run),
//! while the trapezoid's is second order.
//!
//! Remedies, as in Ioannou & Sun, *Robust Adaptive Control* (1996), ch. 8 (leakage,
//! projection, dead zone), and for manipulators Slotine & Li, *Applied Nonlinear Control*
//! (1991), ch. 8 (robustness of adaptive control) and §9.2 (adaptive robot control):
//!
//! - [`Remedy::Projection`]: after each update, each `â_j` is clipped to `[lower_j, upper_j]`
//!   (parameter projection). With a diagonal `P` a box projection is the projection in the `P⁻¹`
//!   metric, so it never increases `ãᵀP⁻¹ã` when the box holds the true parameters, and the
//!   Lyapunov argument still holds.
//! - [`Remedy::Sigma`]: `ȧ = −P Yᵀ s − σ (â − a₀)`, leakage towards the prior `a₀` (the fixed
//!   σ-modification of Ioannou & Kokotović, 1983, with the leakage `σΓ` taken as one rate `σ` in
//!   1/s for every parameter). It trades a bias towards `a₀` for boundedness.
//! - [`Remedy::DeadZone`]: no adaptation while `‖s‖ ≤ δ` (Peterson & Narendra, "Bounded error
//!   adaptive control", IEEE TAC 1982): the noise floor of `s` no longer feeds the estimates.

use crate::inertia::PARAMS_PER_LINK;
use crate::law::{InputBlock, LawInput, LawKernel};
use crate::simulate::Gains;

use super::{Controller, Desired, LawCycle, SetupError, StepError, check_len, s_norm};

/// The robustness modification of the adaptation law.
#[derive(Clone, Debug, PartialEq)]
pub enum Remedy {
    /// The plain law `ȧ = −P Yᵀ s`.
    None,
    /// Clip every estimate to its bounds after each update.
    Projection {
        /// Lower bound per parameter.
        lower: Vec<f64>,
        /// Upper bound per parameter.
        upper: Vec<f64>,
    },
    /// Leakage towards `anchor` at `rate` (1/s).
    Sigma {
        /// `σ` (1/s).
        rate: f64,
        /// The prior `a₀` the estimates leak towards.
        anchor: Vec<f64>,
    },
    /// Adapt only while `‖s‖ > width` (rad/s).
    DeadZone {
        /// `δ` (rad/s).
        width: f64,
    },
}

/// The estimates' update rule: the trapezoid with a [`Remedy`], applied to any run of
/// parameters. [`AdaptiveController`] applies it to every link at once, between the kernel's
/// `ȧ` and its force sums; an executor that keeps the estimates resident
/// ([`crate::executor::Executor::with_estimates`]) applies it to each link on the worker that
/// owns it, mid-cycle. Both call [`Adaptation::update`], so both give the same bits.
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptation {
    remedy: Remedy,
}

/// What one cycle's update needs besides each parameter's own values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tick {
    /// The time since the previous cycle, `T` (s).
    pub dt: f64,
    /// Whether the previous cycle's `ȧ` is valid, so that the trapezoid can step; otherwise
    /// the cycle only records `ȧ` (the first cycle, and the first after a rejected input or
    /// new estimates).
    pub integrate: bool,
    /// Whether to adapt at all (the dead zone's gate); otherwise `ȧ` counts as 0.
    pub adapt: bool,
}

impl Adaptation {
    /// The rule with `remedy` for `params` parameters (ten per link), its vectors and rates
    /// checked.
    pub fn new(remedy: Remedy, params: usize) -> Result<Adaptation, SetupError> {
        let n = params / PARAMS_PER_LINK;
        match &remedy {
            Remedy::None => {}
            Remedy::Projection { lower, upper } => {
                check_len(n, "lower", lower, params)?;
                check_len(n, "upper", upper, params)?;
                if let Some(j) = (0..params).find(|&j| lower[j] > upper[j]) {
                    let reason = format!("projection bounds [{}, {}] of parameter {j} are empty", lower[j], upper[j]);
                    return Err(SetupError::Remedy(reason));
                }
            }
            Remedy::Sigma { rate, anchor } => {
                check_len(n, "anchor", anchor, params)?;
                if !(rate.is_finite() && *rate >= 0.0) {
                    return Err(SetupError::Remedy(format!("σ = {rate} must be a finite rate ≥ 0")));
                }
            }
            Remedy::DeadZone { width } => {
                if !(width.is_finite() && *width >= 0.0) {
                    return Err(SetupError::Remedy(format!("dead-zone width {width} must be finite and ≥ 0")));
                }
            }
        }
        Ok(Adaptation { remedy })
    }

    /// Whether to adapt in a cycle whose sliding variable has norm `s_norm()` (the dead zone;
    /// `s_norm` is called only for a dead zone).
    #[inline]
    pub fn adapts(&self, s_norm: impl FnOnce() -> f64) -> bool {
        match self.remedy {
            Remedy::DeadZone { width } => s_norm() > width,
            _ => true,
        }
    }

    /// Updates parameters `first .. first + a.len()`: `a` holds their estimates (a slice of
    /// the serial controller's `â`, or a link's arena slots, see
    /// [`Updater`](crate::taskgraph::Updater)), `rate` the `ȧ` the previous cycle recorded
    /// (replaced by this cycle's, gated), `a_dot` this cycle's: `â ← â + T/2 (ȧ_prev + ȧ)`,
    /// with the remedy.
    #[inline(always)]
    pub fn update(&self, tick: Tick, first: usize, a: &mut [f64], rate: &mut [f64], a_dot: &[f64]) {
        let n = a.len();
        let (rate, a_dot) = (&mut rate[..n], &a_dot[..n]);
        // The gate is one branch per call, not one per parameter.
        if tick.adapt {
            self.apply(tick, first, a, rate, |j| a_dot[j]);
        } else {
            self.apply(tick, first, a, rate, |_| 0.0);
        }
    }

    /// [`Adaptation::update`] compiled for AVX2 where the CPU has it, for a caller not itself
    /// compiled so (the serial controller, on its whole `â`): four parameters an instruction
    /// instead of two. The same bits: the rule has no multiply-add to fuse, and Rust fuses none
    /// unasked.
    pub fn update_slices(&self, tick: Tick, first: usize, a: &mut [f64], rate: &mut [f64], a_dot: &[f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (just detected).
            return unsafe { self.update_avx2(tick, first, a, rate, a_dot) };
        }
        self.update(tick, first, a, rate, a_dot);
    }

    /// [`Adaptation::update`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn update_avx2(&self, tick: Tick, first: usize, a: &mut [f64], rate: &mut [f64], a_dot: &[f64]) {
        self.update(tick, first, a, rate, a_dot);
    }

    /// [`Adaptation::update`] with the gate applied: `gated(j)` is parameter `j`'s `ȧ` or 0.
    #[inline(always)]
    fn apply(&self, tick: Tick, first: usize, a: &mut [f64], rate: &mut [f64], gated: impl Fn(usize) -> f64) {
        let (period, half) = (tick.dt, 0.5 * tick.dt);
        let n = a.len();
        if tick.integrate {
            match &self.remedy {
                Remedy::None | Remedy::DeadZone { .. } => {
                    for (j, &r) in rate.iter().enumerate() {
                        a[j] += half * (r + gated(j));
                    }
                }
                Remedy::Projection { lower, upper } => {
                    let (lower, upper) = (&lower[first..first + n], &upper[first..first + n]);
                    for j in 0..n {
                        // `f64::clamp` without its per-call check of the bounds (checked once,
                        // in `new`): the same value, NaN included.
                        let x = a[j] + half * (rate[j] + gated(j));
                        a[j] = if x < lower[j] {
                            lower[j]
                        } else if x > upper[j] {
                            upper[j]
                        } else {
                            x
                        };
                    }
                }
                Remedy::Sigma { rate: sigma, anchor } => {
                    let anchor = &anchor[first..first + n];
                    for j in 0..n {
                        let x = a[j];
                        a[j] = x + (half * (rate[j] + gated(j)) - period * sigma * (x - anchor[j]));
                    }
                }
            }
        }
        for (j, r) in rate.iter_mut().enumerate() {
            *r = gated(j);
        }
    }
}

/// The Slotine–Li adaptive controller `τ = Y â − K_d s`, `ȧ = −P Yᵀ s` (plus a [`Remedy`]).
///
/// ```
/// use arcgen_controller::control::{AdaptiveController, Controller, Desired, Remedy};
/// use arcgen_controller::law::ReferenceLaw;
/// use arcgen_controller::model::Robot;
/// use arcgen_controller::simulate::Gains;
///
/// let robot = Robot::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/planar2.toml")).unwrap();
/// let gains = Gains { lambda: vec![10.0; 2], kd: vec![20.0; 2], p: vec![0.1; 20], ..Gains::default() };
/// let mut c = AdaptiveController::new(ReferenceLaw(robot.clone()), &gains, &robot.params(), Remedy::None).unwrap();
/// let desired = Desired { q: vec![0.1, 0.2], qd: vec![0.0; 2], qdd: vec![0.0; 2] };
/// let tau = c.step(&[0.0, 0.0], &[0.0, 0.0], &desired, 1e-3).unwrap();
/// assert_eq!(tau.len(), 2);
/// assert!(c.step(&[f64::NAN, 0.0], &[0.0; 2], &desired, 1e-3).is_err()); // safe torque, â unchanged
/// ```
#[derive(Clone, Debug)]
pub struct AdaptiveController<K> {
    cycle: LawCycle<K>,
    tau: Vec<f64>,
    rule: Adaptation,
    /// The (remedy-gated) `ȧ` of the last accepted cycle, valid when `has_rate`.
    rate: Vec<f64>,
    has_rate: bool,
}

impl<K: LawKernel> AdaptiveController<K> {
    /// A controller running `kernel` with `gains` (`Λ`, `K_d`, `P`), initial estimates
    /// `estimates` (ten per link, [`crate::inertia::PARAM_NAMES`] order) and `remedy`.
    pub fn new(
        kernel: K,
        gains: &Gains,
        estimates: &[f64],
        remedy: Remedy,
    ) -> Result<AdaptiveController<K>, SetupError> {
        let cycle = LawCycle::new(kernel, gains, &gains.p, estimates)?;
        let rule = Adaptation::new(remedy, estimates.len())?;
        let (n, m) = (cycle.dof(), estimates.len());
        Ok(AdaptiveController { cycle, tau: vec![0.0; n], rule, rate: vec![0.0; m], has_rate: false })
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.cycle.dof()
    }

    /// The current estimates `â`.
    pub fn estimates(&self) -> &[f64] {
        self.cycle.input().get(InputBlock::AHat)
    }

    /// `Λ`, one per joint.
    pub fn lambda(&self) -> &[f64] {
        self.cycle.input().get(InputBlock::Lambda)
    }

    /// `K_d`, one per joint.
    pub fn kd(&self) -> &[f64] {
        self.cycle.input().get(InputBlock::Kd)
    }

    /// The adaptation gains `P`, one per parameter.
    pub fn p(&self) -> &[f64] {
        self.cycle.input().get(InputBlock::P)
    }

    /// Replaces the estimates (ten per link); the integration restarts at the next cycle.
    pub fn set_estimates(&mut self, estimates: &[f64]) -> Result<(), SetupError> {
        let n = self.dof();
        check_len(n, "estimates", estimates, 10 * n)?;
        self.cycle.estimates_mut().copy_from_slice(estimates);
        self.has_rate = false;
        Ok(())
    }

    /// Replaces `Λ` and `K_d` (one per joint) and the adaptation gains `P` (one per parameter).
    pub fn set_gains(&mut self, lambda: &[f64], kd: &[f64], p: &[f64]) -> Result<(), SetupError> {
        let n = self.dof();
        check_len(n, "lambda", lambda, n)?;
        check_len(n, "kd", kd, n)?;
        check_len(n, "p", p, 10 * n)?;
        if let Some(j) = p.iter().position(|x| *x < 0.0) {
            return Err(SetupError::Negative { what: "p", index: j, value: p[j] });
        }
        self.cycle.set_gains(lambda, kd, p);
        Ok(())
    }

    /// The law input of the last cycle: state, desired motion, gains, and the estimates `â_k`
    /// that cycle's torque used.
    pub fn input(&self) -> &LawInput {
        self.cycle.input()
    }
}

impl<K: LawKernel> Controller for AdaptiveController<K> {
    /// `ȧ_k` from the measurement, `â_k = â_{k−1} + dt/2 (ȧ_{k−1} + ȧ_k)` (with the remedy), then
    /// `τ = Y(q, q̇, q̇_r, q̈_r) â_k − K_d s`. On invalid input (a wrong length, NaN or ±inf, a
    /// `dt` that is not positive and finite): gravity hold with the current `â`, which is left
    /// bit-for-bit unchanged (the next accepted cycle restarts the integration).
    fn step(&mut self, q: &[f64], qd: &[f64], desired: &Desired, dt: f64) -> Result<&[f64], StepError> {
        if let Err(e) = self.cycle.load(q, qd, desired, dt) {
            self.has_rate = false;
            self.cycle.safe_torque(&mut self.tau);
            return Err(e);
        }
        let adapt = self.rule.adapts(|| s_norm(self.cycle.input()));
        let tick = Tick { dt, integrate: self.has_rate, adapt };
        let (rule, rate) = (&self.rule, &mut self.rate);
        self.cycle.run_updating(&mut |a_dot, a| rule.update_slices(tick, 0, a, rate, a_dot));
        self.has_rate = true;
        self.tau.copy_from_slice(self.cycle.output().tau());
        Ok(&self.tau)
    }

    fn tau(&self) -> &[f64] {
        &self.tau
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicU64;

    use rand::RngExt;

    use super::{Adaptation, Remedy, Tick};
    use crate::inertia::PARAMS_PER_LINK;
    use crate::sample;
    use crate::taskgraph::{TaskArena, Updater, load};

    /// The rule as its documentation writes it, one parameter at a time.
    fn by_hand(remedy: &Remedy, tick: Tick, j: usize, a: f64, rate: f64, a_dot: f64) -> (f64, f64) {
        let g = if tick.adapt { a_dot } else { 0.0 };
        if !tick.integrate {
            return (a, g);
        }
        let half = 0.5 * tick.dt;
        let next = match remedy {
            Remedy::None | Remedy::DeadZone { .. } => a + half * (rate + g),
            Remedy::Projection { lower, upper } => (a + half * (rate + g)).clamp(lower[j], upper[j]),
            Remedy::Sigma { rate: sigma, anchor } => a + (half * (rate + g) - tick.dt * sigma * (a - anchor[j])),
        };
        (next, g)
    }

    /// The update, on a slice, on an executor's arena slots (a link at a time, as a host task
    /// runs it) and through the AVX2 dispatch, gives the documented rule's bits for every remedy and tick, NaN
    /// included (the projection keeps it, as `f64::clamp` does).
    #[test]
    fn update_is_the_documented_rule_on_slices_arena_slots_and_in_avx2() {
        let mut r = sample::rng(7);
        let (links, params) = (3, 3 * PARAMS_PER_LINK);
        let lower: Vec<f64> = (0..params).map(|_| r.random_range(-1.0..0.0)).collect();
        let upper: Vec<f64> = lower.iter().map(|l| l + r.random_range(0.0..2.0)).collect();
        let anchor: Vec<f64> = (0..params).map(|_| r.random_range(-1.0..1.0)).collect();
        let remedies = [
            Remedy::None,
            Remedy::Projection { lower, upper },
            Remedy::Sigma { rate: 3.0, anchor },
            Remedy::DeadZone { width: 0.5 },
        ];
        for remedy in &remedies {
            let rule = Adaptation::new(remedy.clone(), params).unwrap();
            for (integrate, adapt) in [(true, true), (true, false), (false, true), (false, false)] {
                let tick = Tick { dt: r.random_range(1e-4..1e-2), integrate, adapt };
                let mut a: Vec<f64> = (0..params).map(|_| r.random_range(-2.0..2.0)).collect();
                let mut rate: Vec<f64> = (0..params).map(|_| r.random_range(-50.0..50.0)).collect();
                let mut a_dot: Vec<f64> = (0..params).map(|_| r.random_range(-50.0..50.0)).collect();
                a_dot[4] = f64::NAN;
                let want: Vec<(f64, f64)> =
                    (0..params).map(|j| by_hand(remedy, tick, j, a[j], rate[j], a_dot[j])).collect();
                let mut arena: Vec<AtomicU64> = a.iter().map(|x| AtomicU64::new(x.to_bits())).collect();
                let mut arena_rate = rate.clone();
                let mut updater = Updater::new(&rule, tick, &mut arena_rate);
                let slots = TaskArena::exclusive(&mut arena).sized::<{ 3 * PARAMS_PER_LINK }>().unwrap();
                for k in 0..links {
                    let link = &a_dot[PARAMS_PER_LINK * k..PARAMS_PER_LINK * (k + 1)];
                    updater.update(slots, PARAMS_PER_LINK * k, k, link.try_into().unwrap());
                }
                let (mut a_avx, mut rate_avx) = (a.clone(), rate.clone());
                rule.update_slices(tick, 0, &mut a_avx, &mut rate_avx, &a_dot);
                rule.update(tick, 0, &mut a[..], &mut rate, &a_dot);
                for (j, &(a_want, rate_want)) in want.iter().enumerate() {
                    let case = format!("{remedy:?}, integrate {integrate}, adapt {adapt}, parameter {j}");
                    assert_eq!(a[j].to_bits(), a_want.to_bits(), "slice â, {case}");
                    assert_eq!(rate[j].to_bits(), rate_want.to_bits(), "slice rate, {case}");
                    assert_eq!(load(&arena[j]).to_bits(), a_want.to_bits(), "arena â, {case}");
                    assert_eq!(arena_rate[j].to_bits(), rate_want.to_bits(), "arena rate, {case}");
                    assert_eq!(a_avx[j].to_bits(), a_want.to_bits(), "dispatched â, {case}");
                    assert_eq!(rate_avx[j].to_bits(), rate_want.to_bits(), "dispatched rate, {case}");
                }
            }
        }
    }

    /// `‖s‖` is computed only for a dead zone, which gates on it.
    #[test]
    fn only_a_dead_zone_asks_for_the_sliding_norm() {
        for remedy in [Remedy::None, Remedy::Sigma { rate: 1.0, anchor: vec![0.0; 10] }] {
            let rule = Adaptation::new(remedy, 10).unwrap();
            assert!(rule.adapts(|| panic!("‖s‖ asked for without a dead zone")));
        }
        let rule = Adaptation::new(Remedy::DeadZone { width: 0.5 }, 10).unwrap();
        assert!(!rule.adapts(|| 0.5));
        assert!(rule.adapts(|| 0.75));
    }
}
