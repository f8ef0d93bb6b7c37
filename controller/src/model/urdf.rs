//! URDF arms: the chain of movable joints from a base link to a tip link, cut out of a URDF tree
//! with everything rigid merged into the links it rides on.
//!
//! The file is read by `urdf-rs` (the URDF schema: links, joints, origins, axes, inertials,
//! limits, mimics); `roxmltree` reads it once more only to say where an element is (line and
//! column), which `urdf-rs` does not keep. What becomes of the tree:
//!
//! - the arm is the chain of movable joints (`revolute`, `continuous`, `prismatic`) from `base`
//!   (default: the tree's root) to `tip` (default: where the only branch carrying movable joints
//!   ends); joints named in `lock` are held at 0 and count as fixed;
//! - every body rigidly attached to a moving link — through fixed or locked joints, beyond the
//!   tip, and every branch off the chain (gripper fingers, held at 0) — is merged into that link:
//!   masses add, centres of mass and inertias combine exactly (parallel-axis theorem), as
//!   Pinocchio's `buildReducedModel` does; a fixed joint inside the chain folds into the next
//!   joint's origin; bodies before the first movable joint are the fixed base;
//! - link `k`'s frame is the URDF frame of the child link of movable joint `k`:
//!   `X_k = X_J(q_k, axis) · X_origin`, with the origin's constants folded; the inertial
//!   parameters are about that frame's origin, in its axes (`<inertial>`'s `origin` and `rpy`
//!   converted: `c = xyz`, `J = R I Rᵀ + m (|c|² 1 − c cᵀ)`);
//! - an origin angle within `snap_angles` (default 1e-9 rad) of a multiple of π/2 becomes that
//!   multiple exactly, so sparse rotations stay sparse; any other angle is kept as written
//!   (xArm7's `1.5708` is 3.7e-6 rad off π/2 and stays literal);
//! - `floating`, `planar` and `spherical` joints, a `mimic` joint on the chain, closed loops,
//!   non-unit axes, and a moving link that carries no mass at all are errors naming the
//!   element and its line:column.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use urdf_rs::JointType as UrdfJoint;

use super::robot_file::is_robot_name;
use super::{
    FoldedAngle, Geometry, JointType, Limits, Link, MAX_LENGTH, ModelError, Placement, Robot, UrdfCut, check_axis,
    check_bounds, check_inertia_tensor, line_col,
};
use crate::inertia::{InertialParams, PARAMS_PER_LINK, from_mass_com_inertia};

/// Default folding tolerance for origin angles near multiples of π/2 (rad).
pub const DEFAULT_SNAP: f64 = 1e-9;

/// How to cut an arm out of a URDF.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The robot's name.
    pub name: String,
    /// The fixed base link (default: the tree's root).
    pub base: Option<String>,
    /// The last moving link's end (default: where the only branch with movable joints ends).
    pub tip: Option<String>,
    /// Joints held at 0 and treated as rigid.
    pub lock: Vec<String>,
    /// Gravity in the base link's frame (m/s²).
    pub gravity: Vector3<f64>,
    /// Origin angles this close to a multiple of π/2 fold to it (rad).
    pub snap_angles: f64,
}

impl Options {
    /// Options for a bare `<name>.urdf`: the name is the file stem with `-` as `_`, the chain
    /// runs from the root to the only leaf with movable joints, gravity is `(0, 0, −9.81)`.
    pub fn bare(path: &Path) -> Result<Options, ModelError> {
        let stem = path.file_stem().map(|s| s.to_string_lossy().replace('-', "_")).unwrap_or_default();
        if !is_robot_name(&stem) {
            return Err(ModelError::Invalid {
                file: path.display().to_string(),
                location: None,
                field: "(file name)".into(),
                reason: format!(
                    "a bare URDF robot is named after its file, and `{stem}` is not a robot name (lowercase letters, digits \
                     and `_`, starting with a letter); rename the file or point a TOML robot file at it"
                ),
            });
        }
        Ok(Options {
            name: stem,
            base: None,
            tip: None,
            lock: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            snap_angles: DEFAULT_SNAP,
        })
    }
}

/// Imports the arm described by URDF text `text` (named `file` in errors).
pub fn import(text: &str, file: &str, options: &Options) -> Result<Robot, ModelError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        ModelError::Invalid {
            file: file.into(),
            location: Some((pos.row as usize, pos.col as usize)),
            field: "(document)".into(),
            reason: format!("not well-formed XML: {e}"),
        }
    })?;
    let places = Places::new(&doc, text);
    let urdf = urdf_rs::read_from_string(text).map_err(|e| ModelError::Invalid {
        file: file.into(),
        location: None,
        field: "(document)".into(),
        reason: format!("not a valid URDF: {e}"),
    })?;
    Importer { file, places, urdf: &urdf, options, folded: RefCell::new(Vec::new()) }.run()
}

