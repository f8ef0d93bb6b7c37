//! The robot model: what a robot file describes, parsed and validated into an immutable [`Robot`].
//!
//! This module owns the model types, their physical checks and the two file formats that build
//! them: [`robot_file`] (`robots/*.toml`, DH tables or a pointer into a URDF) and [`urdf`] (a URDF
//! arm cut to its chain, with everything rigid merged into the links), plus [`export`] (a model
//! written back as URDF). A [`Robot`] is immutable once built (Pinocchio's `Model`): algorithms
//! take `&Robot` and keep their scratch memory elsewhere. It knows nothing of dynamics; see
//! [`crate::dynamics`] and [`crate::law`].

pub mod export;
pub mod robot_file;
pub mod urdf;

use std::path::Path;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Deserialize;

use crate::inertia::InertialParams;

pub use robot_file::RobotFile;

/// Denavit–Hartenberg convention of a DH robot file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// Standard DH: `X_k = Rz(θ_k)·Tz(d_k)·Tx(a_k)·Rx(α_k)`; joint `k` moves about `z_{k−1}`.
    Standard,
    /// Modified (Craig) DH: `X_k = Rx(α_{k−1})·Tx(a_{k−1})·Rz(θ_k)·Tz(d_k)`; joint `k` moves about `z_k`.
    Modified,
}

/// What a joint's coordinate `q_k` drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// A rotation by `q_k` (rad) about the joint axis.
    Revolute,
    /// A translation by `q_k` (m) along the joint axis.
    Prismatic,
}

/// The four DH numbers of one link (angles in radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dh {
    /// Offset along z (the joint variable's offset for a prismatic joint).
    pub d: f64,
    /// Length along x.
    pub a: f64,
    /// Twist about x.
    pub alpha: f64,
    /// Angle about z (the joint variable's offset for a revolute joint).
    pub theta: f64,
}

/// A rigid placement of a child frame in its parent: the child's origin `xyz` (parent
/// coordinates, m) and its axes `rotation` (columns: the child's axes in parent coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Rotation matrix, child axes as columns.
    pub rotation: Matrix3<f64>,
    /// Origin of the child in the parent (m).
    pub xyz: Vector3<f64>,
}

impl Placement {
    /// The identity placement.
    pub fn identity() -> Placement {
        Placement { rotation: Matrix3::identity(), xyz: Vector3::zeros() }
    }

    /// `self` followed by `then` (a frame placed by `then` in the frame `self` places).
    pub fn then(&self, then: &Placement) -> Placement {
        Placement { rotation: self.rotation * then.rotation, xyz: self.xyz + self.rotation * then.xyz }
    }

    /// Coordinates in the parent of a point given in the child.
    pub fn point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.xyz + self.rotation * p
    }
}

/// How link `k`'s frame follows from link `k−1`'s and the joint coordinate `q_k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// Standard DH: `Rz(θ_k)·Tz(d_k)·Tx(a_k)·Rx(α_k)`, the joint axis is `z_{k−1}`.
    StandardDh(Dh),
    /// Modified (Craig) DH: `Rx(α_{k−1})·Tx(a_{k−1})·Rz(θ_k)·Tz(d_k)`, the joint axis is `z_k`.
    ModifiedDh(Dh),
    /// A URDF joint: the fixed `origin`, then the joint's motion about (or along) `axis`, a unit
    /// vector in the joint's frame (so `X_k = X_J(q_k, axis) · X_origin`, Featherstone's
    /// `jcalc · Xtree`); the axis is the same in frame `k`.
    Joint {
        /// Placement of the joint frame (at `q = 0`) in link `k−1`'s frame.
        origin: Placement,
        /// Unit joint axis.
        axis: Vector3<f64>,
    },
}

/// Optional joint limits; `None` where the file gives none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Position range `[lower, upper]` (rad or m).
    pub q: Option<[f64; 2]>,
    /// Largest speed magnitude (rad/s or m/s).
    pub qd: Option<f64>,
    /// Largest torque or force magnitude (N·m or N).
    pub tau: Option<f64>,
}

/// One joint and the link it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// Name of the link (URDF link name; `link<k>` for DH files, counting from 1).
    pub name: String,
    /// Name of the joint that moves it (URDF joint name; `joint<k>` for DH files).
    pub joint_name: String,
    /// Revolute or prismatic.
    pub joint: JointType,
    /// Kinematics: how the link's frame is placed.
    pub geometry: Geometry,
    /// The ten inertial parameters about the link frame's origin.
    pub inertia: InertialParams,
    /// Joint limits.
    pub limits: Limits,
}

impl Link {
    /// Whether the joint axis lives in frame `k−1` (standard DH: `z_{k−1}`) rather than in
    /// frame `k` (modified DH and URDF joints).
    pub fn axis_in_parent(&self) -> bool {
        matches!(self.geometry, Geometry::StandardDh(_))
    }

