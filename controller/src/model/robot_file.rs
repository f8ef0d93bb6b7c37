//! The TOML robot file (`robots/*.toml`): either a DH table with inertias, or a pointer into a
//! URDF with how to cut it (`urdf`, `base`, `tip`, `lock`, `gravity`, `snap_angles`).
//!
//! Every error names the file, the line and column, the field path and the reason. Arrays have
//! exact lengths (a fourth gravity component is an error, not dropped), numbers must be finite
//! and within the bounds of [`super`] (`MAX_MASS`, `MAX_LENGTH`, `MAX_INERTIA`, `MAX_GRAVITY`).

use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use toml::Spanned;

use super::urdf;
use super::{
    Convention, Dh, Geometry, JointType, Limits, Link, MAX_GRAVITY, MAX_LENGTH, ModelError, Robot, check_bounds,
    check_inertia_tensor, line_col, num,
};
use crate::inertia::{self, InertialParams, PARAMS_PER_LINK};

/// A parsed robot file: a complete DH robot, or a URDF still to be read.
#[derive(Clone, Debug)]
pub enum RobotFile {
    /// A DH robot, complete.
    Dh(Robot),
    /// A URDF arm: the URDF's path (relative to the robot file's folder, joined) and how to cut it.
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// Name, base, tip, locks, gravity, folding tolerance.
        options: urdf::Options,
    },
}

impl RobotFile {
    /// Parses TOML robot-file text; `file` names it in errors and anchors a relative `urdf` path.
    pub fn parse(text: &str, file: &str) -> Result<RobotFile, ModelError> {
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
        raw.validate(file).map_err(|(span, field, reason)| err(span, &field, reason))
    }

    /// The URDF this file points at, if any.
    pub fn urdf_path(&self) -> Option<&Path> {
        match self {
            RobotFile::Dh(_) => None,
            RobotFile::Urdf { path, .. } => Some(path),
        }
    }

    /// The robot, reading the URDF (if any) through `read`.
    pub fn build(self, read: &mut dyn FnMut(&Path) -> Result<String, ModelError>) -> Result<Robot, ModelError> {
        match self {
            RobotFile::Dh(robot) => Ok(robot),
            RobotFile::Urdf { path, options } => {
                let text = read(&path)?;
                urdf::import(&text, &path.display().to_string(), &options)
            }
        }
    }
}

/// A validation failure: where, which field, why.
type Failure = (Option<Range<usize>>, String, String);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    name: Spanned<String>,
    convention: Option<Spanned<Convention>>,
    gravity: Option<Spanned<Vec<f64>>>,
    links: Option<Spanned<Vec<Spanned<RawLink>>>>,
    urdf: Option<Spanned<String>>,
    base: Option<Spanned<String>>,
    tip: Option<Spanned<String>>,
    lock: Option<Spanned<Vec<String>>>,
    snap_angles: Option<Spanned<f64>>,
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
    com: Option<Spanned<Vec<f64>>>,
    inertia: Option<Spanned<Vec<Vec<f64>>>>,
    params: Option<Spanned<Vec<f64>>>,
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
    q: Option<Spanned<Vec<f64>>>,
    qd: Option<Spanned<f64>>,
    tau: Option<Spanned<f64>>,
}

/// Exactly `N` finite numbers.
fn exact<const N: usize>(v: &Spanned<Vec<f64>>, field: &str) -> Result<[f64; N], Failure> {
    let fail = |reason: String| Err((Some(v.span()), field.to_string(), reason));
    let items = v.get_ref();
    if items.len() != N {
        return fail(format!("needs exactly {N} numbers, found {}", items.len()));
    }
    if let Some(i) = items.iter().position(|x| !x.is_finite()) {
        return fail(format!("element {i} is not a finite number"));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(items);
    Ok(out)
}

fn finite1(v: &Spanned<f64>, field: &str) -> Result<f64, Failure> {
    let x = *v.get_ref();
    if x.is_finite() { Ok(x) } else { Err((Some(v.span()), field.into(), format!("{x} is not a finite number"))) }
}

/// A finite length within [`MAX_LENGTH`].
fn length(v: &Spanned<f64>, field: &str) -> Result<f64, Failure> {
    let x = finite1(v, field)?;
    if x.abs() > MAX_LENGTH {
        return Err((Some(v.span()), field.into(), format!("length {} m exceeds {MAX_LENGTH:e} m", num(x))));
    }
    Ok(x)
}

/// Picks one of a radians field and a degrees field; `0` when neither is given.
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

/// A robot name: lowercase letters, digits and `_`, starting with a letter or `_`.
pub fn is_robot_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_lowercase() || c == '_')
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

