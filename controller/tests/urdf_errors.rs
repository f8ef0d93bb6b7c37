//! Malformed URDF arms give errors that name the file, the element (with line:column), and the
//! reason; each case's whole message is checked.

use std::path::Path;

use arcgen_controller::model::Robot;
use arcgen_controller::model::urdf::{Options, import};

const INERTIAL: &str = r#"<inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

/// A two-joint arm `base → j1 → l1 → j2 → l2`, with `j2`'s attributes, axis and any extra text.
fn arm(j2_type: &str, axis: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="l1">{INERTIAL}</link>
  <link name="l2">{INERTIAL}</link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
  <joint name="j2" type="{j2_type}">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3" rpy="1.5707963267948966 0 0"/>
    <axis xyz="{axis}"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
{extra}</robot>
"#
    )
}

fn options() -> Options {
    Options::bare(Path::new("robots/arm.urdf")).unwrap()
}

fn error(text: &str) -> String {
    import(text, "robots/arm.urdf", &options()).expect_err("URDF should be rejected").to_string()
}

#[test]
fn a_good_arm_imports_with_its_limits_and_folded_angle() {
    let robot = import(&arm("revolute", "0 1 0", ""), "robots/arm.urdf", &options()).unwrap();
    assert_eq!(robot.name, "arm");
    assert_eq!(robot.joint_names(), ["j1", "j2"]);
    assert_eq!(robot.links[1].limits.q, Some([-1.0, 1.0]));
    assert_eq!(robot.links[1].limits.tau, Some(10.0));
    let cut = robot.urdf.as_ref().unwrap();
    assert_eq!(cut.folded.len(), 1, "the π/2 roll is folded");
    assert_eq!(cut.folded[0].place, "joint j2 origin rpy[0]");
    assert_eq!((cut.base.as_str(), cut.tip.as_str()), ("base", "l2"));
}

#[test]
fn unsupported_joint_types() {
    assert_eq!(
        error(&arm("floating", "0 0 1", "")),
        "robots/arm.urdf:10:3: joint j2: floating joints are not supported: arcgen controls serial arms of revolute, \
         continuous and prismatic joints"
    );
    assert!(
        error(&arm("planar", "0 0 1", ""))
            .starts_with("robots/arm.urdf:10:3: joint j2: planar joints are not supported")
    );
}

#[test]
fn a_mimic_joint_on_the_chain() {
    let text = arm("revolute", "0 0 1", "").replace(
        r#"<axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
</robot>"#,
        r#"<axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/><mimic joint="j1"/>
  </joint>
</robot>"#,
    );
    assert_eq!(
        error(&text),
        "robots/arm.urdf:10:3: joint j2: a mimic joint on the arm's chain is not supported (its coordinate is not free); \
         `lock` it, or cut the chain before it with `tip`"
    );
}

#[test]
fn a_closed_loop() {
    let extra = r#"  <joint name="j3" type="fixed"><parent link="base"/><child link="l2"/></joint>
"#;
    assert_eq!(
        error(&arm("revolute", "0 0 1", extra)),
        "robots/arm.urdf:15:3: joint j3: link `l2` is already the child of joint `j2`: the URDF has a closed loop, and \
         arcgen needs a tree"
    );
}

