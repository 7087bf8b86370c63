//! Reads a tree-structured URDF into the plain description the controller's `Model` is built
//! from: joints in depth-first order (document order among siblings), link frames at their joints,
//! fixed joints folded into tool frames and merged inertias, product-of-exponentials screws at home
//! (paper Eq. 1). Everything unsupported is an error that names the element. `<visual>` is not
//! part of the description (the dynamics never see it); [`parse_visuals`] reads it for viewers.
//!
//! What a host tool and the flight build accept differs only by [`ImportOptions`]: which links on
//! fixed joints stay tool frames and how many may, and whether a non-physical inertia is an error
//! or a warning. Massless links (`<mass value="0">`, as Pinocchio, Drake and MuJoCo read them) are
//! links without inertia; a joint that moves nothing with mass or inertia is still an error.

mod document;
mod elements;
mod math;
mod rust_source;
mod visual;

use document::{open_document, robot_element};
use elements::{link_ref, parse_inertial, parse_number, parse_origin, parse_vec3, required_attr};
pub use math::Pose;
use math::{compose, merge_inertia, rotate_inertia};
use roxmltree::Node;
use std::collections::HashMap;
use std::fmt;

pub use rust_source::to_rust_source;
pub use visual::{parse_visuals, Geometry, Visual};

/// Most tool frames a flight model can carry: the controller's `model::MAX_TOOL_FRAMES` (the
/// generated constant's `tools` array has this length, so the two cannot disagree and compile).
pub const MAX_TOOL_FRAMES: usize = 8;

/// Which links on fixed joints stay tool frames. Every fixed link's inertia is merged into the
/// link that carries it either way.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ToolSelection {
    /// Every link on a fixed joint below a moving joint.
    All,
    /// Only these links (each must be a link on a fixed joint below a moving joint).
    Named(Vec<String>),
}

/// What to do with an inertia no rigid body has (not positive semi-definite, or principal moments
/// that break the triangle inequality).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertiaCheck {
    /// An error naming the link (the flight build, and the host tools' default).
    Reject,
    /// Keep the tensor as written and add a warning to [`Description::warnings`] (Pinocchio's
    /// behaviour; the dynamics stay well defined as long as M(q) is positive definite).
    Warn,
}

/// How a URDF is read. [`ImportOptions::host`] is the default.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportOptions {
    pub tools: ToolSelection,
    /// Most tool frames allowed and what a user changes to keep more (named in the error), or
    /// `None` for no bound.
    pub max_tools: Option<(usize, String)>,
    pub inertia: InertiaCheck,
}

impl ImportOptions {
    /// Host tools: every fixed link a tool frame, no bound, non-physical inertia rejected.
    pub fn host() -> Self {
        ImportOptions {
            tools: ToolSelection::All,
            max_tools: None,
            inertia: InertiaCheck::Reject,
        }
    }

    /// The flight build: at most [`MAX_TOOL_FRAMES`] tool frames, non-physical inertia rejected.
    /// `raise_with` names what a user edits to keep more tools (shown in the error).
    pub fn flight(tools: ToolSelection, raise_with: impl Into<String>) -> Self {
        ImportOptions {
            tools,
            max_tools: Some((MAX_TOOL_FRAMES, raise_with.into())),
            inertia: InertiaCheck::Reject,
        }
    }
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self::host()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JointDesc {
    pub name: String,
    pub link: String,
    pub kind: JointKind,
    pub parent: Option<usize>,
    pub placement: Pose,
    pub axis: [f64; 3],
    pub home: Pose,
    pub screw_home: [f64; 6],
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia_com: [[f64; 3]; 3],
    /// The joint's `<limit effort>` (N for a prismatic joint, N m for a revolute one), when
    /// the document gives it: an actuator's limit for the simulator (`[actuators] max_abs_u =
    /// "urdf"`), not part of the dynamics (the generated flight constant ignores it).
    pub effort: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ToolDesc {
    pub name: String,
    pub link: usize,
    pub placement: Pose,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    pub name: String,
    /// Joints in coordinate order: depth-first from the root link, siblings in document order.
    pub joints: Vec<JointDesc>,
    pub tools: Vec<ToolDesc>,
    /// What was accepted only because of a lenient option (element: reason), for the user.
    pub warnings: Vec<String>,
}

/// An import error: where (element and attribute) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportError {
    /// The element, e.g. `joint 'r_joint1'`, or `document` for the whole file.
    pub element: String,
    /// The attribute or child element, e.g. `<origin xyz>`, empty when the element itself is wrong.
    pub field: String,
    pub message: String,
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.element, self.message)
        } else {
            write!(f, "{} {}: {}", self.element, self.field, self.message)
        }
    }
}

