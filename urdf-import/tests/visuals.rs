//! `<visual>` (issue 27): the reference robot's shapes are read for viewers and change nothing
//! the dynamics see; each shape sits in the carrier's link frame; bad shapes are named.

use urdf_import::{parse_urdf, parse_visuals, to_rust_source, Geometry, ImportOptions};

const GOOD: &str = include_str!("../../models/sms20.urdf");

/// The URDF text without its `<visual>` elements and top-level `<material>` elements (cut out
/// by their byte ranges in the parsed document).
fn without_visuals(text: &str) -> String {
    let doc = roxmltree::Document::parse(text).unwrap();
    let mut cuts: Vec<std::ops::Range<usize>> = doc
        .descendants()
        .filter(|n| {
            n.has_tag_name("visual")
                || (n.has_tag_name("material")
                    && n.parent().is_some_and(|p| p.has_tag_name("robot")))
        })
        .map(|n| n.range())
        .collect();
    cuts.sort_by_key(|r| std::cmp::Reverse(r.start));
    let mut s = text.to_string();
    for r in cuts {
        s.replace_range(r, "");
    }
    s
}

#[test]
fn visuals_change_neither_the_description_nor_the_flight_constant() {
    let bare = without_visuals(GOOD);
    assert!(!bare.contains("<visual") && GOOD.contains("<visual"));
    let with = parse_urdf(GOOD).unwrap();
    let without = parse_urdf(&bare).unwrap();
    assert_eq!(with, without);
    // What controller/build.rs generates from the file (flight options, as it reads them).
    let flight = ImportOptions::flight(urdf_import::ToolSelection::All, "test");
    let a = urdf_import::parse_urdf_with(GOOD, &flight).unwrap();
    let b = urdf_import::parse_urdf_with(&bare, &flight).unwrap();
    assert_eq!(
        to_rust_source(&a, "SMS20", "models/sms20.urdf"),
        to_rust_source(&b, "SMS20", "models/sms20.urdf")
    );
}

#[test]
fn reference_robot_shapes_hang_on_their_links() {
    let d = parse_urdf(GOOD).unwrap();
    let v = parse_visuals(GOOD).unwrap();
    let index = |link: &str| d.joints.iter().position(|j| j.link == link);
    for s in &v {
        assert!(s.rgba.is_some(), "{} {} has a colour", s.link, s.name);
        match s.link.as_str() {
            // Tool frames are welded to joint 7's link: their shapes move with it, offset by
            // the tool placement (0.12 m along -z).
            "r_tool" | "l_tool" => {
                let carrier = index(&s.link.replace("tool", "link7"));
                assert_eq!(s.carrier, carrier);
                assert_eq!(s.origin.p, [0.0, 0.0, -0.12]);
            }
            link => assert_eq!(s.carrier, index(link), "{link}"),
        }
    }
    let base: Vec<&str> = v
        .iter()
        .filter(|s| s.link == "base")
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(base.len(), 7, "{base:?}");
    // The base box is the uniform box with the base's principal inertia (to rounding).
    let body = v.iter().find(|s| s.name == "body").unwrap();
    let Geometry::Box { size: [a, b, c] } = body.geometry else {
        panic!("{:?}", body.geometry)
    };
    let m = 890.0;
    let i = [
        m * (b * b + c * c),
        m * (a * a + c * c),
        m * (a * a + b * b),
    ]
    .map(|x| x / 12.0);
    for (got, want) in i.iter().zip([98.0, 130.0, 179.0]) {
        assert!((got - want).abs() / want < 0.01, "{i:?}");
    }
    // A post's cylinder axis (z of its frame, rpy = (0, pi/2, 0)) points along the base's x.
    let post = v.iter().find(|s| s.name == "right_shoulder_post").unwrap();
    let z_axis = [
        post.origin.r[0][2],
        post.origin.r[1][2],
        post.origin.r[2][2],
    ];
    assert!(
        (z_axis[0] - 1.0).abs() < 1e-15 && z_axis[1].abs() < 1e-15,
        "{z_axis:?}"
    );
}

fn with_visual(geometry: &str) -> String {
    GOOD.replacen(
        "<link name=\"virtual_1\"/>",
        &format!("<link name=\"virtual_1\"><visual name=\"v\"><geometry>{geometry}</geometry></visual></link>"),
        1,
    )
}

fn error_of(text: &str) -> String {
    match parse_visuals(text) {
        Ok(v) => panic!("expected an error, got {} visuals", v.len()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_shapes_are_named() {
    let e = error_of(&with_visual(r#"<mesh filename="package://x/base.stl"/>"#));
    assert!(
        e.contains("link 'virtual_1' <visual> 'v'") && e.contains("mesh"),
        "{e}"
    );
    let e = error_of(&with_visual(r#"<cylinder radius="0.1" length="-1"/>"#));
    assert!(e.contains("<cylinder length>") && e.contains("-1"), "{e}");
    let e = error_of(&with_visual(r#"<box size="1 1"/>"#));
    assert!(e.contains("<box size>") && e.contains("3 numbers"), "{e}");
    let e = error_of(&with_visual(r#"<sphere/>"#));
    assert!(
        e.contains("<sphere radius>") && e.contains("missing"),
        "{e}"
    );
    let e = error_of(&with_visual(r#"<sphere radius="1"/><box size="1 1 1"/>"#));
    assert!(e.contains("2 shapes"), "{e}");
    let e = error_of(&GOOD.replacen(
        r#"<material name="joint"/>"#,
        r#"<material name="chrome"/>"#,
        1,
    ));
    assert!(e.contains("'chrome'") && e.contains("r_link1"), "{e}");
    let e = error_of(&GOOD.replacen("0.55 0.57 0.60 1", "0.55 0.57 1.60 1", 1));
    assert!(e.contains("'structure'") && e.contains("[0, 1]"), "{e}");
    // The dynamics still read such a file: the visual is not theirs.
    assert!(parse_urdf(&with_visual(r#"<mesh filename="x.stl"/>"#)).is_ok());
}