#[test]
fn a_moving_link_without_mass() {
    let text =
        arm("revolute", "0 0 1", "").replace(&format!(r#"<link name="l2">{INERTIAL}</link>"#), r#"<link name="l2"/>"#);
    assert_eq!(
        error(&text),
        "robots/arm.urdf:5:3: link l2: the link moved by joint `j2` (joint 2 of the arm) has no <inertial>, and nothing with \
         mass is attached to it: its joint would move no mass"
    );
}

#[test]
fn a_massless_link_carried_by_a_heavy_one_is_fine() {
    let extra = format!(
        r#"  <link name="tool">{INERTIAL}</link>
  <joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/></joint>
"#
    );
    let text = arm("revolute", "0 0 1", &extra)
        .replace(&format!(r#"<link name="l2">{INERTIAL}</link>"#), r#"<link name="l2"/>"#);
    let robot = import(&text, "robots/arm.urdf", &options()).unwrap();
    assert_eq!(robot.links[1].inertia.mass(), 1.0, "the tool's mass is merged into l2");
}

#[test]
fn a_non_unit_axis() {
    assert_eq!(
        error(&arm("revolute", "0 0 2", "")),
        "robots/arm.urdf:10:3: joint j2: axis [0.0, 0.0, 2.0] has length 2, not 1; write the unit vector (e.g. [0.0, 0.0, 1.0])"
    );
}

#[test]
fn malformed_xml_and_dangling_references() {
    let msg = error(&arm("revolute", "0 0 1", "").replace("</robot>", ""));
    assert!(msg.starts_with("robots/arm.urdf:"), "{msg}");
    assert!(msg.contains("(document): not well-formed XML"), "{msg}");
    let extra = r#"  <joint name="j3" type="fixed"><parent link="l2"/><child link="nowhere"/></joint>
"#;
    assert_eq!(
        error(&arm("revolute", "0 0 1", extra)),
        "robots/arm.urdf:15:3: joint j3: refers to link `nowhere`, which the file does not define"
    );
}

#[test]
fn an_ambiguous_tree_asks_for_a_tip() {
    let extra = format!(
        r#"  <link name="finger">{INERTIAL}</link>
  <joint name="jf" type="prismatic"><parent link="l1"/><child link="finger"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
"#
    );
    let text = arm("revolute", "0 0 1", &extra);
    assert_eq!(
        error(&text),
        "robots/arm.urdf:4:3: link l1: the tree branches here into 2 chains with movable joints (through joints j2, jf); say \
         which link is the arm's `tip` in a TOML robot file (branches off the chain are merged rigidly at q = 0), or `lock` \
         the joints of the others"
    );
    // With a tip, the other branch is merged at q = 0; with a lock, the chain is unambiguous.
    let tipped = import(&text, "robots/arm.urdf", &Options { tip: Some("l2".into()), ..options() }).unwrap();
    assert_eq!(tipped.dof(), 2);
    assert_eq!(tipped.links[0].inertia.mass(), 2.0, "the finger rides on l1");
    assert_eq!(tipped.urdf.as_ref().unwrap().locked, ["jf"]);
    let locked = import(&text, "robots/arm.urdf", &Options { lock: vec!["jf".into()], ..options() }).unwrap();
    assert_eq!(locked.links, tipped.links);
}

#[test]
fn bad_cut_options() {
    let text = arm("revolute", "0 0 1", "");
    let with = |o: Options| import(&text, "robots/arm.urdf", &o).unwrap_err().to_string();
    assert_eq!(
        with(Options { tip: Some("hand".into()), ..options() }),
        "robots/arm.urdf: tip: link `hand` is not in the URDF"
    );
    assert_eq!(
        with(Options { base: Some("l2".into()), tip: Some("l1".into()), ..options() }),
        "robots/arm.urdf: tip: link `l1` is not below the base link `l2`"
    );
    assert_eq!(
        with(Options { lock: vec!["j9".into()], ..options() }),
        "robots/arm.urdf: lock: joint `j9` is not in the URDF"
    );
    assert_eq!(
        with(Options { lock: vec!["j1".into(), "j2".into()], ..options() }),
        "robots/arm.urdf: (document): no movable joint between the base `base` and the tip: there is no arm to control"
    );
}

#[test]
fn a_bare_urdf_needs_a_robot_name_for_a_file_name() {
    let err = Options::bare(Path::new("robots/My Arm.urdf")).unwrap_err().to_string();
    assert_eq!(
        err,
        "robots/My Arm.urdf: (file name): a bare URDF robot is named after its file, and `My Arm` is not a robot name \
         (lowercase letters, digits and `_`, starting with a letter); rename the file or point a TOML robot file at it"
    );
    assert_eq!(Options::bare(Path::new("robots/ur5-e.urdf")).unwrap().name, "ur5_e");
}

#[test]
fn a_toml_file_names_its_urdf_relative_to_itself() {
    let dir = std::env::temp_dir().join(format!("arcgen-urdf-toml-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("urdf")).unwrap();
    std::fs::write(dir.join("urdf/arm.urdf"), arm("revolute", "0 1 0", "")).unwrap();
    std::fs::write(dir.join("myarm.toml"), "name = \"myarm\"\nurdf = \"urdf/arm.urdf\"\ngravity = [0.0, -9.81, 0.0]\n")
        .unwrap();
    let robot = Robot::from_file(dir.join("myarm.toml")).unwrap();
    assert_eq!((robot.name.as_str(), robot.dof(), robot.gravity.y), ("myarm", 2, -9.81));
    std::fs::write(dir.join("lost.toml"), "name = \"lost\"\nurdf = \"urdf/none.urdf\"\n").unwrap();
    let err = Robot::from_file(dir.join("lost.toml")).unwrap_err().to_string();
    assert!(err.starts_with(&format!("{}: cannot read robot file:", dir.join("urdf/none.urdf").display())), "{err}");
    std::fs::write(dir.join("mixed.toml"), "name = \"mixed\"\nurdf = \"urdf/arm.urdf\"\nconvention = \"standard\"\n")
        .unwrap();
    let err = Robot::from_file(dir.join("mixed.toml")).unwrap_err().to_string();
    assert!(err.ends_with("mixed.toml:3:14: convention: `convention` is for DH tables, not URDF"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