impl std::error::Error for ImportError {}

fn err(
    element: impl Into<String>,
    field: impl Into<String>,
    message: impl Into<String>,
) -> ImportError {
    ImportError {
        element: element.into(),
        field: field.into(),
        message: message.into(),
    }
}

/// Parse `text` as a URDF with the host tools' options ([`ImportOptions::host`]).
pub fn parse_urdf(text: &str) -> Result<Description, ImportError> {
    parse_urdf_with(text, &ImportOptions::host())
}

/// Parse `text` as a URDF.
pub fn parse_urdf_with(text: &str, options: &ImportOptions) -> Result<Description, ImportError> {
    let doc = open_document(text)?;
    let (robot, name) = robot_element(&doc)?;
    let mut warnings = Vec::new();
    let (links, link_index) = parse_links(robot, options.inertia, &mut warnings)?;
    let joints = parse_joints(robot, &links, &link_index)?;
    let root = find_root(&links, &joints)?;
    let (out_joints, fixed, _) = walk_tree(root, &links, &joints)?;
    let tools = select_tools(fixed, &options.tools, &options.max_tools)?;
    if out_joints.is_empty() {
        // A valid URDF of one rigid body (a quadrotor's frame): fixed to the world it has no
        // coordinates, as in Pinocchio's fixed-base model.
        warnings.push(
            "<robot>: has no revolute or prismatic joint: the fixed-base model has no coordinates"
                .to_string(),
        );
    }
    check_every_joint_moves_inertia(&out_joints)?;
    Ok(Description {
        name,
        joints: out_joints,
        tools,
        warnings,
    })
}

/// Every link of the document (in document order) with the moving joint that carries it
/// (`None`: welded to the root link) and its pose in that joint's link frame: where a link's
/// `<visual>` goes in the model's frames.
pub(crate) fn link_carriers(
    robot: Node,
) -> Result<Vec<(String, Option<usize>, Pose)>, ImportError> {
    // The inertia does not matter here; the model built from the same file checks it.
    let (links, link_index) = parse_links(robot, InertiaCheck::Warn, &mut Vec::new())?;
    let joints = parse_joints(robot, &links, &link_index)?;
    let root = find_root(&links, &joints)?;
    let (_, _, carrier) = walk_tree(root, &links, &joints)?;
    Ok(links
        .into_iter()
        .zip(carrier)
        .map(|(l, c)| {
            let (joint, pose) = c.unwrap_or((None, Pose::IDENTITY));
            (l.name, joint, pose)
        })
        .collect())
}

/// Parse the URDF file at `path` with the host tools' options; errors name the file.
pub fn load_urdf(path: &std::path::Path) -> Result<Description, String> {
    load_urdf_with(path, &ImportOptions::host())
}

/// Parse the URDF file at `path`; errors (and warnings) are prefixed with the file name.
pub fn load_urdf_with(
    path: &std::path::Path,
    options: &ImportOptions,
) -> Result<Description, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut desc =
        parse_urdf_with(&text, options).map_err(|e| format!("{}: {e}", path.display()))?;
    for w in &mut desc.warnings {
        *w = format!("{}: {w}", path.display());
    }
    Ok(desc)
}

type LinkIndex = HashMap<String, usize>;

fn parse_links(
    robot: Node,
    inertia: InertiaCheck,
    warnings: &mut Vec<String>,
) -> Result<(Vec<LinkRaw>, LinkIndex), ImportError> {
    let mut links: Vec<LinkRaw> = Vec::new();
    let mut link_index: LinkIndex = HashMap::new();
    for node in robot.children().filter(|n| n.has_tag_name("link")) {
        let lname = required_attr(node, "link", "name")?;
        let element = format!("link '{lname}'");
        if link_index.contains_key(&lname) {
            return Err(err(element, "", "is defined twice"));
        }
        let inertial = match node.children().find(|n| n.has_tag_name("inertial")) {
            Some(i) => Some(parse_inertial(i, &element, inertia, warnings)?),
            None => None,
        };
        link_index.insert(lname.clone(), links.len());
        links.push(LinkRaw {
            name: lname,
            inertial,
        });
    }
    Ok((links, link_index))
}

