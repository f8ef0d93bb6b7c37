//! The recursive Slotine–Li adaptive law (Niemeyer–Slotine form), the naive numeric way.
//!
//! This is the oracle for the generated kernels: full 6×6 products and per-link loops, written
//! line by line as in DEVELOPERS.md. It also fixes the flat input/output [`Layout`] that the
//! generated kernels, the task graphs and the executor share.
//!
//! - reference motion: `q̇_r = q̇_d − Λ(q − q_d)`, `q̈_r = q̈_d − Λ(q̇ − q̇_d)`, `s = q̇ − q̇_r`
//! - upward: `v_k = X_k(v_{k−1} + d q̇_k)`, `w_k = X_k(w_{k−1} + d q̇_r,k)`,
//!   `w'_k = X_k(w'_{k−1} + d q̈_r,k + v_{k−1} × d q̇_r,k)`, `e_k = v_k − w_k`
//! - regressor columns: `f_k^i = R_i w'_k + ½[v_k ×* (R_i w_k) + w_k ×* (R_i v_k) + R_i (w_k × v_k)]`
//! - downward: `F_k = X_{k+1}ᵀ F_{k+1} + Σ_i f_k^i â_k^i`, `τ_k = dᵀ(X_kᵀ F_k) − K_d,k s_k`
//! - adaptation: `ȧ_k^i = −P_k^i e_kᵀ f_k^i`
//!
//! For modified DH and URDF joints the axis `d` lives in frame `k`, and the same law reads
//! `v_k = X_k v_{k−1} + d q̇_k`, `w'_k = X_k w'_{k−1} + d q̈_r,k + v_k × d q̇_r,k`, `τ_k = dᵀ F_k − K_d,k s_k`.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use crate::dynamics::base_acceleration;
use crate::inertia::{PARAMS_PER_LINK, basis};
use crate::model::Robot;
use crate::spatial::{SMat, SVec, crf, crm, joint_axis, link_transform};

/// Where each quantity sits in the flat input and output arrays of an `n`-joint law.
///
/// Input: `q, q̇, q_d, q̇_d, q̈_d, Λ, K_d` (n each), then `P` and `â` (10·n each, link-major).
/// Output: `τ` (n), then `ȧ` (10·n).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of joints.
    pub n: usize,
}

/// One named block of the flat input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputBlock {
    /// Measured joint positions `q`.
    Q,
    /// Measured joint velocities `q̇`.
    Qd,
    /// Desired positions `q_d`.
    QDes,
    /// Desired velocities `q̇_d`.
    QdDes,
    /// Desired accelerations `q̈_d`.
    QddDes,
    /// Diagonal of `Λ`.
    Lambda,
    /// Diagonal of `K_d`.
    Kd,
    /// Adaptation gains `P`, one per parameter.
    P,
    /// Parameter estimates `â`.
    AHat,
}

impl InputBlock {
    /// All blocks in layout order.
    pub const ALL: [InputBlock; 9] = [
        InputBlock::Q,
        InputBlock::Qd,
        InputBlock::QDes,
        InputBlock::QdDes,
        InputBlock::QddDes,
        InputBlock::Lambda,
        InputBlock::Kd,
        InputBlock::P,
        InputBlock::AHat,
    ];

    /// Short identifier used for generated names (`q`, `qd`, `q_d`, …, `a`).
    pub fn ident(self) -> &'static str {
        match self {
            InputBlock::Q => "q",
            InputBlock::Qd => "qd",
            InputBlock::QDes => "q_d",
            InputBlock::QdDes => "qd_d",
            InputBlock::QddDes => "qdd_d",
            InputBlock::Lambda => "lambda",
            InputBlock::Kd => "kd",
            InputBlock::P => "p",
            InputBlock::AHat => "a",
        }
    }

    /// Whether the block holds one entry per parameter (10·n) rather than per joint.
    pub fn per_param(self) -> bool {
        matches!(self, InputBlock::P | InputBlock::AHat)
    }
}

impl Layout {
    /// Length of a block.
    pub fn block_len(&self, b: InputBlock) -> usize {
        if b.per_param() { PARAMS_PER_LINK * self.n } else { self.n }
    }

    /// Index range of a block in the input.
    pub fn block(&self, b: InputBlock) -> Range<usize> {
        let start: usize = InputBlock::ALL.iter().take_while(|&&x| x != b).map(|&x| self.block_len(x)).sum();
        start..start + self.block_len(b)
    }

    /// Where the estimates `â` start in the input: `block(InputBlock::AHat).start`, without
    /// the walk over the blocks (it is the last one).
    #[inline]
    pub fn estimates_start(&self) -> usize {
        self.input_len() - PARAMS_PER_LINK * self.n
    }

