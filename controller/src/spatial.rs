//! Featherstone spatial algebra on nalgebra, vectors ordered `[angular; linear]`.
//!
//! Owns the operators of "Rigid Body Dynamics Algorithms" ch. 2 (`crm`, `crf`, Plücker
//! transforms) and the link transform `X_k = X_k^{k−1}(q_k)` (DH, or URDF's joint motion after
//! its fixed origin). No dynamics here.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::model::{Dh, Geometry, JointType, Link};

/// A spatial motion or force vector `[angular; linear]`.
pub type SVec = Vector6<f64>;
/// A 6×6 spatial matrix (Plücker transform, inertia, cross-product operator).
pub type SMat = Matrix6<f64>;

/// The 3×3 skew matrix `r×` with `(r×) u = r × u`.
pub fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Motion cross-product operator: `crm(v) m = v × m`.
pub fn crm(v: &SVec) -> SMat {
    let w = skew(&v.fixed_rows::<3>(0).into_owned());
    let u = skew(&v.fixed_rows::<3>(3).into_owned());
    let mut x = SMat::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&u);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    x
}

/// Force cross-product operator: `crf(v) f = v ×* f`, `crf = −crmᵀ`.
pub fn crf(v: &SVec) -> SMat {
    -crm(v).transpose()
}

/// Plücker transform of motion vectors from frame A to frame B, where B's axes have
/// rotation `r` (columns: B's axes in A coordinates) and origin `p` (in A coordinates):
/// `X = [E 0; −E p× E]` with `E = rᵀ`.
pub fn plucker(r: &Matrix3<f64>, p: &Vector3<f64>) -> SMat {
    let e = r.transpose();
    let mut x = SMat::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&e);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-e * skew(p)));
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
    x
}

/// `(sin x, cos x)` of a joint angle with one shared range reduction, in plain arithmetic: the
/// bits of the one-state kernels' plain build and its tasks ([`crate::trig::sin_cos_table`],
/// within an ulp), which the equations listing and the generator's checks use too.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    crate::trig::sin_cos_table(x)
}

/// `(sin x, cos x)` for a constant angle, exact (0, ±1) at multiples of π/2, so that DH
/// twists such as α = π/2 give exact zeros rather than 6e-17.
pub fn exact_sin_cos(x: f64) -> (f64, f64) {
    let quarter = x / std::f64::consts::FRAC_PI_2;
    let k = quarter.round();
    if (quarter - k).abs() < 1e-13 {
        match (k as i64).rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        x.sin_cos()
    }
}

fn rot_x(s: f64, c: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_z(s: f64, c: f64) -> Matrix3<f64> {
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The rotation of a frame about the unit `axis` by the angle with sine `s` and cosine `c`
/// (Rodrigues, columns: the turned frame's axes): `R_ij = a_i a_j + (δ_ij − a_i a_j) c − ε_ijk a_k s`. Written this way, a coordinate axis gives
/// exact zeros and ones (`a_i a_j` is 0 or 1), which the symbolic tracer folds.
pub fn axis_rotation(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| {
        let aa = axis[i] * axis[j];
        let delta = if i == j { 1.0 } else { 0.0 };
        let cross = match (i, j) {
            (0, 1) => -axis[2],
            (1, 0) => axis[2],
            (0, 2) => axis[1],
            (2, 0) => -axis[1],
            (1, 2) => -axis[0],
            (2, 1) => axis[0],
            _ => 0.0,
        };
        aa + (delta - aa) * c + cross * s
    })
}

/// The link transform `X_k = X_k^{k−1}(q_k)`: maps motion vectors from frame `k−1` to frame `k`.
/// Standard DH: frame k is `Rz(θ)·Tz(d)·Tx(a)·Rx(α)` from frame k−1; modified (Craig):
/// `Rx(α)·Tx(a)·Rz(θ)·Tz(d)`; the joint variable adds to θ (revolute) or d (prismatic). A URDF
/// joint: `X_J(q, axis) · X_origin` (rotation about, or translation along, the axis after the
/// fixed origin).
pub fn link_transform(link: &Link, q: f64) -> SMat {
    match &link.geometry {
        Geometry::StandardDh(dh) => dh_transform(true, link.joint, dh, q),
        Geometry::ModifiedDh(dh) => dh_transform(false, link.joint, dh, q),
        Geometry::Joint { origin, axis } => {
            let joint = match link.joint {
                JointType::Revolute => {
                    let (s, c) = q.sin_cos();
                    plucker(&axis_rotation(axis, s, c), &Vector3::zeros())
                }
                JointType::Prismatic => plucker(&Matrix3::identity(), &(axis * q)),
            };
            joint * plucker(&origin.rotation, &origin.xyz)
        }
    }
}

fn dh_transform(standard: bool, joint: JointType, dh: &Dh, q: f64) -> SMat {
    let (theta, d) = match joint {
        JointType::Revolute => (dh.theta + q, dh.d),
        JointType::Prismatic => (dh.theta, dh.d + q),
    };
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = exact_sin_cos(dh.alpha);
    let (r, p) = if standard {
        (rot_z(st, ct) * rot_x(sa, ca), Vector3::new(dh.a * ct, dh.a * st, d))
    } else {
        (rot_x(sa, ca) * rot_z(st, ct), Vector3::new(dh.a, -sa * d, ca * d))
    };
    plucker(&r, &p)
}

/// The joint axis `d` as a motion vector: `[0 0 1 0 0 0]` (revolute) or `[0 0 0 0 0 1]`
/// (prismatic) for DH links, expressed in frame `k−1` for standard DH and in frame `k` for
/// modified DH (see [`Link::axis_in_parent`]); `[a; 0]` or `[0; a]` in frame `k` for a URDF joint
/// with unit axis `a`.
pub fn joint_axis(link: &Link) -> SVec {
    let a = match &link.geometry {
        Geometry::Joint { axis, .. } => *axis,
        _ => Vector3::z(),
    };
    match link.joint {
        JointType::Revolute => SVec::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
        JointType::Prismatic => SVec::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
    }
}
