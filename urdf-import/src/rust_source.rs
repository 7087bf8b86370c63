//! Rust source of a `controller::Model<N>` constant, for the controller's build script.

use crate::{Description, JointKind};
use std::fmt::Write;

fn pose(p: &crate::math::Pose) -> String {
    format!("Pose {{ r: {:?}, p: {:?} }}", p.r, p.p)
}

/// `pub const NAME: Model<N> = Model { ... };` with `Model`, `Joint`, ... in scope, and
/// `pub const NAME_JOINT_NAMES: [&str; N]`, the coordinate order of `q`.
pub fn to_rust_source(desc: &Description, const_name: &str, source_file: &str) -> String {
    let n = desc.joints.len();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/// `{}` ({n} DoF), generated at build time from `{source_file}`.",
        desc.name
    );
    let _ = writeln!(s, "pub const {const_name}: Model<{n}> = Model {{");
    let _ = writeln!(s, "    name: {:?},", desc.name);
    let _ = writeln!(s, "    joints: [");
    for j in &desc.joints {
        let kind = match j.kind {
            JointKind::Revolute => "JointKind::Revolute",
            JointKind::Prismatic => "JointKind::Prismatic",
        };
        let _ = writeln!(
            s,
            "        Joint {{ name: {:?}, link: {:?}, kind: {kind}, parent: {:?}, placement: {}, axis: {:?}, screw_home: {:?}, home: {}, inertia: Inertia {{ mass: {:?}, com: {:?}, inertia_com: {:?} }} }},",
            j.name, j.link, j.parent, pose(&j.placement), j.axis, j.screw_home, pose(&j.home), j.mass, j.com, j.inertia_com
        );
    }
    let _ = writeln!(s, "    ],");
    let _ = writeln!(s, "    tools: [");
    for k in 0..crate::MAX_TOOL_FRAMES {
        match desc.tools.get(k) {
            Some(t) => {
                let _ = writeln!(
                    s,
                    "        ToolFrame {{ name: {:?}, link: {}, placement: {} }},",
                    t.name,
                    t.link,
                    pose(&t.placement)
                );
            }
            None => {
                let _ = writeln!(s, "        ToolFrame::UNUSED,");
            }
        }
    }
    let _ = writeln!(s, "    ],");
    let _ = writeln!(s, "    n_tools: {},", desc.tools.len());
    let _ = writeln!(s, "}};");
    let names: Vec<&str> = desc.joints.iter().map(|j| j.name.as_str()).collect();
    let _ = writeln!(
        s,
        "/// `{const_name}`'s coordinate order: joint names, depth-first from the root link, siblings in document order."
    );
    let _ = writeln!(
        s,
        "pub const {const_name}_JOINT_NAMES: [&str; {n}] = {names:?};"
    );
    s
}
