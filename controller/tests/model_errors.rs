//! Bad robot files give errors that name the file, the place, the field and the reason.

use arcgen_controller::model::{ModelError, Robot};

const GOOD_LINK: &str = "[[links]]\nd = 0.1\na = 0.2\nalpha = 0.0\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\ninertia = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]\n";

fn file(links: &str) -> String {
    format!("name = \"bad\"\ngravity = [0.0, 0.0, -9.81]\n{links}")
}

/// Parses `text` and returns the rendered error, asserting it is an `Invalid` naming `field`.
fn error(text: &str, field: &str) -> String {
    let err = Robot::from_toml(text, "robots/bad.toml").expect_err("file should be rejected");
    let msg = err.to_string();
    match &err {
        ModelError::Invalid { field: f, .. } => assert_eq!(f, field, "wrong field in: {msg}"),
        other => panic!("unexpected error {other:?}"),
    }
    assert!(msg.starts_with("robots/bad.toml"), "file not named: {msg}");
    msg
}

#[test]
fn good_file_parses() {
    let r = Robot::from_toml(&file(&GOOD_LINK.repeat(2)), "good.toml").unwrap();
    assert_eq!(r.dof(), 2);
    assert_eq!(r.params()[9], 1.0);
}

#[test]
fn unknown_field() {
    let msg = error(&file(&GOOD_LINK.replace("a = 0.2", "a = 0.2\nlenght = 3.0")), "links[0].lenght");
    assert!(msg.contains("unknown field `lenght`"), "{msg}");
    assert!(msg.starts_with("robots/bad.toml:6:"), "no line/column: {msg}");
}

#[test]
fn missing_field() {
    let msg = error(&file(&GOOD_LINK.replace("d = 0.1\n", "")), "links[0]");
    assert!(msg.contains("missing field `d`"), "{msg}");
    let msg = error(&file(&GOOD_LINK.replace("mass = 1.0\n", "")), "links[0]");
    assert!(msg.contains("missing mass"), "{msg}");
    let msg = error(&format!("gravity = [0.0, 0.0, -9.81]\n{GOOD_LINK}"), "(document)");
    assert!(msg.contains("missing field `name`"), "{msg}");
}

#[test]
fn wrong_type() {
    let msg = error(&file(&GOOD_LINK.replace("mass = 1.0", "mass = \"heavy\"")), "links[0].mass");
    assert!(msg.contains("invalid type"), "{msg}");
    let msg = error(&file(&GOOD_LINK.replace("com = [0.0, 0.0, 0.0]", "com = [0.0, 0.0]")), "links[0].com");
    assert!(msg.contains("3"), "{msg}");
}

#[test]
fn negative_mass() {
    let text = file(&format!("{GOOD_LINK}{}", GOOD_LINK.replace("mass = 1.0", "mass = -2.0")));
    let msg = error(&text, "links[1].mass");
    assert!(msg.contains("negative"), "{msg}");
    assert!(msg.starts_with("robots/bad.toml:14:8:"), "{msg}");
}

#[test]
fn inertia_not_symmetric() {
    let bad = GOOD_LINK.replace("[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]", "[[0.1, 0.05, 0.0], [0.0, 0.1, 0.0]");
    let msg = error(&file(&bad), "links[0].inertia");
    assert!(msg.contains("not symmetric"), "{msg}");
}

#[test]
fn inertia_not_positive_semidefinite() {
    let bad = GOOD_LINK.replace("[0.0, 0.0, 0.1]]", "[0.0, 0.0, -0.1]]");
    let msg = error(&file(&bad), "links[0].inertia");
    assert!(msg.contains("not positive semi-definite"), "{msg}");
}

#[test]
fn inertia_violates_triangle_inequality() {
    let bad = GOOD_LINK.replace("[0.0, 0.0, 0.1]]", "[0.0, 0.0, 0.3]]");
    let msg = error(&file(&bad), "links[0].inertia");
    assert!(msg.contains("triangle inequality") && msg.contains("allow_nonphysical"), "{msg}");
    // The explicit waiver accepts it (PSD still checked).
    let waived = bad.replace("[[links]]\n", "[[links]]\nallow_nonphysical = true\n");
    assert!(Robot::from_toml(&file(&waived), "ok.toml").is_ok());
}

#[test]
fn ten_parameters_checked_too() {
    let link = "[[links]]\nd = 0.0\na = 1.0\nparams = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0]\n";
    let msg = error(&file(link), "links[0].params");
    assert!(msg.contains("massless link cannot have a first moment"), "{msg}");
    let both =
        GOOD_LINK.replace("mass = 1.0", "mass = 1.0\nparams = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]");
    let msg = error(&file(&both), "links[0].params");
    assert!(msg.contains("not both"), "{msg}");
}

#[test]
fn non_finite_numbers() {
    let msg = error(&file(&GOOD_LINK.replace("a = 0.2", "a = nan")), "links[0].a");
    assert!(msg.contains("not a finite number"), "{msg}");
    let msg = error(&file(&GOOD_LINK.replace("com = [0.0, 0.0, 0.0]", "com = [0.0, inf, 0.0]")), "links[0].com");
    assert!(msg.contains("element 1 is not a finite number"), "{msg}");
    let msg = error(&file(GOOD_LINK).replace("-9.81", "-inf"), "gravity");
    assert!(msg.contains("not a finite number"), "{msg}");
}