    /// Index range of the gains `Λ`, `K_d` and the adaptation rates `P` in the input (they
    /// lie between the state and desired motion and the estimates).
    pub fn gains(&self) -> Range<usize> {
        self.block(InputBlock::Lambda).start..self.estimates_start()
    }

    /// Index range of link `k`'s estimates `â_k` (0-based `k`) in the input.
    pub fn link_estimates(&self, k: usize) -> Range<usize> {
        let start = self.estimates_start() + PARAMS_PER_LINK * k;
        start..start + PARAMS_PER_LINK
    }

    /// The link (0-based) whose estimate input `i` is, if it is one: the inverse of
    /// [`Layout::link_estimates`].
    pub fn estimate_link(&self, i: usize) -> Option<usize> {
        let start = self.estimates_start();
        (start..self.input_len()).contains(&i).then(|| (i - start) / PARAMS_PER_LINK)
    }

    /// Total input length, `27·n`.
    #[inline]
    pub fn input_len(&self) -> usize {
        InputBlock::ALL.iter().map(|&b| self.block_len(b)).sum()
    }

    /// Index range of `τ` in the output.
    pub fn tau(&self) -> Range<usize> {
        0..self.n
    }

    /// Index range of `ȧ` in the output.
    pub fn a_dot(&self) -> Range<usize> {
        self.n..self.n + PARAMS_PER_LINK * self.n
    }

    /// Index range of link `k`'s rates `ȧ_k` (0-based `k`) in the output.
    pub fn link_a_dot(&self, k: usize) -> Range<usize> {
        let start = self.n + PARAMS_PER_LINK * k;
        start..start + PARAMS_PER_LINK
    }

    /// Total output length, `11·n`.
    pub fn output_len(&self) -> usize {
        self.n + PARAMS_PER_LINK * self.n
    }
}

/// The flat input of one control cycle (see [`Layout`]), with named views.
#[derive(Clone, Debug, PartialEq)]
pub struct LawInput {
    layout: Layout,
    data: Vec<f64>,
}

/// The flat output of one control cycle: `τ` then `ȧ`.
#[derive(Clone, Debug, PartialEq)]
pub struct LawOutput {
    layout: Layout,
    data: Vec<f64>,
}

impl LawInput {
    /// All-zero input for an `n`-joint robot.
    pub fn zeros(n: usize) -> LawInput {
        let layout = Layout { n };
        LawInput { layout, data: vec![0.0; layout.input_len()] }
    }

    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// One block.
    pub fn get(&self, b: InputBlock) -> &[f64] {
        &self.data[self.layout.block(b)]
    }

    /// One block, writable.
    pub fn get_mut(&mut self, b: InputBlock) -> &mut [f64] {
        let r = self.layout.block(b);
        &mut self.data[r]
    }

    /// The whole flat array.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The whole flat array, writable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
}

impl LawOutput {
    /// All-zero output for an `n`-joint robot.
    pub fn zeros(n: usize) -> LawOutput {
        let layout = Layout { n };
        LawOutput { layout, data: vec![0.0; layout.output_len()] }
    }

    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Joint torques `τ`.
    pub fn tau(&self) -> &[f64] {
        &self.data[self.layout.tau()]
    }

    /// Parameter update rates `ȧ`.
    pub fn a_dot(&self) -> &[f64] {
        &self.data[self.layout.a_dot()]
    }

    /// The whole flat array.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The whole flat array, writable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
}

/// Reference motion `(q̇_r, q̈_r, s)` from the state, the desired trajectory and `Λ`.
pub fn reference_motion(input: &LawInput) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    use InputBlock::*;
    let (q, qd, lam) = (input.get(Q), input.get(Qd), input.get(Lambda));
    let (q_d, qd_d, qdd_d) = (input.get(QDes), input.get(QdDes), input.get(QddDes));
    let n = q.len();
    let qd_r: Vec<f64> = (0..n).map(|k| qd_d[k] - lam[k] * (q[k] - q_d[k])).collect();
    let qdd_r: Vec<f64> = (0..n).map(|k| qdd_d[k] - lam[k] * (qd[k] - qd_d[k])).collect();
    let s: Vec<f64> = (0..n).map(|k| qd[k] - qd_r[k]).collect();
    (qd_r, qdd_r, s)
}

