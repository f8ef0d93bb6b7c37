//! Spatial algebra over any [`Scalar`], written densely on purpose.
//!
//! Every 6×6 product is the full 36-multiply product: over [`crate::expr::Sym`] the zero
//! entries of the sparse transforms, cross-product operators and `R_i` fold away, which is how
//! the generated kernel loses the sparse products; over [`crate::scalar::Counted`] the same
//! code measures the naive dense formulation. Mirrors `arcgen_controller::spatial`.

use arcgen_controller::inertia::basis as numeric_basis;
use arcgen_controller::model::{Geometry, JointType, Link, Placement};

use crate::scalar::Scalar;

/// A spatial vector `[angular; linear]`.
pub type V6<S> = [S; 6];
/// A 6×6 matrix, row-major.
pub type M6<S> = [[S; 6]; 6];
type M3<S> = [[S; 3]; 3];

/// `m v` (dense).
pub fn mat_vec<S: Scalar>(m: &M6<S>, v: &V6<S>) -> V6<S> {
    std::array::from_fn(|i| (1..6).fold(m[i][0] * v[0], |acc, j| acc + m[i][j] * v[j]))
}

/// `mᵀ v` (dense).
pub fn mat_t_vec<S: Scalar>(m: &M6<S>, v: &V6<S>) -> V6<S> {
    std::array::from_fn(|i| (1..6).fold(m[0][i] * v[0], |acc, j| acc + m[j][i] * v[j]))
}

/// `a + b`.
pub fn add<S: Scalar>(a: &V6<S>, b: &V6<S>) -> V6<S> {
    std::array::from_fn(|i| a[i] + b[i])
}

/// `a − b`.
pub fn sub<S: Scalar>(a: &V6<S>, b: &V6<S>) -> V6<S> {
    std::array::from_fn(|i| a[i] - b[i])
}

/// `v · s`.
pub fn scale<S: Scalar>(v: &V6<S>, s: S) -> V6<S> {
    std::array::from_fn(|i| v[i] * s)
}

/// `aᵀ b`.
pub fn dot<S: Scalar>(a: &V6<S>, b: &V6<S>) -> S {
    (1..6).fold(a[0] * b[0], |acc, i| acc + a[i] * b[i])
}

fn skew<S: Scalar>(r: &[S; 3]) -> M3<S> {
    let z = S::zero();
    [[z, -r[2], r[1]], [r[2], z, -r[0]], [-r[1], r[0], z]]
}

/// Motion cross-product operator `crm(v)`: `crm(v) m = v × m`.
pub fn crm<S: Scalar>(v: &V6<S>) -> M6<S> {
    let w = skew(&[v[0], v[1], v[2]]);
    let u = skew(&[v[3], v[4], v[5]]);
    std::array::from_fn(|r| {
        std::array::from_fn(|c| match (r < 3, c < 3) {
            (true, true) => w[r][c],
            (true, false) => S::zero(),
            (false, true) => u[r - 3][c],
            (false, false) => w[r - 3][c - 3],
        })
    })
}

/// Force cross-product operator `crf(v) = −crm(v)ᵀ`.
pub fn crf<S: Scalar>(v: &V6<S>) -> M6<S> {
    let m = crm(v);
    std::array::from_fn(|r| std::array::from_fn(|c| -m[c][r]))
}

/// The joint axis `d` as a constant spatial vector (as `arcgen_controller::spatial::joint_axis`).
pub fn joint_axis<S: Scalar>(link: &Link) -> V6<S> {
    let d = arcgen_controller::spatial::joint_axis(link);
    std::array::from_fn(|i| S::constant(d[i]))
}

/// `R_i` as a constant 6×6 matrix.
pub fn basis<S: Scalar>(i: usize) -> M6<S> {
    let b = numeric_basis(i);
    std::array::from_fn(|r| std::array::from_fn(|c| S::constant(b[(r, c)])))
}

fn mat3<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    std::array::from_fn(|r| std::array::from_fn(|c| a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c]))
}

/// The link transform `X_k^{k−1}(q)`, as in `arcgen_controller::spatial::link_transform`:
/// `X = [E 0; −E p× E]` with `E = Rᵀ`, from the rotation `R` and origin `p` of frame `k` in frame
/// `k−1` (DH: the DH rotation and origin; URDF: `R = R_origin · R_J(q)`, `p = p_origin`, or
/// `p = p_origin + R_origin a q` for a prismatic joint).
pub fn link_transform<S: Scalar>(link: &Link, q: S) -> M6<S> {
    let (r, p) = match &link.geometry {
        Geometry::StandardDh(_) | Geometry::ModifiedDh(_) => dh_frame(link, q),
        Geometry::Joint { origin, axis } => joint_frame(link.joint, origin, &[axis.x, axis.y, axis.z], q),
    };
    let e: M3<S> = std::array::from_fn(|i| std::array::from_fn(|j| r[j][i]));
    let lower = mat3(&e, &skew(&p));
    std::array::from_fn(|row| {
        std::array::from_fn(|c| match (row < 3, c < 3) {
            (true, true) => e[row][c],
            (true, false) => S::zero(),
            (false, true) => -lower[row - 3][c],
            (false, false) => e[row - 3][c - 3],
        })
    })
}

/// Rotation and origin of a DH link's frame in the previous one.
fn dh_frame<S: Scalar>(link: &Link, q: S) -> (M3<S>, [S; 3]) {
    let (dh, standard) = match &link.geometry {
        Geometry::StandardDh(dh) => (dh, true),
        Geometry::ModifiedDh(dh) => (dh, false),
        Geometry::Joint { .. } => unreachable!("dh_frame of a URDF joint"),
    };
    let (st, ct, d) = match link.joint {
        JointType::Revolute => {
            let theta = q + S::constant(dh.theta);
            (theta.sin(), theta.cos(), S::constant(dh.d))
        }
        JointType::Prismatic => {
            let (s, c) = S::sin_cos_const(dh.theta);
            (s, c, q + S::constant(dh.d))
        }
    };
    let (sa, ca) = S::sin_cos_const(dh.alpha);
    let (z, one, a) = (S::zero(), S::one(), S::constant(dh.a));
    let rz = [[ct, -st, z], [st, ct, z], [z, z, one]];
    let rx = [[one, z, z], [z, ca, -sa], [z, sa, ca]];
    if standard { (mat3(&rz, &rx), [a * ct, a * st, d]) } else { (mat3(&rx, &rz), [a, -(sa * d), ca * d]) }
}

/// Rotation and origin of a URDF joint's child frame: the fixed origin, then the joint motion.
fn joint_frame<S: Scalar>(joint: JointType, origin: &Placement, axis: &[f64; 3], q: S) -> (M3<S>, [S; 3]) {
    let ro: M3<S> = std::array::from_fn(|i| std::array::from_fn(|j| S::constant(origin.rotation[(i, j)])));
    let po: [S; 3] = std::array::from_fn(|i| S::constant(origin.xyz[i]));
    match joint {
        JointType::Revolute => {
            let (s, c) = (q.sin(), q.cos());
            // Rodrigues, written so that a coordinate axis folds to exact zeros and ones.
            let rj: M3<S> = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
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
                    S::constant(aa) + S::constant(delta - aa) * c + S::constant(cross) * s
                })
            });
            (mat3(&ro, &rj), po)
        }
        JointType::Prismatic => {
            let moved: [S; 3] =
                std::array::from_fn(|i| (0..3).fold(po[i], |acc, j| acc + ro[i][j] * S::constant(axis[j]) * q));
            (ro, moved)
        }
    }
}
