//! Unsupported or broken URDF content is an error that names the element and the field.

use urdf_import::parse_urdf;

const GOOD: &str = include_str!("../../models/sms20.urdf");

fn error_of(text: &str) -> String {
    match parse_urdf(text) {
        Ok(d) => panic!(
            "expected an error, got a model with {} joints",
            d.joints.len()
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn reference_robot_imports_in_readme_order() {
    let d = parse_urdf(GOOD).unwrap();
    let names: Vec<&str> = d.joints.iter().map(|j| j.name.as_str()).collect();
    let mut expect = vec![
        "base_px", "base_py", "base_pz", "base_rx", "base_ry", "base_rz",
    ];
    let arm = |side: &'static str| (1..=7).map(move |k| format!("{side}_joint{k}"));
    let arms: Vec<String> = arm("r").chain(arm("l")).collect();
    expect.extend(arms.iter().map(|s| s.as_str()));
    assert_eq!(names, expect);
    assert_eq!(
        d.tools.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        ["r_tool", "l_tool"]
    );
    // Table B.7 masses: base 890 kg, each arm 7.96 kg.
    let total: f64 = d.joints.iter().map(|j| j.mass).sum();
    assert!(
        (total - (890.0 + 2.0 * 7.96)).abs() < 1e-9,
        "total mass {total}"
    );
    // Shoulder screw of the right arm at home: axis y through (0.75, -0.25, 0.2): v = -w x p.
    let s = d.joints[6].screw_home;
    let expect = [0.0, 1.0, 0.0, -0.2, 0.0, 0.75];
    for k in 0..6 {
        assert!((s[k] - expect[k]).abs() < 1e-15, "{s:?}");
    }
}

#[test]
fn floating_joint_is_rejected_by_name() {
    let bad = GOOD.replacen(
        r#"name="base_px" type="prismatic""#,
        r#"name="base_px" type="floating""#,
        1,
    );
    let e = error_of(&bad);
    assert!(
        e.contains("joint 'base_px'") && e.contains("floating"),
        "{e}"
    );
}

#[test]
fn planar_joint_is_rejected_by_name() {
    let bad = GOOD.replacen(
        r#"name="r_joint4" type="continuous""#,
        r#"name="r_joint4" type="planar""#,
        1,
    );
    let e = error_of(&bad);
    assert!(
        e.contains("joint 'r_joint4'") && e.contains("planar"),
        "{e}"
    );
}

#[test]
fn closed_loop_is_rejected_by_name() {
    // A second joint onto r_link3 closes a loop.
    let extra = r#"<joint name="loop" type="continuous"><parent link="l_link7"/><child link="r_link3"/></joint></robot>"#;
    let e = error_of(&GOOD.replace("</robot>", extra));
    assert!(
        e.contains("joint 'loop'") && e.contains("closed loop"),
        "{e}"
    );
}

#[test]
fn massless_moving_leaf_is_rejected_by_name() {
    let extra = r#"<link name="ghost"/><joint name="ghost_joint" type="revolute"><parent link="r_link7"/><child link="ghost"/><axis xyz="0 0 1"/></joint></robot>"#;
    let e = error_of(&GOOD.replace("</robot>", extra));
    assert!(
        e.contains("link 'ghost'") && e.contains("ghost_joint") && e.contains("singular"),
        "{e}"
    );
}

#[test]
fn non_finite_number_is_rejected_with_field_and_value() {
    let bad = GOOD.replacen(r#"<mass value="890"/>"#, r#"<mass value="inf"/>"#, 1);
    let e = error_of(&bad);
    assert!(
        e.contains("link 'base'") && e.contains("<mass value>") && e.contains("'inf'"),
        "{e}"
    );
    let bad = GOOD.replacen(r#"xyz="0.75 -0.25 0.2""#, r#"xyz="0.75 NaN 0.2""#, 1);
    let e = error_of(&bad);
    assert!(
        e.contains("joint 'r_joint1'") && e.contains("<origin xyz>") && e.contains("NaN"),
        "{e}"
    );
}

#[test]
fn undefined_link_and_bad_axis_are_named() {
    let bad = GOOD.replacen(
        r#"<parent link="r_link3"/>"#,
        r#"<parent link="r_link33"/>"#,
        1,
    );
    let e = error_of(&bad);
    assert!(
        e.contains("joint 'r_joint4'") && e.contains("r_link33"),
        "{e}"
    );
    let bad = GOOD.replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#, 1);
    let e = error_of(&bad);
    assert!(e.contains("<axis xyz>") && e.contains("zero"), "{e}");
}

#[test]
fn fixed_joint_inertia_is_merged_into_the_carrier() {
    // Split r_link7's mass in two: half on the link, half on a welded child at the same CoM.
    let half = GOOD.replacen(r#"<mass value="0.71"/>"#, r#"<mass value="0.355"/>"#, 1).replacen(
        r#"<link name="r_tool">"#,
        r#"<link name="r_tool"><inertial><origin xyz="0 0 0.06"/><mass value="0.355"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        1,
    );
    let a = parse_urdf(GOOD).unwrap();
    let b = parse_urdf(&half).unwrap();
    let (ja, jb) = (&a.joints[12], &b.joints[12]);
    assert!((ja.mass - jb.mass).abs() < 1e-15);
    // r_tool sits 0.12 m below r_link7's frame, so its CoM at +0.06 m in the tool frame is at -0.06 m.
    for k in 0..3 {
        assert!(
            (ja.com[k] - jb.com[k]).abs() < 1e-15,
            "{:?} vs {:?}",
            ja.com,
            jb.com
        );
    }
}