#[test]
fn zero_links() {
    let msg = error("name = \"bad\"\ngravity = [0.0, 0.0, -9.81]\nlinks = []\n", "links");
    assert!(msg.contains("at least one link"), "{msg}");
    let msg = error("name = \"bad\"\ngravity = [0.0, 0.0, -9.81]\n", "links");
    assert!(msg.contains("give the DH table as `[[links]]` tables, or `urdf = "), "{msg}");
}

#[test]
fn arrays_have_exact_lengths() {
    // Extra elements used to be dropped silently; every fixed-size array now says what it needs.
    let cases = [
        (
            file(GOOD_LINK).replace("[0.0, 0.0, -9.81]", "[0.0, 0.0, -9.81, 1.0]"),
            "gravity",
            "exactly 3 numbers, found 4",
        ),
        (file(&GOOD_LINK.replace("com = [0.0, 0.0, 0.0]", "com = [0.0, 0.0, 0.0, 0.0]")), "links[0].com", "exactly 3"),
        (
            file(&GOOD_LINK.replace("[0.0, 0.0, 0.1]]", "[0.0, 0.0, 0.1, 0.0]]")),
            "links[0].inertia",
            "3×3 table [[..3], [..3], [..3]], found rows of lengths [3, 3, 4]",
        ),
        (file(&GOOD_LINK.replace("[0.0, 0.1, 0.0], ", "")), "links[0].inertia", "found rows of lengths [3, 3]"),
        (
            file(&format!("{GOOD_LINK}limits = {{ q = [-1.0, 0.5, 99.0] }}\n")),
            "links[0].limits.q",
            "exactly 2 numbers, found 3",
        ),
        (
            file("[[links]]\nd = 0.0\na = 1.0\nparams = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 5.0]\n"),
            "links[0].params",
            "exactly 10 numbers, found 11",
        ),
    ];
    for (text, field, what) in cases {
        let msg = error(&text, field);
        assert!(msg.contains(what), "{msg}");
        assert!(
            msg.starts_with("robots/bad.toml:") && msg.split(':').nth(1).unwrap().parse::<usize>().is_ok(),
            "{msg}"
        );
    }
}

#[test]
fn absurd_values_are_refused_before_they_overflow() {
    let cases = [
        (GOOD_LINK.replace("mass = 1.0", "mass = 1e308"), "links[0].mass", "mass 1e308 exceeds 1e6 kg"),
        (GOOD_LINK.replace("com = [0.0, 0.0, 0.0]", "com = [1e200, 0.0, 0.0]"), "links[0].com", "exceeds 1e3 m"),
        (
            GOOD_LINK.replace("mass = 1.0", "mass = 1e300").replace("com = [0.0, 0.0, 0.0]", "com = [1e10, 0.0, 0.0]"),
            "links[0].mass",
            "exceeds 1e6 kg",
        ),
        (GOOD_LINK.replace("[[0.1, 0.0", "[[1e300, 0.0"), "links[0].inertia", "exceeds 1e9 kg·m²"),
        (GOOD_LINK.replace("a = 0.2", "a = 1e5"), "links[0].a", "length 100000 m exceeds 1e3 m"),
        (
            "[[links]]\nd = 0.0\na = 1.0\nparams = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e300]\n".into(),
            "links[0].params",
            "exceeds 1e6 kg",
        ),
    ];
    for (link, field, what) in cases {
        let msg = error(&file(&link), field);
        assert!(msg.contains(what), "{msg}");
    }
    let msg = error(&file(GOOD_LINK).replace("-9.81", "-1e5"), "gravity");
    assert!(msg.contains("exceeds 1e3 m/s²"), "{msg}");
}

#[test]
fn a_missing_inertial_field_points_at_its_link() {
    let text = file(&format!("{GOOD_LINK}{}", GOOD_LINK.replace("com = [0.0, 0.0, 0.0]\n", "")));
    let msg = error(&text, "links[1]");
    assert!(msg.starts_with("robots/bad.toml:10:1: links[1]: missing com"), "{msg}");
}

#[test]
fn bad_limits_and_angles() {
    let msg = error(&file(&format!("{GOOD_LINK}limits = {{ q = [1.0, -1.0] }}\n")), "links[0].limits.q");
    assert!(msg.contains("not below"), "{msg}");
    let msg = error(&file(&GOOD_LINK.replace("alpha = 0.0", "alpha = 0.0\nalpha_deg = 90.0")), "links[0].alpha_deg");
    assert!(msg.contains("not both"), "{msg}");
    let msg = error(&file(GOOD_LINK).replace("\"bad\"", "\"Bad Robot\""), "name");
    assert!(msg.contains("lowercase"), "{msg}");
}

#[test]
fn toml_syntax_error_has_location() {
    let msg = error("name = \"bad\"\ngravity = [0.0, 0.0,\n", "(document)");
    assert!(msg.starts_with("robots/bad.toml:"), "{msg}");
}

#[test]
fn missing_file_is_io_error() {
    let err = Robot::from_file("robots/does_not_exist.toml").unwrap_err();
    assert!(matches!(err, ModelError::Io { .. }));
    assert!(err.to_string().starts_with("robots/does_not_exist.toml: cannot read"), "{err}");
}