fn parse_joint_kind(node: Node, element: &str) -> Result<RawKind, ImportError> {
    let jtype = node
        .attribute("type")
        .ok_or_else(|| err(element, "type", "is missing"))?;
    match jtype {
        "revolute" | "continuous" => Ok(RawKind::Moving(JointKind::Revolute)),
        "prismatic" => Ok(RawKind::Moving(JointKind::Prismatic)),
        "fixed" => Ok(RawKind::Fixed),
        "floating" | "planar" => Err(err(
            element,
            "type",
            format!("'{jtype}' joints are not supported: model the base as 3 prismatic + 3 revolute joints"),
        )),
        other => Err(err(element, "type", format!("unknown joint type '{other}'"))),
    }
}

fn parse_axis(node: Node, kind: RawKind, element: &str) -> Result<[f64; 3], ImportError> {
    let axis = match node.children().find(|n| n.has_tag_name("axis")) {
        Some(a) => parse_vec3(a, "xyz", element, "<axis xyz>")?.unwrap_or([1.0, 0.0, 0.0]),
        None => [1.0, 0.0, 0.0],
    };
    if let RawKind::Fixed = kind {
        return Ok(axis);
    }
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    if !(n > 1e-12) {
        return Err(err(element, "<axis xyz>", "is the zero vector"));
    }
    Ok([axis[0] / n, axis[1] / n, axis[2] / n])
}

/// `<limit effort>`, if the joint has a `<limit>` with an `effort`: a positive number.
fn parse_effort(node: Node, element: &str) -> Result<Option<f64>, ImportError> {
    let Some(text) = node
        .children()
        .find(|n| n.has_tag_name("limit"))
        .and_then(|l| l.attribute("effort"))
    else {
        return Ok(None);
    };
    let effort = parse_number(text, element, "<limit effort>")?;
    if !(effort > 0.0) {
        return Err(err(
            element,
            "<limit effort>",
            format!("value '{text}' must be positive (N or N m)"),
        ));
    }
    Ok(Some(effort))
}

fn parse_joints(
    robot: Node,
    links: &[LinkRaw],
    link_index: &LinkIndex,
) -> Result<Vec<JointRaw>, ImportError> {
    let mut joints: Vec<JointRaw> = Vec::new();
    let mut parent_joint_of: Vec<Option<usize>> = vec![None; links.len()];
    for node in robot.children().filter(|n| n.has_tag_name("joint")) {
        let jname = required_attr(node, "joint", "name")?;
        let element = format!("joint '{jname}'");
        let kind = parse_joint_kind(node, &element)?;
        let parent = link_ref(node, "parent", &element, link_index)?;
        let child = link_ref(node, "child", &element, link_index)?;
        if parent == child {
            return Err(err(&element, "<child link>", "is its own parent"));
        }
        if let Some(other) = parent_joint_of[child] {
            return Err(err(
                &element,
                "<child link>",
                format!(
                    "link '{}' is already the child of joint '{}': closed loops are not supported",
                    links[child].name, joints[other].name
                ),
            ));
        }
        let origin = match node.children().find(|n| n.has_tag_name("origin")) {
            Some(o) => parse_origin(o, &element)?,
            None => Pose::IDENTITY,
        };
        let axis = parse_axis(node, kind, &element)?;
        let effort = parse_effort(node, &element)?;
        parent_joint_of[child] = Some(joints.len());
        joints.push(JointRaw {
            name: jname,
            kind,
            parent,
            child,
            origin,
            axis,
            effort,
        });
    }
    Ok(joints)
}