/// Everything the upward pass and the regressor columns produce, per link.
#[derive(Clone, Debug)]
pub struct Regressor {
    /// Link transforms `X_k`.
    pub x: Vec<SMat>,
    /// Link velocities `v_k`.
    pub v: Vec<SVec>,
    /// Reference velocities `w_k`.
    pub w: Vec<SVec>,
    /// Reference accelerations `w'_k` (gravity included).
    pub wd: Vec<SVec>,
    /// Velocity errors `e_k = v_k − w_k`.
    pub e: Vec<SVec>,
    /// Regressor columns `f_k^i` (force in frame `k`), ten per link.
    pub f: Vec<[SVec; PARAMS_PER_LINK]>,
}

/// The upward pass and regressor columns for state `(q, q̇)` and reference motion `(q̇_r, q̈_r)`.
pub fn regressor(robot: &Robot, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64]) -> Regressor {
    let n = robot.dof();
    let mut r = Regressor { x: vec![], v: vec![], w: vec![], wd: vec![], e: vec![], f: vec![] };
    let (mut v, mut w, mut wd) = (SVec::zeros(), SVec::zeros(), base_acceleration(&robot.gravity));
    for k in 0..n {
        let link = &robot.links[k];
        let x = link_transform(link, q[k]);
        let d = joint_axis(link);
        if link.axis_in_parent() {
            let coriolis = crm(&v) * d * qd_r[k];
            v = x * (v + d * qd[k]);
            w = x * (w + d * qd_r[k]);
            wd = x * (wd + d * qdd_r[k] + coriolis);
        } else {
            v = x * v + d * qd[k];
            w = x * w + d * qd_r[k];
            wd = x * wd + d * qdd_r[k] + crm(&v) * d * qd_r[k];
        }
        let f = std::array::from_fn(|i| {
            let ri = basis(i);
            ri * wd + (crf(&v) * (ri * w) + crf(&w) * (ri * v) + ri * (crm(&w) * v)) * 0.5
        });
        r.x.push(x);
        r.v.push(v);
        r.w.push(w);
        r.wd.push(wd);
        r.e.push(v - w);
        r.f.push(f);
    }
    r
}

impl Regressor {
    /// The joint torque that a force `f` on link `k` (in frame `k`) produces at every joint
    /// `j ≤ k`, by moving it down the chain.
    fn joint_torques(&self, robot: &Robot, k: usize, f: &SVec) -> DVector<f64> {
        let mut tau = DVector::zeros(robot.dof());
        let mut f = *f;
        for j in (0..=k).rev() {
            let link = &robot.links[j];
            let d = joint_axis(link);
            let down = self.x[j].transpose() * f;
            tau[j] = if link.axis_in_parent() { d.dot(&down) } else { d.dot(&f) };
            f = down;
        }
        tau
    }

    /// The regressor matrix `Y` (n × 10n): column `(k, i)` holds the torques of `f_k^i`.
    pub fn matrix(&self, robot: &Robot) -> DMatrix<f64> {
        let n = robot.dof();
        let mut y = DMatrix::zeros(n, PARAMS_PER_LINK * n);
        for k in 0..n {
            for i in 0..PARAMS_PER_LINK {
                y.set_column(PARAMS_PER_LINK * k + i, &self.joint_torques(robot, k, &self.f[k][i]));
            }
        }
        y
    }
}

/// One cycle of the adaptive law: `τ = Y â − K_d s` by the downward recursion, and
/// `ȧ = −P Yᵀ s` by `ȧ_k^i = −P_k^i e_kᵀ f_k^i`.
pub fn slotine_li(robot: &Robot, input: &LawInput) -> LawOutput {
    use InputBlock::*;
    let n = robot.dof();
    assert_eq!(input.layout().n, n, "input is for {} joints, robot `{}` has {n}", input.layout().n, robot.name);
    let (qd_r, qdd_r, s) = reference_motion(input);
    let r = regressor(robot, input.get(Q), input.get(Qd), &qd_r, &qdd_r);
    let (a_hat, p, kd) = (input.get(AHat), input.get(P), input.get(Kd));
    let mut out = LawOutput::zeros(n);
    let mut big_f = SVec::zeros();
    for k in (0..n).rev() {
        if k + 1 < n {
            big_f = r.x[k + 1].transpose() * big_f;
        }
        for i in 0..PARAMS_PER_LINK {
            big_f += r.f[k][i] * a_hat[PARAMS_PER_LINK * k + i];
        }
        let link = &robot.links[k];
        let d = joint_axis(link);
        let tau_k = if link.axis_in_parent() { d.dot(&(r.x[k].transpose() * big_f)) } else { d.dot(&big_f) };
        out.data[k] = tau_k - kd[k] * s[k];
        for i in 0..PARAMS_PER_LINK {
            let j = PARAMS_PER_LINK * k + i;
            out.data[n + j] = -p[j] * r.e[k].dot(&r.f[k][i]);
        }
    }
    out
}