    /// A characteristic length of the link (m): `|a| + |d|` for DH, the origin's distance for
    /// URDF joints. Used to size parameter scales.
    pub fn length(&self) -> f64 {
        match &self.geometry {
            Geometry::StandardDh(dh) | Geometry::ModifiedDh(dh) => dh.a.abs() + dh.d.abs(),
            Geometry::Joint { origin, .. } => origin.xyz.norm(),
        }
    }
}

/// An angle of a URDF origin that was folded to an exact multiple of π/2.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldedAngle {
    /// Where it was written, e.g. `joint shoulder_lift_joint origin rpy[1]`.
    pub place: String,
    /// The value in the file (rad).
    pub value: f64,
    /// The multiple of π/2 it became.
    pub quarter_turns: i64,
}

/// How a URDF arm was cut out of its file (for listings and `inspect`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfCut {
    /// The URDF file, as named by the robot file.
    pub file: String,
    /// The base link (fixed).
    pub base: String,
    /// The tip link (the last moving link).
    pub tip: String,
    /// Joints held at 0 and treated as rigid (from `lock`, and movable joints off the chain).
    pub locked: Vec<String>,
    /// Links merged into a moving link, as `(merged link, moving link)`.
    pub merged: Vec<(String, String)>,
    /// Angles folded to exact multiples of π/2.
    pub folded: Vec<FoldedAngle>,
    /// The folding tolerance (rad).
    pub snap_angles: f64,
}

/// A serial robot arm, as read from a robot file.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Name used to select the robot (`--robot NAME`); a valid Rust identifier.
    pub name: String,
    /// Gravity acceleration in the base frame (m/s²), e.g. `(0, 0, −9.81)`.
    pub gravity: Vector3<f64>,
    /// Links from the base outwards; joint `k` moves link `k`.
    pub links: Vec<Link>,
    /// For an arm imported from URDF: how it was cut.
    pub urdf: Option<UrdfCut>,
}

/// Why a robot file was rejected. Every variant names the file; `Invalid` also the field.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read robot file: {source}")]
    Io {
        /// Path of the file.
        file: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file was read but a field is missing, malformed or physically impossible.
    #[error("{file}{}: {field}: {reason}", location.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Invalid {
        /// Path of the file.
        file: String,
        /// 1-based line and column, where the format tells.
        location: Option<(usize, usize)>,
        /// Field path, e.g. `links[2].inertia`, or the URDF element, e.g. `joint elbow_joint`.
        field: String,
        /// What is wrong and, where possible, how to fix it.
        reason: String,
    },
}

impl ModelError {
    /// The same error, reported against `file` (e.g. a path relative to the workspace).
    pub fn in_file(self, file: &str) -> ModelError {
        match self {
            ModelError::Io { source, .. } => ModelError::Io { file: file.into(), source },
            ModelError::Invalid { location, field, reason, .. } => {
                ModelError::Invalid { file: file.into(), location, field, reason }
            }
        }
    }
}

/// Largest robot or URDF file read (64 MiB): anything larger is not a robot description.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Largest mass of a link (kg).
pub const MAX_MASS: f64 = 1e6;
/// Largest length: DH lengths, centres of mass, joint origins (m).
pub const MAX_LENGTH: f64 = 1e3;
/// Largest entry of an inertia tensor (kg·m²).
pub const MAX_INERTIA: f64 = 1e9;
/// Largest gravity component (m/s²).
pub const MAX_GRAVITY: f64 = 1e3;

impl Robot {
    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// All inertial parameters, ten per link, in link order (the vector `a` of `τ = Y a`).
    pub fn params(&self) -> Vec<f64> {
        self.links.iter().flat_map(|l| l.inertia.0).collect()
    }

    /// The joints' names, in order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.links.iter().map(|l| l.joint_name.as_str()).collect()
    }

    /// Reads and validates a robot file: `*.urdf` is a bare URDF (robot named after the file),
    /// anything else a TOML robot file (which may point at a URDF).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Robot, ModelError> {
        Robot::from_sources(path.as_ref(), &mut |p: &Path| read_file(p))
    }

    /// [`Robot::from_file`] with every file (the robot file and the URDF it names) read through
    /// `read`: the built-in robots read their embedded copies this way.
    pub fn from_sources(
        path: &Path,
        read: &mut dyn FnMut(&Path) -> Result<String, ModelError>,
    ) -> Result<Robot, ModelError> {
        let text = read(path)?;
        let file = path.display().to_string();
        if path.extension().is_some_and(|e| e == "urdf") {
            let options = urdf::Options::bare(path)?;
            return urdf::import(&text, &file, &options);
        }
        RobotFile::parse(&text, &file)?.build(read)
    }

    /// The robot from embedded files `(path, text)`, the robot file first (a generated
    /// module's `SOURCES`).
    pub fn from_embedded(files: &[(&str, &str)]) -> Result<Robot, ModelError> {
        let Some((main, _)) = files.first() else {
            return Err(ModelError::Invalid {
                file: "(embedded)".into(),
                location: None,
                field: "(document)".into(),
                reason: "no robot file embedded".into(),
            });
        };
        Robot::from_sources(Path::new(main), &mut |p: &Path| {
            let wanted = p.display().to_string();
            files.iter().find(|(path, _)| *path == wanted).map(|(_, text)| text.to_string()).ok_or_else(|| {
                ModelError::Io { file: wanted, source: std::io::Error::from(std::io::ErrorKind::NotFound) }
            })
        })
    }

    /// Parses and validates TOML robot-file text; `file` is the name used in error messages and
    /// the folder a `urdf = "..."` path is relative to.
    pub fn from_toml(text: &str, file: &str) -> Result<Robot, ModelError> {
        RobotFile::parse(text, file)?.build(&mut |p: &Path| read_file(p))
    }
}