/// Where each top-level `<link>` and `<joint>` starts, and which links have an `<inertial>`.
struct Places {
    at: HashMap<(&'static str, String), (usize, usize)>,
    with_inertial: HashSet<String>,
}

impl Places {
    fn new(doc: &roxmltree::Document<'_>, text: &str) -> Places {
        let mut at = HashMap::new();
        let mut with_inertial = HashSet::new();
        for node in doc.root_element().children().filter(|n| n.is_element()) {
            let kind = match node.tag_name().name() {
                "link" => "link",
                "joint" => "joint",
                _ => continue,
            };
            let Some(name) = node.attribute("name") else { continue };
            at.entry((kind, name.to_string())).or_insert_with(|| line_col(text, node.range().start));
            if kind == "link" && node.children().any(|c| c.has_tag_name("inertial")) {
                with_inertial.insert(name.to_string());
            }
        }
        Places { at, with_inertial }
    }
}

struct Importer<'a> {
    file: &'a str,
    places: Places,
    urdf: &'a urdf_rs::Robot,
    options: &'a Options,
    folded: RefCell<Vec<FoldedAngle>>,
}

/// A body merged into a moving link: its URDF link and placement in the moving link's frame.
struct Merge<'a> {
    link: &'a urdf_rs::Link,
    placement: Placement,
}

impl<'a> Importer<'a> {
    /// An error about element `kind` (`joint` or `link`) called `name`.
    fn fail(&self, kind: &'static str, name: &str, reason: String) -> ModelError {
        ModelError::Invalid {
            file: self.file.into(),
            location: self.places.at.get(&(kind, name.to_string())).copied(),
            field: format!("{kind} {name}"),
            reason,
        }
    }

    fn fail_doc(&self, field: &str, reason: String) -> ModelError {
        ModelError::Invalid { file: self.file.into(), location: None, field: field.into(), reason }
    }