/// Anything that runs one cycle of the adaptive law on the flat [`Layout`]: the generated
/// kernels (`arcgen::robots::BuiltRobot`), the task-graph executor, and [`ReferenceLaw`].
pub trait LawKernel {
    /// Joints of the robot this kernel is for.
    fn dof(&self) -> usize;
    /// Computes `τ` and `ȧ` for `input` into `out` (both laid out for [`LawKernel::dof`] joints).
    fn run(&mut self, input: &LawInput, out: &mut LawOutput);

    /// One adaptive cycle: `ȧ` for `input`, then `update(ȧ, â)` changes the estimates (the
    /// input's `â` block, in place), then `τ` from the changed estimates, all into `out`. By
    /// default two runs with the update in between; the generated kernels do it in one pass
    /// (`ȧ` does not depend on `â`), with the same bits.
    fn run_updating(&mut self, input: &mut LawInput, out: &mut LawOutput, update: &mut EstimateUpdate<'_>) {
        self.run(input, out);
        update(out.a_dot(), input.get_mut(InputBlock::AHat));
        self.run(input, out);
    }
}

/// An update of the estimates from a cycle's rates: `update(ȧ, â)` changes `â` in place.
pub type EstimateUpdate<'a> = dyn FnMut(&[f64], &mut [f64]) + 'a;

/// Where a generated kernel's force sum `Σ f â` reads the estimates from, once the cycle's
/// `ȧ` is known: the input's own (`&[E; N]`), or [`Updating`] them first.
pub trait Estimates<E, const N: usize> {
    /// The estimates to use, given this cycle's `ȧ`.
    fn resolve(&mut self, a_dot: &[E]) -> &[E; N];
}

impl<E, const N: usize> Estimates<E, N> for &[E; N] {
    #[inline(always)]
    fn resolve(&mut self, _: &[E]) -> &[E; N] {
        self
    }
}

/// Estimates that `update(ȧ, â)` changes, in place, before the force sum reads them (what
/// [`LawKernel::run_updating`] hands a generated kernel).
pub struct Updating<'a, const N: usize> {
    /// The estimates `â`.
    pub estimates: &'a mut [f64; N],
    /// The update.
    pub update: &'a mut EstimateUpdate<'a>,
}

impl<const N: usize> Estimates<f64, N> for Updating<'_, N> {
    #[inline(always)]
    fn resolve(&mut self, a_dot: &[f64]) -> &[f64; N] {
        (self.update)(a_dot, self.estimates);
        self.estimates
    }
}

/// The numeric reference law as a [`LawKernel`] (slow; for checks and comparisons).
#[derive(Clone, Debug)]
pub struct ReferenceLaw(pub Robot);

impl LawKernel for ReferenceLaw {
    fn dof(&self) -> usize {
        self.0.dof()
    }
    fn run(&mut self, input: &LawInput, out: &mut LawOutput) {
        *out = slotine_li(&self.0, input);
    }
}

#[cfg(test)]
mod tests {
    use super::{InputBlock, Layout, PARAMS_PER_LINK};

    /// The per-link and gain ranges tile the blocks they come from.
    #[test]
    fn link_ranges_tile_their_blocks() {
        for n in 1..=12 {
            let layout = Layout { n };
            let gains =
                InputBlock::ALL.iter().filter(|b| matches!(b, InputBlock::Lambda | InputBlock::Kd | InputBlock::P));
            assert_eq!(layout.gains().len(), gains.map(|&b| layout.block_len(b)).sum::<usize>(), "{n} links");
            assert_eq!(layout.gains().start, layout.block(InputBlock::Lambda).start);
            assert_eq!(layout.gains().end, layout.block(InputBlock::AHat).start);
            let estimates: Vec<usize> = (0..n).flat_map(|k| layout.link_estimates(k)).collect();
            assert_eq!(estimates, layout.block(InputBlock::AHat).collect::<Vec<_>>(), "{n} links");
            let rates: Vec<usize> = (0..n).flat_map(|k| layout.link_a_dot(k)).collect();
            assert_eq!(rates, layout.a_dot().collect::<Vec<_>>(), "{n} links");
            assert!((0..n).all(|k| layout.link_a_dot(k).len() == PARAMS_PER_LINK));
            for i in 0..layout.input_len() {
                let link = (0..n).find(|&k| layout.link_estimates(k).contains(&i));
                assert_eq!(layout.estimate_link(i), link, "{n} links, input {i}");
            }
        }
    }
}
