//! The `<visual>` elements of a URDF, for viewers (`sms-sim view`): each shape in the link frame
//! of the moving joint that carries its link, so that a viewer places it with the controller's
//! forward kinematics (`Data::world_pose`) and nothing else. The dynamics never read these:
//! [`crate::parse_urdf`] ignores `<visual>` (ROS URDF spec, `link/visual`).
//!
//! Supported shapes: box, cylinder (axis along the visual frame's z, centred on its origin, as
//! the URDF spec has it), sphere. A mesh is an error that names the link: a self-contained page
//! has no mesh file to load.

use crate::document::{open_document, robot_element};
use crate::elements::{parse_number, parse_origin};
use crate::math::{compose, Pose};
use crate::{err, link_carriers, ImportError};
use roxmltree::Node;
use std::collections::HashMap;

/// One visual shape of the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// The link whose `<visual>` this is.
    pub link: String,
    /// The visual's `name` attribute, or `visual N` (its index in the link).
    pub name: String,
    /// Index (coordinate order) of the moving joint that carries the link; `None`: the link is
    /// welded to the root link, so the shape is fixed in the world frame.
    pub carrier: Option<usize>,
    /// Pose of the shape's frame in the carrier's link frame (the link's pose in the carrier,
    /// composed with the visual's `<origin>`).
    pub origin: Pose,
    pub geometry: Geometry,
    /// The material's colour (from the visual's own `<material><color>`, or from a top-level
    /// `<material>` of that name), linear RGBA in [0, 1]; `None`: no colour given.
    pub rgba: Option<[f64; 4]>,
}

/// A shape, in metres, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Geometry {
    /// Edge lengths along x, y, z, centred on the origin.
    Box {
        size: [f64; 3],
    },
    /// Axis along z, centred on the origin.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
}

/// Every `<visual>` of the URDF `text`, links in document order, each link's visuals in order.
pub fn parse_visuals(text: &str) -> Result<Vec<Visual>, ImportError> {
    let doc = open_document(text)?;
    let (robot, _) = robot_element(&doc)?;
    let materials = named_materials(robot)?;
    let carriers: HashMap<String, (Option<usize>, Pose)> = link_carriers(robot)?
        .into_iter()
        .map(|(name, joint, pose)| (name, (joint, pose)))
        .collect();
    let mut out = Vec::new();
    for link in robot.children().filter(|n| n.has_tag_name("link")) {
        let lname = link.attribute("name").unwrap_or_default();
        let (carrier, link_pose) = carriers[lname];
        for (k, node) in link
            .children()
            .filter(|n| n.has_tag_name("visual"))
            .enumerate()
        {
            let name = node
                .attribute("name")
                .map_or_else(|| format!("visual {k}"), str::to_string);
            let element = format!("link '{lname}' <visual> '{name}'");
            let origin = match node.children().find(|n| n.has_tag_name("origin")) {
                Some(o) => parse_origin(o, &element)?,
                None => Pose::IDENTITY,
            };
            out.push(Visual {
                link: lname.to_string(),
                geometry: geometry(node, &element)?,
                rgba: visual_colour(node, &materials, &element)?,
                name,
                carrier,
                origin: compose(&link_pose, &origin),
            });
        }
    }
    Ok(out)
}

/// The top-level `<material name><color rgba/></material>` elements (a material without a
/// colour, e.g. a texture only, is left out).
fn named_materials(robot: Node) -> Result<HashMap<String, [f64; 4]>, ImportError> {
    let mut out = HashMap::new();
    for m in robot.children().filter(|n| n.has_tag_name("material")) {
        let Some(name) = m.attribute("name") else {
            continue;
        };
        if let Some(c) = colour(m, &format!("<material> '{name}'"))? {
            out.insert(name.to_string(), c);
        }
    }
    Ok(out)
}