    fn run(self) -> Result<Robot, ModelError> {
        let urdf = self.urdf;
        let links: HashMap<&str, &urdf_rs::Link> = urdf.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut seen = HashSet::new();
        for l in &urdf.links {
            if !seen.insert(l.name.as_str()) {
                return Err(self.fail("link", &l.name, "a second link has this name".into()));
            }
        }
        let mut joint_names = HashSet::new();
        // The joint that has each link as its child.
        let mut parent_of: HashMap<&str, usize> = HashMap::new();
        for (j, joint) in urdf.joints.iter().enumerate() {
            if !joint_names.insert(joint.name.as_str()) {
                return Err(self.fail("joint", &joint.name, "a second joint has this name".into()));
            }
            for end in [&joint.parent.link, &joint.child.link] {
                if !links.contains_key(end.as_str()) {
                    return Err(self.fail(
                        "joint",
                        &joint.name,
                        format!("refers to link `{end}`, which the file does not define"),
                    ));
                }
            }
            if let Some(&other) = parent_of.get(joint.child.link.as_str()) {
                return Err(self.fail(
                    "joint",
                    &joint.name,
                    format!(
                        "link `{}` is already the child of joint `{}`: the URDF has a closed loop, and arcgen needs a tree",
                        joint.child.link, urdf.joints[other].name
                    ),
                ));
            }
            parent_of.insert(joint.child.link.as_str(), j);
        }
        for name in &self.options.lock {
            if !joint_names.contains(name.as_str()) {
                return Err(self.fail_doc("lock", format!("joint `{name}` is not in the URDF")));
            }
        }
        // Walking up from any link must reach a root within |links| steps (no cycles).
        let reaches_root = |start: &str| -> bool {
            let mut at = start.to_string();
            for _ in 0..=links.len() {
                match parent_of.get(at.as_str()) {
                    Some(&j) => at = urdf.joints[j].parent.link.clone(),
                    None => return true,
                }
            }
            false
        };
        let roots: Vec<&str> =
            urdf.links.iter().map(|l| l.name.as_str()).filter(|l| !parent_of.contains_key(l)).collect();
        if let Some(l) = urdf.links.iter().find(|l| !reaches_root(&l.name)) {
            return Err(self.fail(
                "link",
                &l.name,
                "its joints form a cycle: the URDF has a closed loop, and arcgen needs a tree".into(),
            ));
        }
        let base = match &self.options.base {
            Some(b) if links.contains_key(b.as_str()) => b.clone(),
            Some(b) => return Err(self.fail_doc("base", format!("link `{b}` is not in the URDF"))),
            None => match roots.as_slice() {
                [root] => root.to_string(),
                [] => return Err(self.fail_doc("(document)", "the URDF has no links".into())),
                many => {
                    return Err(self.fail_doc(
                        "(document)",
                        format!(
                            "the URDF has {} unconnected trees (roots {}); say which is the arm's `base`",
                            many.len(),
                            many.join(", ")
                        ),
                    ));
                }
            },
        };
        let children = |link: &str| -> Vec<usize> {
            (0..urdf.joints.len()).filter(|&j| urdf.joints[j].parent.link == link).collect()
        };
        // Unsupported joint types anywhere below the base.
        let mut below = vec![base.clone()];
        while let Some(l) = below.pop() {
            for j in children(&l) {
                let joint = &urdf.joints[j];
                if matches!(joint.joint_type, UrdfJoint::Floating | UrdfJoint::Planar | UrdfJoint::Spherical) {
                    return Err(self.fail(
                        "joint",
                        &joint.name,
                        format!(
                            "{} joints are not supported: arcgen controls serial arms of revolute, continuous and prismatic joints",
                            type_name(&joint.joint_type)
                        ),
                    ));
                }
                below.push(joint.child.link.clone());
            }
        }
        let movable = |j: usize| -> bool {
            matches!(urdf.joints[j].joint_type, UrdfJoint::Revolute | UrdfJoint::Continuous | UrdfJoint::Prismatic)
                && !self.options.lock.contains(&urdf.joints[j].name)
        };
        // Whether the subtree hanging from joint j holds a movable joint (j included).
        let carries_motion = |j: usize| -> bool {
            let mut stack = vec![j];
            while let Some(j) = stack.pop() {
                if movable(j) {
                    return true;
                }
                stack.extend(children(&urdf.joints[j].child.link));
            }
            false
        };
        // The path of joints from the base to the tip.
        let path: Vec<usize> = match &self.options.tip {
            Some(tip) => {
                if !links.contains_key(tip.as_str()) {
                    return Err(self.fail_doc("tip", format!("link `{tip}` is not in the URDF")));
                }
                let mut path = Vec::new();
                let mut at = tip.as_str();
                while at != base {
                    let Some(&j) = parent_of.get(at) else {
                        return Err(self.fail_doc("tip", format!("link `{tip}` is not below the base link `{base}`")));
                    };
                    path.push(j);
                    at = urdf.joints[j].parent.link.as_str();
                }
                path.reverse();
                path
            }
            None => {
                let mut path = Vec::new();
                let mut at = base.clone();
                loop {
                    let branches: Vec<usize> = children(&at).into_iter().filter(|&j| carries_motion(j)).collect();
                    match branches.as_slice() {
                        [] => break,
                        [j] => {
                            path.push(*j);
                            at = urdf.joints[*j].child.link.clone();
                        }
                        many => {
                            let names: Vec<&str> = many.iter().map(|&j| urdf.joints[j].name.as_str()).collect();
                            return Err(self.fail(
                                "link",
                                &at,
                                format!(
                                    "the tree branches here into {} chains with movable joints (through joints {}); \
                                     say which link is the arm's `tip` in a TOML robot file (branches off the chain are \
                                     merged rigidly at q = 0), or `lock` the joints of the others",
                                    many.len(),
                                    names.join(", ")
                                ),
                            ));
                        }
                    }
                }
                path
            }
        };
        let on_path: HashSet<usize> = path.iter().copied().collect();
        if !path.iter().any(|&j| movable(j)) {
            return Err(self.fail_doc(
                "(document)",
                format!("no movable joint between the base `{base}` and the tip: there is no arm to control"),
            ));
        }
        for &j in &path {
            let joint = &urdf.joints[j];
            if movable(j) && joint.mimic.is_some() {
                return Err(self.fail(
                    "joint",
                    &joint.name,
                    "a mimic joint on the arm's chain is not supported (its coordinate is not free); `lock` it, or cut the \
                     chain before it with `tip`"
                        .into(),
                ));
            }
        }

        // Walk the chain: each movable joint starts a link; fixed and locked joints fold into the
        // next origin; every rigid body (on the chain or off it) merges into the moving link it
        // rides on.
        let mut out: Vec<Link> = Vec::new();
        let mut merges: Vec<Vec<Merge<'a>>> = Vec::new();
        let mut cut = UrdfCut {
            file: self.file.into(),
            base: base.clone(),
            snap_angles: self.options.snap_angles,
            ..UrdfCut::default()
        };
        cut.locked = self.options.lock.clone();
        // Placement of the current chain link's frame in the current moving link's (or the base's) frame.
        let mut pending = Placement::identity();
        let mut at = base.clone();
        for (step, &j) in path.iter().enumerate() {
            let joint = &urdf.joints[j];
            // Branches off the chain at `at`.
            for b in children(&at).into_iter().filter(|b| !on_path.contains(b)) {
                self.merge_subtree(b, &pending, &mut merges, &mut out, &mut cut, &movable, &children)?;
            }
            let origin = self.placement(&joint.origin, &format!("joint {} origin", joint.name))?;
            if movable(j) {
                let link = self.moving_link(joint, pending.then(&origin))?;
                out.push(link);
                merges.push(Vec::new());
                pending = Placement::identity();
            } else {
                pending = pending.then(&origin);
            }
            let child = links[joint.child.link.as_str()];
            if let Some(m) = merges.last_mut() {
                m.push(Merge { link: child, placement: pending });
                if !movable(j) {
                    cut.merged.push((child.name.clone(), out.last().map(|l| l.name.clone()).unwrap_or_default()));
                }
            }
            at = joint.child.link.clone();
            if step + 1 == path.len() {
                for b in children(&at) {
                    self.merge_subtree(b, &pending, &mut merges, &mut out, &mut cut, &movable, &children)?;
                }
            }
        }
        cut.tip = at;
        for (k, (link, bodies)) in out.iter_mut().zip(&merges).enumerate() {
            let mut total = [0.0; PARAMS_PER_LINK];
            for body in bodies {
                let p = self.body_params(body)?;
                for (t, x) in total.iter_mut().zip(p.0) {
                    *t += x;
                }
            }
            link.inertia = InertialParams(total);
            let own = &bodies[0].link.name;
            if link.inertia.0.iter().all(|&x| x == 0.0) {
                let reason = if self.places.with_inertial.contains(own) {
                    "has zero mass and inertia, and nothing with mass is attached to it".to_string()
                } else {
                    "has no <inertial>, and nothing with mass is attached to it".to_string()
                };
                return Err(self.fail(
                    "link",
                    own,
                    format!(
                        "the link moved by joint `{}` (joint {} of the arm) {reason}: its joint would move no mass",
                        link.joint_name,
                        k + 1
                    ),
                ));
            }
        }
        cut.folded = self.folded.take();
        Ok(Robot { name: self.options.name.clone(), gravity: self.options.gravity, links: out, urdf: Some(cut) })
    }