impl RawRobot {
    fn validate(self, file: &str) -> Result<RobotFile, Failure> {
        let name = self.name.get_ref().clone();
        if !is_robot_name(&name) {
            return Err((
                Some(self.name.span()),
                "name".into(),
                format!(
                    "`{name}` must be lowercase letters, digits and `_`, starting with a letter (it names a Rust module)"
                ),
            ));
        }
        let gravity = match &self.gravity {
            Some(g) => {
                let g = exact::<3>(g, "gravity")?;
                if let Some(x) = g.iter().find(|x| x.abs() > MAX_GRAVITY) {
                    return Err((
                        self.gravity.as_ref().map(Spanned::span),
                        "gravity".into(),
                        format!("component {} m/s² exceeds {MAX_GRAVITY:e} m/s²", num(*x)),
                    ));
                }
                Some(Vector3::from(g))
            }
            None => None,
        };
        match self.urdf {
            Some(urdf) => {
                if let Some(links) = &self.links {
                    return Err((
                        Some(links.span()),
                        "links".into(),
                        "a robot file gives either `urdf = \"...\"` or DH `[[links]]`, not both".into(),
                    ));
                }
                if let Some(c) = &self.convention {
                    return Err((
                        Some(c.span()),
                        "convention".into(),
                        "`convention` is for DH tables, not URDF".into(),
                    ));
                }
                let snap_angles = match &self.snap_angles {
                    None => urdf::DEFAULT_SNAP,
                    Some(s) => {
                        let x = finite1(s, "snap_angles")?;
                        if !(urdf::DEFAULT_SNAP..=0.1).contains(&x) {
                            return Err((
                                Some(s.span()),
                                "snap_angles".into(),
                                format!("{x} rad must be between {:e} (the default) and 0.1", urdf::DEFAULT_SNAP),
                            ));
                        }
                        x
                    }
                };
                let options = urdf::Options {
                    name,
                    base: self.base.map(Spanned::into_inner),
                    tip: self.tip.map(Spanned::into_inner),
                    lock: self.lock.map(Spanned::into_inner).unwrap_or_default(),
                    gravity: gravity.unwrap_or(Vector3::new(0.0, 0.0, -9.81)),
                    snap_angles,
                };
                let dir = Path::new(file).parent().unwrap_or(Path::new(""));
                Ok(RobotFile::Urdf { path: dir.join(urdf.get_ref()), options })
            }
            None => {
                for (field, span) in [
                    ("base", self.base.as_ref().map(Spanned::span)),
                    ("tip", self.tip.as_ref().map(Spanned::span)),
                    ("lock", self.lock.as_ref().map(Spanned::span)),
                    ("snap_angles", self.snap_angles.as_ref().map(Spanned::span)),
                ] {
                    if let Some(span) = span {
                        return Err((
                            Some(span),
                            field.into(),
                            format!("`{field}` is for URDF robots (with `urdf = ...`)"),
                        ));
                    }
                }
                let Some(gravity) = gravity else {
                    return Err((None, "gravity".into(), "missing field `gravity` (m/s² in the base frame)".into()));
                };
                let Some(links) = self.links else {
                    return Err((
                        None,
                        "links".into(),
                        "give the DH table as `[[links]]` tables, or `urdf = \"path/to/arm.urdf\"`".into(),
                    ));
                };
                if links.get_ref().is_empty() {
                    return Err((
                        Some(links.span()),
                        "links".into(),
                        "a robot needs at least one link (`[[links]]` table)".into(),
                    ));
                }
                let convention = self.convention.map_or(Convention::Standard, Spanned::into_inner);
                let links = links
                    .into_inner()
                    .into_iter()
                    .enumerate()
                    .map(|(k, l)| {
                        let span = l.span();
                        l.into_inner().validate(k, convention, span)
                    })
                    .collect::<Result<_, _>>()?;
                Ok(RobotFile::Dh(Robot { name, gravity, links, urdf: None }))
            }
        }
    }
}

impl RawLink {
    fn validate(self, k: usize, convention: Convention, span: Range<usize>) -> Result<Link, Failure> {
        let at = format!("links[{k}]");
        let f = |name: &str| format!("{at}.{name}");
        let dh = Dh {
            d: length(&self.d, &f("d"))?,
            a: length(&self.a, &f("a"))?,
            alpha: angle(&self.alpha, &self.alpha_deg, &f("alpha"))?,
            theta: angle(&self.theta, &self.theta_deg, &f("theta"))?,
        };
        let inertia = self.inertial(&at, span)?;
        let limits = match &self.limits {
            None => Limits::default(),
            Some(raw) => raw.validate(&f("limits"))?,
        };
        let geometry = match convention {
            Convention::Standard => Geometry::StandardDh(dh),
            Convention::Modified => Geometry::ModifiedDh(dh),
        };
        Ok(Link {
            name: format!("link{}", k + 1),
            joint_name: format!("joint{}", k + 1),
            joint: self.joint,
            geometry,
            inertia,
            limits,
        })
    }

    fn inertial(&self, at: &str, span: Range<usize>) -> Result<InertialParams, Failure> {
        let f = |name: &str| format!("{at}.{name}");
        let physical = !self.allow_nonphysical;
        match (&self.params, &self.mass, &self.com, &self.inertia) {
            (Some(p), None, None, None) => {
                let a = exact::<PARAMS_PER_LINK>(p, &f("params"))?;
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
                let com = Vector3::from(exact::<3>(c, &f("com"))?);
                let rows = i.get_ref();
                let bad_rows = rows.len() != 3 || rows.iter().any(|r| r.len() != 3);
                if bad_rows {
                    let shape: Vec<usize> = rows.iter().map(Vec::len).collect();
                    return Err((
                        Some(i.span()),
                        f("inertia"),
                        format!("needs a 3×3 table [[..3], [..3], [..3]], found rows of lengths {shape:?}"),
                    ));
                }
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
                check_bounds(mass, &com, &ic).map_err(|(field, reason)| {
                    let span = match field {
                        "mass" => m.span(),
                        "com" => c.span(),
                        _ => i.span(),
                    };
                    (Some(span), f(field), reason)
                })?;
                check_inertia_tensor(&ic, physical).map_err(|reason| (Some(i.span()), f("inertia"), reason))?;
                Ok(inertia::from_mass_com_inertia(mass, &com, &ic))
            }
            (None, m, c, i) => {
                let missing: Vec<&str> = [("mass", m.is_none()), ("com", c.is_none()), ("inertia", i.is_none())]
                    .into_iter()
                    .filter_map(|(n, miss)| miss.then_some(n))
                    .collect();
                Err((
                    Some(span),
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
                let [lo, hi] = exact::<2>(s, &format!("{at}.q"))?;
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