/// The `<color rgba>` inside `material`, each component a number in [0, 1].
fn colour(material: Node, element: &str) -> Result<Option<[f64; 4]>, ImportError> {
    let Some(c) = material.children().find(|n| n.has_tag_name("color")) else {
        return Ok(None);
    };
    let text = c
        .attribute("rgba")
        .ok_or_else(|| err(element, "<color rgba>", "is missing"))?;
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != 4 {
        return Err(err(
            element,
            "<color rgba>",
            format!("value '{text}' must have 4 numbers, has {}", parts.len()),
        ));
    }
    let mut rgba = [0.0; 4];
    for (v, p) in rgba.iter_mut().zip(&parts) {
        *v = parse_number(p, element, "<color rgba>")?;
        if !(0.0..=1.0).contains(v) {
            return Err(err(
                element,
                "<color rgba>",
                format!("value '{text}': each component must be in [0, 1]"),
            ));
        }
    }
    Ok(Some(rgba))
}

/// The visual's colour: its own `<material><color>`, else the top-level material it names.
fn visual_colour(
    visual: Node,
    materials: &HashMap<String, [f64; 4]>,
    element: &str,
) -> Result<Option<[f64; 4]>, ImportError> {
    let Some(m) = visual.children().find(|n| n.has_tag_name("material")) else {
        return Ok(None);
    };
    if let Some(c) = colour(m, element)? {
        return Ok(Some(c));
    }
    match m.attribute("name") {
        None => Ok(None),
        Some(name) => materials.get(name).copied().map(Some).ok_or_else(|| {
            err(
                element,
                "<material name>",
                format!("names material '{name}', which has no colour at the top level"),
            )
        }),
    }
}

/// The one shape inside `<geometry>`, its sizes finite and positive.
fn geometry(visual: Node, element: &str) -> Result<Geometry, ImportError> {
    let g = visual
        .children()
        .find(|n| n.has_tag_name("geometry"))
        .ok_or_else(|| err(element, "<geometry>", "is missing"))?;
    let shapes: Vec<Node> = g.children().filter(|n| n.is_element()).collect();
    let [shape] = shapes.as_slice() else {
        return Err(err(
            element,
            "<geometry>",
            format!("has {} shapes, a visual has exactly one", shapes.len()),
        ));
    };
    let tag = shape.tag_name().name();
    let size = |attr: &str| -> Result<f64, ImportError> {
        let field = format!("<{tag} {attr}>");
        let t = shape
            .attribute(attr)
            .ok_or_else(|| err(element, &field, "is missing"))?;
        let v = parse_number(t, element, &field)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(err(element, &field, format!("value {v} is not positive")))
        }
    };
    match tag {
        "box" => {
            let field = "<box size>";
            let text = shape
                .attribute("size")
                .ok_or_else(|| err(element, field, "is missing"))?;
            let parts: Vec<&str> = text.split_whitespace().collect();
            if parts.len() != 3 {
                return Err(err(
                    element,
                    field,
                    format!("value '{text}' must have 3 numbers, has {}", parts.len()),
                ));
            }
            let mut s = [0.0; 3];
            for (v, p) in s.iter_mut().zip(&parts) {
                *v = parse_number(p, element, field)?;
                if *v <= 0.0 {
                    return Err(err(
                        element,
                        field,
                        format!("value '{text}': each edge must be positive"),
                    ));
                }
            }
            Ok(Geometry::Box { size: s })
        }
        "cylinder" => Ok(Geometry::Cylinder {
            radius: size("radius")?,
            length: size("length")?,
        }),
        "sphere" => Ok(Geometry::Sphere {
            radius: size("radius")?,
        }),
        "mesh" => Err(err(
            element,
            "<geometry><mesh>",
            "is not supported: a self-contained page has no mesh file to load; use box, cylinder or sphere",
        )),
        other => Err(err(
            element,
            "<geometry>",
            format!("unknown shape <{other}> (supported: box, cylinder, sphere)"),
        )),
    }
}
