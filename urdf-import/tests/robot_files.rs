//! What real robot descriptions contain (issue 17): massless frames, many links on fixed joints,
//! non-physical inertias, unexpanded xacro. Each case against an invariant of the import (the
//! same model with and without the frame) or an error that names the element and the reason.

use urdf_import::{parse_urdf, parse_urdf_with, ImportOptions, InertiaCheck, ToolSelection};

const GOOD: &str = include_str!("../../models/sms20.urdf");

fn error_of(text: &str, options: &ImportOptions) -> String {
    match parse_urdf_with(text, options) {
        Ok(d) => panic!(
            "expected an error, got a model with {} joints",
            d.joints.len()
        ),
        Err(e) => e.to_string(),
    }
}

/// The reference robot with `extra` inserted before `</robot>`.
fn with(extra: &str) -> String {
    GOOD.replace("</robot>", &format!("{extra}</robot>"))
}

/// `count` massless frames (`<mass value="0">`, zero inertia) welded to r_link7, as
/// end-effector and sensor frames are in real robot files.
fn frames(count: usize) -> String {
    (0..count)
        .map(|k| {
            format!(
                r#"<link name="frame{k}"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
                <joint name="frame{k}_fixed" type="fixed"><parent link="r_link7"/><child link="frame{k}"/><origin xyz="0 0 0.{k}"/></joint>"#
            )
        })
        .collect()
}

#[test]
fn massless_frames_change_nothing_but_the_tool_list() {
    let a = parse_urdf(GOOD).unwrap();
    let b = parse_urdf(&with(&frames(3))).unwrap();
    assert_eq!(a.joints, b.joints, "a massless welded link adds no inertia");
    let names: Vec<&str> = b.tools.iter().map(|t| t.name.as_str()).collect();
    // Depth-first: the frames hang from r_link7, so they come before the left arm's tool.
    assert_eq!(names, ["r_tool", "frame0", "frame1", "frame2", "l_tool"]);
}

#[test]
fn massless_moving_link_that_carries_mass_is_accepted() {
    // A two-axis wrist with a massless intermediate link: joint w1 moves the massive link below.
    let extra = r#"<link name="mid"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
        <link name="hand"><inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
        <joint name="w1" type="revolute"><parent link="r_tool"/><child link="mid"/><axis xyz="1 0 0"/></joint>
        <joint name="w2" type="revolute"><parent link="mid"/><child link="hand"/><axis xyz="0 1 0"/></joint>"#;
    let d = parse_urdf(&with(extra)).unwrap();
    let w1 = d.joints.iter().find(|j| j.name == "w1").unwrap();
    assert_eq!(w1.mass, 0.0);
    assert_eq!(d.joints.len(), 22);
}

#[test]
fn massless_moving_leaf_is_still_rejected_by_name() {
    let extra = r#"<link name="ghost"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
        <joint name="ghost_joint" type="prismatic"><parent link="r_link7"/><child link="ghost"/><axis xyz="0 0 1"/></joint>"#;
    let e = error_of(&with(extra), &ImportOptions::host());
    assert!(
        e.contains("link 'ghost'") && e.contains("ghost_joint") && e.contains("singular"),
        "{e}"
    );
}

#[test]
fn negative_mass_is_rejected() {
    let bad = GOOD.replacen(r#"<mass value="0.71"/>"#, r#"<mass value="-0.71"/>"#, 1);
    let e = error_of(&bad, &ImportOptions::host());
    assert!(
        e.contains("link 'r_link7'") && e.contains("<mass value>") && e.contains("negative"),
        "{e}"
    );
}

#[test]
fn host_keeps_every_tool_frame_flight_bound_names_the_option() {
    let text = with(&frames(7)); // 2 + 7 = 9 > 8
    let host = parse_urdf(&text).unwrap();
    assert_eq!(host.tools.len(), 9);
    let flight = ImportOptions::flight(ToolSelection::All, "name them in models/x.tools");
    let e = error_of(&text, &flight);
    assert!(
        e.contains("link 'l_tool'")
            && e.contains("tool frame 9 of 9")
            && e.contains("bound of 8")
            && e.contains("models/x.tools"),
        "{e}"
    );
    // Naming the tools to keep fits the bound; the others' inertia is still merged (here: none).
    let named = ImportOptions::flight(
        ToolSelection::Named(vec!["frame3".into(), "r_tool".into()]),
        "-",
    );
    let d = parse_urdf_with(&text, &named).unwrap();
    let names: Vec<&str> = d.tools.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        ["r_tool", "frame3"],
        "walk order, not the order named"
    );
    assert_eq!(d.joints, host.joints);
}

#[test]
fn a_named_tool_that_is_not_a_fixed_link_is_an_error_listing_the_candidates() {
    let options = ImportOptions {
        tools: ToolSelection::Named(vec!["r_link7".into()]),
        ..ImportOptions::host()
    };
    let e = error_of(GOOD, &options);
    assert!(
        e.contains("tool 'r_link7'") && e.contains("r_tool, l_tool"),
        "{e}"
    );
}

