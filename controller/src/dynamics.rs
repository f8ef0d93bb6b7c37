//! Rigid-body dynamics of a serial arm, the plain way (Featherstone's `ID`, `HandC`, `FDab`).
//!
//! These are the oracle's textbook algorithms, written with full 6×6 products and per-link
//! loops. The motion subspace of joint `k` in frame `k` is `S_k = X_k d` for standard DH
//! (the axis `d` lives in frame `k−1`) and `S_k = d` for modified DH and URDF joints.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::model::Robot;
use crate::spatial::{SMat, SVec, crf, crm, joint_axis, link_transform};

/// Per-link kinematic constants at one configuration: `X_k` and `S_k` (in frame `k`).
struct Chain {
    x: Vec<SMat>,
    s: Vec<SVec>,
}

impl Chain {
    fn new(robot: &Robot, q: &[f64]) -> Chain {
        let (x, s) = robot
            .links
            .iter()
            .zip(q)
            .map(|(link, &qk)| {
                let x = link_transform(link, qk);
                let d = joint_axis(link);
                let s = if link.axis_in_parent() { x * d } else { d };
                (x, s)
            })
            .unzip();
        Chain { x, s }
    }
}

/// The spatial acceleration of the base that stands in for gravity: `a_0 = −g = [0; −g]`.
pub fn base_acceleration(gravity: &Vector3<f64>) -> SVec {
    SVec::new(0.0, 0.0, 0.0, -gravity.x, -gravity.y, -gravity.z)
}

fn check_len(robot: &Robot, v: &[f64], what: &str) {
    assert_eq!(
        v.len(),
        robot.dof(),
        "{what} has {} entries, robot `{}` has {} joints",
        v.len(),
        robot.name,
        robot.dof()
    );
}

/// Inverse dynamics by the recursive Newton–Euler algorithm: `τ(q, q̇, q̈)`, gravity included.
pub fn rnea(robot: &Robot, q: &[f64], qd: &[f64], qdd: &[f64]) -> DVector<f64> {
    rnea_with_gravity(robot, q, qd, qdd, &robot.gravity)
}

/// [`rnea`] with an explicit gravity vector (zero gives the velocity and inertia terms only).
pub fn rnea_with_gravity(robot: &Robot, q: &[f64], qd: &[f64], qdd: &[f64], gravity: &Vector3<f64>) -> DVector<f64> {
    check_len(robot, q, "q");
    check_len(robot, qd, "qd");
    check_len(robot, qdd, "qdd");
    let n = robot.dof();
    let chain = Chain::new(robot, q);
    let mut f = vec![SVec::zeros(); n];
    let (mut v, mut a) = (SVec::zeros(), base_acceleration(gravity));
    for k in 0..n {
        let (x, s) = (&chain.x[k], &chain.s[k]);
        v = x * v + s * qd[k];
        a = x * a + s * qdd[k] + crm(&v) * s * qd[k];
        let i = robot.links[k].inertia.spatial();
        f[k] = i * a + crf(&v) * i * v;
    }
    let mut tau = DVector::zeros(n);
    for k in (0..n).rev() {
        tau[k] = chain.s[k].dot(&f[k]);
        if k > 0 {
            let fk = chain.x[k].transpose() * f[k];
            f[k - 1] += fk;
        }
    }
    tau
}

/// Gravity torque `g(q)`: the torque that holds the arm still.
pub fn gravity_torque(robot: &Robot, q: &[f64]) -> DVector<f64> {
    let zero = vec![0.0; robot.dof()];
    rnea(robot, q, &zero, &zero)
}

/// Joint-space inertia matrix `H(q)` by the composite-rigid-body algorithm.
pub fn crba(robot: &Robot, q: &[f64]) -> DMatrix<f64> {
    check_len(robot, q, "q");
    let n = robot.dof();
    let chain = Chain::new(robot, q);
    let mut ic: Vec<SMat> = robot.links.iter().map(|l| l.inertia.spatial()).collect();
    for k in (1..n).rev() {
        let child = chain.x[k].transpose() * ic[k] * chain.x[k];
        ic[k - 1] += child;
    }
    let mut h = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut f = ic[k] * chain.s[k];
        h[(k, k)] = chain.s[k].dot(&f);
        for j in (0..k).rev() {
            f = chain.x[j + 1].transpose() * f;
            h[(k, j)] = chain.s[j].dot(&f);
            h[(j, k)] = h[(k, j)];
        }
    }
    h
}

/// Forward dynamics by the articulated-body algorithm: `q̈(q, q̇, τ)`.
pub fn aba(robot: &Robot, q: &[f64], qd: &[f64], tau: &[f64]) -> DVector<f64> {
    check_len(robot, q, "q");
    check_len(robot, qd, "qd");
    check_len(robot, tau, "tau");
    let n = robot.dof();
    let chain = Chain::new(robot, q);
    let mut c = vec![SVec::zeros(); n];
    let mut ia: Vec<SMat> = Vec::with_capacity(n);
    let mut pa: Vec<SVec> = Vec::with_capacity(n);
    let mut v = SVec::zeros();
    for k in 0..n {
        let (x, s) = (&chain.x[k], &chain.s[k]);
        v = x * v + s * qd[k];
        c[k] = crm(&v) * s * qd[k];
        let i = robot.links[k].inertia.spatial();
        pa.push(crf(&v) * i * v);
        ia.push(i);
    }
    let mut u_vec = vec![SVec::zeros(); n];
    let mut d = vec![0.0; n];
    let mut u = vec![0.0; n];
    for k in (0..n).rev() {
        let s = &chain.s[k];
        u_vec[k] = ia[k] * s;
        d[k] = s.dot(&u_vec[k]);
        u[k] = tau[k] - s.dot(&pa[k]);
        if k > 0 {
            let ia_k = ia[k] - u_vec[k] * u_vec[k].transpose() / d[k];
            let pa_k = pa[k] + ia_k * c[k] + u_vec[k] * (u[k] / d[k]);
            let x = &chain.x[k];
            ia[k - 1] += x.transpose() * ia_k * x;
            pa[k - 1] += x.transpose() * pa_k;
        }
    }
    let mut qdd = DVector::zeros(n);
    let mut a = base_acceleration(&robot.gravity);
    for k in 0..n {
        a = chain.x[k] * a + c[k];
        qdd[k] = (u[k] - u_vec[k].dot(&a)) / d[k];
        a += chain.s[k] * qdd[k];
    }
    qdd
}