fn find_root(links: &[LinkRaw], joints: &[JointRaw]) -> Result<usize, ImportError> {
    let mut is_child = vec![false; links.len()];
    for j in joints {
        is_child[j.child] = true;
    }
    let roots: Vec<usize> = (0..links.len()).filter(|&l| !is_child[l]).collect();
    match roots.as_slice() {
        [r] => Ok(*r),
        [] if links.is_empty() => Err(err("document", "", "the robot has no <link>")),
        [] => Err(err(
            "document",
            "",
            "no root link: the joints form a closed loop",
        )),
        many => {
            let names: Vec<&str> = many.iter().map(|&l| links[l].name.as_str()).collect();
            Err(err(
                "document",
                "",
                format!(
                    "{} root links ({}): the links must form one tree",
                    many.len(),
                    names.join(", ")
                ),
            ))
        }
    }
}

/// A link on a fixed joint below a moving joint: a tool frame candidate.
struct FixedLink {
    name: String,
    tool: ToolDesc,
}

/// The moving joints, the links on fixed joints below one, and per link the moving joint that
/// carries it with its pose in that joint's link frame.
type WalkedTree = (
    Vec<JointDesc>,
    Vec<FixedLink>,
    Vec<Option<(Option<usize>, Pose)>>,
);

/// Depth-first walk from the root, children in document order: the moving joints (with the
/// inertia of the links welded to theirs merged in) and every link on a fixed joint below one.
fn walk_tree(
    root: usize,
    links: &[LinkRaw],
    joints: &[JointRaw],
) -> Result<WalkedTree, ImportError> {
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    for (j, joint) in joints.iter().enumerate() {
        children[joint.parent].push(j);
    }
    let mut out: Vec<JointDesc> = Vec::new();
    let mut fixed: Vec<FixedLink> = Vec::new();
    // Per link: the moving joint that carries it and its pose in that joint's link frame.
    let mut carrier: Vec<Option<(Option<usize>, Pose)>> = vec![None; links.len()];
    carrier[root] = Some((None, Pose::IDENTITY));
    let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
    let mut visited = 0usize;
    while let Some(j) = stack.pop() {
        visited += 1;
        let joint = &joints[j];
        let Some((carried_by, offset)) = carrier[joint.parent] else {
            return Err(err(
                format!("joint '{}'", joint.name),
                "<parent link>",
                "is not reachable from the root link",
            ));
        };
        let pose_in_carrier = compose(&offset, &joint.origin);
        let child_link = &links[joint.child];
        match joint.kind {
            RawKind::Moving(kind) => {
                carrier[joint.child] = Some((Some(out.len()), Pose::IDENTITY));
                let home = match carried_by {
                    Some(c) => compose(&out[c].home, &pose_in_carrier),
                    None => pose_in_carrier,
                };
                out.push(moving_joint(
                    joint,
                    kind,
                    child_link,
                    carried_by,
                    pose_in_carrier,
                    home,
                ));
            }
            RawKind::Fixed => {
                carrier[joint.child] = Some((carried_by, pose_in_carrier));
                if let Some(c) = carried_by {
                    if let Some(inertial) = child_link.inertial {
                        merge_into(&mut out[c], &inertial, &pose_in_carrier);
                    }
                    fixed.push(FixedLink {
                        name: child_link.name.clone(),
                        tool: ToolDesc {
                            name: child_link.name.clone(),
                            link: c,
                            placement: pose_in_carrier,
                        },
                    });
                }
            }
        }
        stack.extend(children[joint.child].iter().rev().copied());
    }
    if visited != joints.len() {
        return Err(err(
            "document",
            "",
            "some joints are not reachable from the root link (a closed loop)",
        ));
    }
    Ok((out, fixed, carrier))
}

fn moving_joint(
    joint: &JointRaw,
    kind: JointKind,
    child_link: &LinkRaw,
    carried_by: Option<usize>,
    placement: Pose,
    home: Pose,
) -> JointDesc {
    let (mass, com, inertia_com) = child_link
        .inertial
        .map_or((0.0, [0.0; 3], [[0.0; 3]; 3]), |i| {
            (i.mass, i.com, i.inertia_com)
        });
    JointDesc {
        name: joint.name.clone(),
        link: child_link.name.clone(),
        kind,
        parent: carried_by,
        placement,
        axis: joint.axis,
        screw_home: home_screw(kind, &joint.axis, &home),
        home,
        mass,
        com,
        inertia_com,
        effort: joint.effort,
    }
}

