//! The robot model: what a `robots/*.toml` file describes, parsed and validated.
//!
//! This module owns the file format and its checks. A [`Robot`] is immutable once built
//! (Pinocchio's `Model`): algorithms take `&Robot` and keep their scratch memory elsewhere.
//! It knows nothing of dynamics; see [`crate::dynamics`] and [`crate::law`].

use std::ops::Range;
use std::path::Path;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Deserialize;
use toml::Spanned;

use crate::inertia::{self, InertialParams};

/// Denavit–Hartenberg convention of a robot file.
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
    /// `q_k` is added to the DH angle θ_k.
    Revolute,
    /// `q_k` is added to the DH offset d_k.
    Prismatic,
}

/// The four DH numbers of one link, in the robot's [`Convention`] (angles in radians).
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
    /// Revolute or prismatic.
    pub joint: JointType,
    /// Kinematics.
    pub dh: Dh,
    /// The ten inertial parameters about the link frame's origin.
    pub inertia: InertialParams,
    /// Joint limits.
    pub limits: Limits,
}

/// A serial robot arm, as read from a robot file.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Name used to select the robot (`--robot NAME`); a valid Rust identifier.
    pub name: String,
    /// DH convention of every link.
    pub convention: Convention,
    /// Gravity acceleration in the base frame (m/s²), e.g. `(0, 0, −9.81)`.
    pub gravity: Vector3<f64>,
    /// Links from the base outwards; joint `k` moves link `k`.
    pub links: Vec<Link>,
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
        /// Field path, e.g. `links[2].inertia`.
        field: String,
        /// What is wrong and, where possible, how to fix it.
        reason: String,
    },
}

impl Robot {
    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// All inertial parameters, ten per link, in link order (the vector `a` of `τ = Y a`).
    pub fn params(&self) -> Vec<f64> {
        self.links.iter().flat_map(|l| l.inertia.0).collect()
    }

    /// Reads and validates a robot file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Robot, ModelError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io { file: file.clone(), source })?;
        Robot::from_toml(&text, &file)
    }

    /// Parses and validates robot-file text; `file` is the name used in error messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Robot, ModelError> {
        let err = |span: Option<Range<usize>>, field: &str, reason: String| ModelError::Invalid {
            file: file.to_string(),
            location: span.map(|s| line_col(text, s.start)),
            field: field.to_string(),
            reason,
        };
        let de = toml::Deserializer::parse(text).map_err(|e| err(e.span(), "(document)", e.message().to_string()))?;
        let raw: RawRobot = serde_path_to_error::deserialize(de).map_err(|e| {
            // `Spanned` fields add a private segment to the path; users know them by their name.
            let path = e.path().to_string().replace(".$__serde_spanned_private_value", "");
            let inner = e.into_inner();
            let field = if path == "." { "(document)".to_string() } else { path };
            err(inner.span(), &field, inner.message().to_string())
        })?;
        raw.validate().map_err(|(span, field, reason)| err(span, &field, reason))
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// A validation failure: where, which field, why.
type Failure = (Option<Range<usize>>, String, String);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    name: Spanned<String>,
    #[serde(default = "default_convention")]
    convention: Convention,
    gravity: Spanned<[f64; 3]>,
    links: Spanned<Vec<RawLink>>,
}

fn default_convention() -> Convention {
    Convention::Standard
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    #[serde(default = "default_joint")]
    joint: JointType,
    d: Spanned<f64>,
    a: Spanned<f64>,
    alpha: Option<Spanned<f64>>,
    alpha_deg: Option<Spanned<f64>>,
    theta: Option<Spanned<f64>>,
    theta_deg: Option<Spanned<f64>>,
    mass: Option<Spanned<f64>>,
    com: Option<Spanned<[f64; 3]>>,
    inertia: Option<Spanned<[[f64; 3]; 3]>>,
    params: Option<Spanned<[f64; 10]>>,
    #[serde(default)]
    allow_nonphysical: bool,
    #[serde(default)]
    limits: Option<RawLimits>,
}

fn default_joint() -> JointType {
    JointType::Revolute
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    q: Option<Spanned<[f64; 2]>>,
    qd: Option<Spanned<f64>>,
    tau: Option<Spanned<f64>>,
}

fn finite<const N: usize>(v: &Spanned<[f64; N]>, field: &str) -> Result<[f64; N], Failure> {
    match v.get_ref().iter().position(|x| !x.is_finite()) {
        None => Ok(*v.get_ref()),
        Some(i) => Err((Some(v.span()), field.into(), format!("element {i} is not a finite number"))),
    }
}

fn finite1(v: &Spanned<f64>, field: &str) -> Result<f64, Failure> {
    finite(&Spanned::new(v.span(), [*v.get_ref()]), field).map(|[x]| x)
}

/// Picks one of a radians field and a degrees field; `default` when neither is given.
fn angle(rad: &Option<Spanned<f64>>, deg: &Option<Spanned<f64>>, field: &str) -> Result<f64, Failure> {
    match (rad, deg) {
        (Some(_), Some(d)) => Err((
            Some(d.span()),
            format!("{field}_deg"),
            format!("give either `{field}` (radians) or `{field}_deg` (degrees), not both"),
        )),
        (Some(r), None) => finite1(r, field),
        (None, Some(d)) => finite1(d, &format!("{field}_deg")).map(f64::to_radians),
        (None, None) => Ok(0.0),
    }
}