/// Reads a robot or URDF file whole, refusing anything over [`MAX_FILE_BYTES`] (so `/dev/zero`
/// or a mistyped path to a huge file fails at once) or not UTF-8.
pub fn read_file(path: &Path) -> Result<String, ModelError> {
    crate::input_file::read_capped(path, MAX_FILE_BYTES)
        .map_err(|source| ModelError::Io { file: path.display().to_string(), source })
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Checks a 3×3 rotational inertia tensor: finite, symmetric, positive semi-definite and, when
/// `physical`, with principal moments obeying the triangle inequality (each ≤ the sum of the
/// other two), which every real rigid body does. Returns the reason when it fails.
pub fn check_inertia_tensor(i: &Matrix3<f64>, physical: bool) -> Result<(), String> {
    if let Some(x) = i.iter().find(|x| !x.is_finite()) {
        return Err(format!("inertia tensor has an entry {x}, not a finite number"));
    }
    let scale = i.amax().max(f64::MIN_POSITIVE);
    let tol = 1e-12 * scale;
    if (i - i.transpose()).amax() > tol {
        return Err(format!("inertia tensor {:?} is not symmetric", i.as_slice()));
    }
    let eig = SymmetricEigen::new(*i).eigenvalues;
    if eig.min() < -tol {
        return Err(format!(
            "inertia tensor is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e})",
            eig[0], eig[1], eig[2]
        ));
    }
    if physical {
        for k in 0..3 {
            let (a, b, c) = (eig[k], eig[(k + 1) % 3], eig[(k + 2) % 3]);
            if a > b + c + tol {
                return Err(format!(
                    "principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality ({a:.6e} > {b:.6e} + {c:.6e}); \
                     no rigid body has this inertia. If the link deliberately lumps a rotor inertia (as Corke's PUMA 560 link 1 does), \
                     set `allow_nonphysical = true` for this link",
                    eig[0], eig[1], eig[2]
                ));
            }
        }
    }
    Ok(())
}

/// A number for an error message: plain when moderate, in exponent form when very large or small.
pub fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-4) { format!("{x:e}") } else { format!("{x}") }
}

/// Checks that a mass, a centre of mass and an inertia tensor about it are within the
/// documented bounds ([`MAX_MASS`], [`MAX_LENGTH`], [`MAX_INERTIA`]). Returns which is not.
pub fn check_bounds(mass: f64, com: &Vector3<f64>, ic: &Matrix3<f64>) -> Result<(), (&'static str, String)> {
    if !(0.0..=MAX_MASS).contains(&mass) {
        let why = if mass < 0.0 { "is negative".to_string() } else { format!("exceeds {MAX_MASS:e} kg") };
        return Err(("mass", format!("mass {} {why}", num(mass))));
    }
    if let Some(c) = com.iter().find(|c| c.abs() > MAX_LENGTH) {
        return Err(("com", format!("centre of mass coordinate {} m exceeds {MAX_LENGTH:e} m", num(*c))));
    }
    if let Some(x) = ic.iter().find(|x| x.abs() > MAX_INERTIA) {
        return Err(("inertia", format!("inertia entry {} kg·m² exceeds {MAX_INERTIA:e} kg·m²", num(*x))));
    }
    Ok(())
}

/// Checks a unit joint axis (within 1e-9) and returns it.
pub fn check_axis(axis: [f64; 3]) -> Result<Vector3<f64>, String> {
    let a = Vector3::from(axis);
    if a.iter().any(|x| !x.is_finite()) {
        return Err(format!("axis {axis:?} is not finite"));
    }
    let norm = a.norm();
    if (norm - 1.0).abs() > 1e-9 {
        return Err(format!(
            "axis {axis:?} has length {norm}, not 1; write the unit vector (e.g. {:?})",
            if norm > 0.0 { (a / norm).into() } else { [0.0, 0.0, 1.0] }
        ));
    }
    Ok(a)
}