/// Weld a link's inertia, at `pose` in the carrier's link frame, onto the carrier.
fn merge_into(target: &mut JointDesc, inertial: &InertialRaw, pose: &Pose) {
    let com = math::act_point(pose, &inertial.com);
    let ic = rotate_inertia(&pose.r, &inertial.inertia_com);
    let (m, c2, i2) = merge_inertia(
        target.mass,
        &target.com,
        &target.inertia_com,
        inertial.mass,
        &com,
        &ic,
    );
    target.mass = m;
    target.com = c2;
    target.inertia_com = i2;
}

/// The tool frames the options keep, in walk order, within the options' bound.
fn select_tools(
    fixed: Vec<FixedLink>,
    selection: &ToolSelection,
    max_tools: &Option<(usize, String)>,
) -> Result<Vec<ToolDesc>, ImportError> {
    let tools: Vec<ToolDesc> = match selection {
        ToolSelection::All => fixed.into_iter().map(|f| f.tool).collect(),
        ToolSelection::Named(names) => {
            if let Some(missing) = names.iter().find(|n| !fixed.iter().any(|f| &f.name == *n)) {
                let candidates: Vec<&str> = fixed.iter().map(|f| f.name.as_str()).collect();
                return Err(err(
                    format!("tool '{missing}'"),
                    "",
                    format!(
                        "is not a link on a fixed joint below a moving joint (those are: {})",
                        if candidates.is_empty() {
                            "none".to_string()
                        } else {
                            candidates.join(", ")
                        }
                    ),
                ));
            }
            fixed
                .into_iter()
                .filter(|f| names.contains(&f.name))
                .map(|f| f.tool)
                .collect()
        }
    };
    if let Some((bound, raise_with)) = max_tools {
        if tools.len() > *bound {
            return Err(err(
                format!("link '{}'", tools[*bound].name),
                "",
                format!(
                    "is tool frame {} of {} (links on fixed joints), more than the bound of {bound}: {raise_with}",
                    *bound + 1,
                    tools.len()
                ),
            ));
        }
    }
    Ok(tools)
}

/// Every joint must move some mass (or, for a revolute joint, some rotational inertia), or M(q)
/// is singular.
fn check_every_joint_moves_inertia(joints: &[JointDesc]) -> Result<(), ImportError> {
    let trace = |j: &JointDesc| j.inertia_com[0][0] + j.inertia_com[1][1] + j.inertia_com[2][2];
    let mut subtree_mass: Vec<f64> = joints.iter().map(|j| j.mass).collect();
    let mut subtree_trace: Vec<f64> = joints.iter().map(trace).collect();
    for i in (0..joints.len()).rev() {
        if let Some(p) = joints[i].parent {
            subtree_mass[p] += subtree_mass[i];
            subtree_trace[p] += subtree_trace[i];
        }
    }
    for (i, j) in joints.iter().enumerate() {
        let moves_something =
            subtree_mass[i] > 0.0 || (j.kind == JointKind::Revolute && subtree_trace[i] > 0.0);
        if !moves_something {
            return Err(err(
                format!("link '{}'", j.link),
                "<inertial>",
                format!("is missing or massless, and nothing moved by joint '{}' has mass: the mass matrix would be singular", j.name),
            ));
        }
    }
    Ok(())
}

#[derive(Clone, Copy)]
enum RawKind {
    Moving(JointKind),
    Fixed,
}

struct JointRaw {
    name: String,
    kind: RawKind,
    parent: usize,
    child: usize,
    origin: Pose,
    axis: [f64; 3],
    effort: Option<f64>,
}

#[derive(Clone, Copy)]
struct InertialRaw {
    mass: f64,
    com: [f64; 3],
    inertia_com: [[f64; 3]; 3],
}

struct LinkRaw {
    name: String,
    inertial: Option<InertialRaw>,
}

/// S = Ad_home A: omega = R a, v = -omega x p (revolute); omega = 0, v = R a (prismatic).
fn home_screw(kind: JointKind, axis: &[f64; 3], home: &Pose) -> [f64; 6] {
    let a = math::mat_vec(&home.r, axis);
    match kind {
        JointKind::Revolute => {
            let v = math::cross(&home.p, &a);
            [a[0], a[1], a[2], v[0], v[1], v[2]]
        }
        JointKind::Prismatic => [0.0, 0.0, 0.0, a[0], a[1], a[2]],
    }
}