#[test]
fn unselected_fixed_link_inertia_is_still_merged() {
    let heavy = GOOD.replacen(
        r#"<link name="r_tool">"#,
        r#"<link name="r_tool"><inertial><mass value="2"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>"#,
        1,
    );
    let all = parse_urdf(&heavy).unwrap();
    let only_left = parse_urdf_with(
        &heavy,
        &ImportOptions {
            tools: ToolSelection::Named(vec!["l_tool".into()]),
            ..ImportOptions::host()
        },
    )
    .unwrap();
    assert_eq!(all.joints, only_left.joints);
    assert!((all.joints[12].mass - (0.71 + 2.0)).abs() < 1e-12);
    assert_eq!(only_left.tools.len(), 1);
}

/// r_link7 with an inertia that is positive definite but breaks the triangle inequality
/// (I_zz > I_xx + I_yy), and one that is not positive semi-definite.
fn non_physical(izz: &str, ixy: &str) -> String {
    let start = GOOD.find(r#"<link name="r_link7">"#).unwrap();
    let at = start + GOOD[start..].find("<inertia ").unwrap();
    let end = at + GOOD[at..].find("/>").unwrap() + 2;
    format!(
        "{}<inertia ixx=\"1e-3\" ixy=\"{ixy}\" ixz=\"0\" iyy=\"1e-3\" iyz=\"0\" izz=\"{izz}\"/>{}",
        &GOOD[..at],
        &GOOD[end..]
    )
}

#[test]
fn non_physical_inertia_is_rejected_or_a_warning_under_the_option() {
    for (text, reason) in [
        (non_physical("3e-3", "0"), "triangle inequality"),
        (non_physical("1e-3", "2e-3"), "not positive semi-definite"),
    ] {
        let e = error_of(&text, &ImportOptions::host());
        assert!(
            e.contains("link 'r_link7'") && e.contains("<inertia>") && e.contains(reason),
            "{e}"
        );
        let flight = ImportOptions::flight(ToolSelection::All, "-");
        assert!(error_of(&text, &flight).contains(reason));
        let lenient = ImportOptions {
            inertia: InertiaCheck::Warn,
            ..ImportOptions::host()
        };
        let d = parse_urdf_with(&text, &lenient).unwrap();
        assert_eq!(d.warnings.len(), 1);
        assert!(
            d.warnings[0].contains("link 'r_link7'") && d.warnings[0].contains(reason),
            "{:?}",
            d.warnings
        );
    }
    // A physical one passes without a warning: a thin rod, I_zz = I_xx + I_yy to 1e-12.
    let rod = non_physical("2.000000000001e-3", "0");
    assert!(parse_urdf(&rod).unwrap().warnings.is_empty());
}

#[test]
fn unexpanded_xacro_is_named_as_such() {
    // As ur3.urdf in example-robot-data: xacro namespace, macros, no robot name.
    let xacro = r#"<?xml version="1.0"?>
<robot xmlns:xacro="http://wiki.ros.org/xacro">
  <xacro:include filename="$(find ur_description)/urdf/ur3.urdf.xacro"/>
  <xacro:ur3_robot prefix="" joint_limited="false"/>
  <link name="world"/>
</robot>"#;
    let e = error_of(xacro, &ImportOptions::host());
    assert!(
        e.contains("<xacro:include> at line 3") && e.contains("unexpanded xacro"),
        "{e}"
    );
    // Without the namespace declaration the XML itself is not well-formed.
    let e = error_of(
        &xacro.replace(r#" xmlns:xacro="http://wiki.ros.org/xacro""#, ""),
        &ImportOptions::host(),
    );
    assert!(e.contains("unexpanded xacro"), "{e}");
    // A xacro expression left in an attribute.
    let e = error_of(
        &GOOD.replacen(r#"<mass value="0.71"/>"#, r#"<mass value="${m7}"/>"#, 1),
        &ImportOptions::host(),
    );
    assert!(
        e.contains("<mass> at line") && e.contains("value") && e.contains("xacro expression"),
        "{e}"
    );
}

#[test]
fn robot_without_a_name_is_not_urdf() {
    let e = error_of(
        &GOOD.replacen(r#"<robot name="sms20">"#, "<robot>", 1),
        &ImportOptions::host(),
    );
    assert!(e.contains("<robot> name") && e.contains("missing"), "{e}");
}

#[test]
fn empty_xacro_expansion_is_named() {
    // ur3.urdf in example-robot-data: xacro's output of a file whose macro was never called.
    let e = error_of(
        "<?xml version=\"1.0\"?>\n<!-- autogenerated by xacro -->\n<robot xmlns:xacro=\"http://wiki.ros.org/xacro\">\n</robot>",
        &ImportOptions::host(),
    );
    assert!(
        e.contains("<robot> name") && e.contains("no <link>") && e.contains("xacro"),
        "{e}"
    );
}