impl RawRobot {
    fn validate(self) -> Result<Robot, Failure> {
        let name = self.name.get_ref().clone();
        let is_ident = name.chars().next().is_some_and(|c| c.is_ascii_lowercase() || c == '_')
            && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !is_ident {
            return Err((
                Some(self.name.span()),
                "name".into(),
                format!(
                    "`{name}` must be lowercase letters, digits and `_`, starting with a letter (it names a Rust module)"
                ),
            ));
        }
        let gravity = Vector3::from(finite(&self.gravity, "gravity")?);
        if self.links.get_ref().is_empty() {
            return Err((
                Some(self.links.span()),
                "links".into(),
                "a robot needs at least one link (`[[links]]` table)".into(),
            ));
        }
        let links = self
            .links
            .into_inner()
            .into_iter()
            .enumerate()
            .map(|(k, l)| l.validate(&format!("links[{k}]")))
            .collect::<Result<_, _>>()?;
        Ok(Robot { name, convention: self.convention, gravity, links })
    }
}

impl RawLink {
    fn validate(self, at: &str) -> Result<Link, Failure> {
        let f = |name: &str| format!("{at}.{name}");
        let dh = Dh {
            d: finite1(&self.d, &f("d"))?,
            a: finite1(&self.a, &f("a"))?,
            alpha: angle(&self.alpha, &self.alpha_deg, &f("alpha"))?,
            theta: angle(&self.theta, &self.theta_deg, &f("theta"))?,
        };
        let inertia = self.inertial(at)?;
        let limits = match &self.limits {
            None => Limits::default(),
            Some(raw) => raw.validate(&f("limits"))?,
        };
        Ok(Link { joint: self.joint, dh, inertia, limits })
    }

    fn inertial(&self, at: &str) -> Result<InertialParams, Failure> {
        let f = |name: &str| format!("{at}.{name}");
        let physical = !self.allow_nonphysical;
        match (&self.params, &self.mass, &self.com, &self.inertia) {
            (Some(p), None, None, None) => {
                let a = finite(p, &f("params"))?;
                let params = InertialParams(a);
                params.check(physical).map_err(|reason| (Some(p.span()), f("params"), reason))?;
                Ok(params)
            }
            (Some(p), ..) => Err((
                Some(p.span()),
                f("params"),
                "give either `params` (ten parameters about the link origin) or `mass`, `com` and `inertia`, not both"
                    .into(),
            )),
            (None, Some(m), Some(c), Some(i)) => {
                let mass = finite1(m, &f("mass"))?;
                if mass < 0.0 {
                    return Err((Some(m.span()), f("mass"), format!("mass {mass} is negative")));
                }
                let com = Vector3::from(finite(c, &f("com"))?);
                let rows = i.get_ref();
                for (r, row) in rows.iter().enumerate() {
                    if let Some(c) = row.iter().position(|x| !x.is_finite()) {
                        return Err((
                            Some(i.span()),
                            f("inertia"),
                            format!("element [{r}][{c}] is not a finite number"),
                        ));
                    }
                }
                let ic = Matrix3::from_fn(|r, c| rows[r][c]);
                check_inertia_tensor(&ic, physical).map_err(|reason| (Some(i.span()), f("inertia"), reason))?;
                Ok(inertia::from_mass_com_inertia(mass, &com, &ic))
            }
            (None, m, c, i) => {
                let missing: Vec<&str> = [("mass", m.is_none()), ("com", c.is_none()), ("inertia", i.is_none())]
                    .into_iter()
                    .filter_map(|(n, miss)| miss.then_some(n))
                    .collect();
                Err((
                    None,
                    at.to_string(),
                    format!(
                        "missing {}: give `mass`, `com` and `inertia` (about the centre of mass), or `params`",
                        missing.join(", ")
                    ),
                ))
            }
        }
    }
}

impl RawLimits {
    fn validate(&self, at: &str) -> Result<Limits, Failure> {
        let q = match &self.q {
            None => None,
            Some(s) => {
                let [lo, hi] = finite(s, &format!("{at}.q"))?;
                if lo >= hi {
                    return Err((
                        Some(s.span()),
                        format!("{at}.q"),
                        format!("lower limit {lo} is not below upper limit {hi}"),
                    ));
                }
                Some([lo, hi])
            }
        };
        let positive = |v: &Option<Spanned<f64>>, name: &str| -> Result<Option<f64>, Failure> {
            let Some(s) = v else { return Ok(None) };
            let x = finite1(s, &format!("{at}.{name}"))?;
            if x <= 0.0 {
                return Err((Some(s.span()), format!("{at}.{name}"), format!("limit {x} must be positive")));
            }
            Ok(Some(x))
        };
        Ok(Limits { q, qd: positive(&self.qd, "qd")?, tau: positive(&self.tau, "tau")? })
    }
}

/// Checks a 3×3 rotational inertia tensor: symmetric, positive semi-definite and, when
/// `physical`, with principal moments obeying the triangle inequality (each ≤ the sum of the
/// other two), which every real rigid body does. Returns the reason when it fails.
pub fn check_inertia_tensor(i: &Matrix3<f64>, physical: bool) -> Result<(), String> {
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