    /// Merges the subtree hanging from joint `b` (held at 0) into the current moving link, with
    /// `base` the placement of its parent link in that link's frame. Off the arm (before the
    /// first movable joint) the bodies belong to the fixed base and are only checked.
    #[allow(clippy::too_many_arguments)]
    fn merge_subtree(
        &self,
        b: usize,
        base: &Placement,
        merges: &mut [Vec<Merge<'a>>],
        out: &mut [Link],
        cut: &mut UrdfCut,
        movable: &dyn Fn(usize) -> bool,
        children: &dyn Fn(&str) -> Vec<usize>,
    ) -> Result<(), ModelError> {
        let urdf = self.urdf;
        let mut stack = vec![(b, *base)];
        while let Some((j, parent)) = stack.pop() {
            let joint = &urdf.joints[j];
            let origin = self.placement(&joint.origin, &format!("joint {} origin", joint.name))?;
            let placement = parent.then(&origin);
            if movable(j) && !cut.locked.contains(&joint.name) {
                cut.locked.push(joint.name.clone());
            }
            let child = urdf.links.iter().find(|l| l.name == joint.child.link).expect("joint ends were checked");
            if let (Some(m), Some(owner)) = (merges.last_mut(), out.last()) {
                m.push(Merge { link: child, placement });
                cut.merged.push((child.name.clone(), owner.name.clone()));
            }
            for c in children(&child.name) {
                stack.push((c, placement));
            }
        }
        Ok(())
    }

    /// A moving link from movable joint `joint`, whose frame is placed by `origin` at q = 0.
    fn moving_link(&self, joint: &urdf_rs::Joint, origin: Placement) -> Result<Link, ModelError> {
        let axis = check_axis(*joint.axis.xyz).map_err(|reason| self.fail("joint", &joint.name, reason))?;
        let kind = match joint.joint_type {
            UrdfJoint::Prismatic => JointType::Prismatic,
            _ => JointType::Revolute,
        };
        let l = &joint.limit;
        let q = (joint.joint_type != UrdfJoint::Continuous
            && l.lower.is_finite()
            && l.upper.is_finite()
            && l.lower < l.upper)
            .then_some([l.lower, l.upper]);
        let positive = |x: f64| (x.is_finite() && x > 0.0).then_some(x);
        Ok(Link {
            name: joint.child.link.clone(),
            joint_name: joint.name.clone(),
            joint: kind,
            geometry: Geometry::Joint { origin, axis },
            inertia: InertialParams([0.0; PARAMS_PER_LINK]),
            limits: Limits { q, qd: positive(l.velocity), tau: positive(l.effort) },
        })
    }

    /// A URDF `<origin>` as a placement, angles near multiples of π/2 folded (and recorded).
    fn placement(&self, pose: &urdf_rs::Pose, place: &str) -> Result<Placement, ModelError> {
        let element = place.split(" origin").next().unwrap_or(place);
        let (kind, name) = element.split_once(' ').unwrap_or(("joint", element));
        let kind = if kind == "link" { "link" } else { "joint" };
        let xyz = Vector3::from(*pose.xyz);
        if let Some(x) = xyz.iter().find(|x| !x.is_finite() || x.abs() > MAX_LENGTH) {
            return Err(self.fail(
                kind,
                name,
                format!("origin xyz component {x} is not a finite length within {MAX_LENGTH:e} m"),
            ));
        }
        let mut sc = [(0.0, 1.0); 3];
        for (i, &angle) in pose.rpy.iter().enumerate() {
            if !angle.is_finite() {
                return Err(self.fail(kind, name, format!("origin rpy[{i}] = {angle} is not a finite angle")));
            }
            let quarters = (angle / std::f64::consts::FRAC_PI_2).round();
            let off = (angle - quarters * std::f64::consts::FRAC_PI_2).abs();
            sc[i] = if off <= self.options.snap_angles {
                if angle != 0.0 {
                    self.folded.borrow_mut().push(FoldedAngle {
                        place: format!("{place} rpy[{i}]"),
                        value: angle,
                        quarter_turns: quarters as i64,
                    });
                }
                match (quarters as i64).rem_euclid(4) {
                    0 => (0.0, 1.0),
                    1 => (1.0, 0.0),
                    2 => (0.0, -1.0),
                    _ => (-1.0, 0.0),
                }
            } else {
                angle.sin_cos()
            };
        }
        Ok(Placement { rotation: rpy_rotation(sc), xyz })
    }

    /// The ten parameters of a merged body, in the moving link's frame.
    fn body_params(&self, body: &Merge<'_>) -> Result<InertialParams, ModelError> {
        let link = body.link;
        if !self.places.with_inertial.contains(&link.name) {
            return Ok(InertialParams([0.0; PARAMS_PER_LINK]));
        }
        let inertial = &link.inertial;
        let frame = self.placement(&inertial.origin, &format!("link {} inertial origin", link.name))?;
        let i = &inertial.inertia;
        let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        let mass = inertial.mass.value;
        let com = frame.xyz;
        check_bounds(mass, &com, &tensor)
            .map_err(|(_, reason)| self.fail("link", &link.name, format!("<inertial>: {reason}")))?;
        check_inertia_tensor(&tensor, false)
            .map_err(|reason| self.fail("link", &link.name, format!("<inertial>: {reason}")))?;
        // About the centre of mass, in the link's axes, then in the moving link's frame.
        let ic_link = frame.rotation * tensor * frame.rotation.transpose();
        let r = body.placement.rotation;
        let ic = r * ic_link * r.transpose();
        let c = body.placement.point(&com);
        Ok(from_mass_com_inertia(mass, &c, &ic))
    }
}

/// `Rz(yaw)·Ry(pitch)·Rx(roll)` from the `(sin, cos)` of roll, pitch and yaw (URDF's fixed-axis
/// roll–pitch–yaw).
pub fn rpy_rotation(sc: [(f64, f64); 3]) -> Matrix3<f64> {
    let [(sr, cr), (sp, cp), (sy, cy)] = sc;
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

fn type_name(t: &UrdfJoint) -> &'static str {
    match t {
        UrdfJoint::Revolute => "revolute",
        UrdfJoint::Continuous => "continuous",
        UrdfJoint::Prismatic => "prismatic",
        UrdfJoint::Fixed => "fixed",
        UrdfJoint::Floating => "floating",
        UrdfJoint::Planar => "planar",
        UrdfJoint::Spherical => "spherical",
    }
}
