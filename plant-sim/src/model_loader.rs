//! A `controller::Model<N>` from a URDF file at run time. The DoF count is a const generic in the
//! flight code, so host tools dispatch on it with [`with_dof!`] over the supported sizes.

use controller::multibody::model::{
    Inertia, Joint, JointKind, Model, Pose, ToolFrame, MAX_TOOL_FRAMES,
};
use urdf_import::{Description, JointKind as UrdfKind};

/// Largest DoF count the host tools are compiled for: every N from 0 (one rigid body fixed to
/// the world) to 64 is its own exact instance (no padding: the results are those of `Model<n>`).
pub const MAX_HOST_DOF: usize = 64;

/// The built-in robot's URDF (the project's `models/sms20.urdf`, embedded at compile time).
pub const DEFAULT_URDF: &str = controller::models::SMS20_URDF;

/// Names must be `'static` in the flight model; a host model lives for the whole process.
fn leak(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

fn pose(p: &urdf_import::Pose) -> Pose {
    Pose { r: p.r, p: p.p }
}

/// The description as a model with exactly `N` joints and its tool frames (at most
/// [`MAX_TOOL_FRAMES`]; name the ones to keep with the import's tool selection, `--tool`).
pub fn to_model<const N: usize>(desc: &Description) -> Result<Model<N>, String> {
    if desc.tools.len() > MAX_TOOL_FRAMES {
        return Err(format!(
            "model '{}' has {} tool frames (links on fixed joints), a controller model holds at most {MAX_TOOL_FRAMES}: name the ones to keep with --tool NAME",
            desc.name,
            desc.tools.len()
        ));
    }
    build::<N>(desc, &desc.tools)
}

/// The description as a model with exactly `N` joints and no tool frames, for joint-space
/// computations (M, c, C, forward dynamics), which tool frames do not enter.
pub fn to_joint_model<const N: usize>(desc: &Description) -> Result<Model<N>, String> {
    build::<N>(desc, &[])
}

fn build<const N: usize>(
    desc: &Description,
    tool_descs: &[urdf_import::ToolDesc],
) -> Result<Model<N>, String> {
    if desc.joints.len() != N {
        return Err(format!(
            "model '{}' has {} joints, expected {N}",
            desc.name,
            desc.joints.len()
        ));
    }
    let joint = |i: usize| {
        let j = &desc.joints[i];
        Joint {
            name: leak(&j.name),
            link: leak(&j.link),
            kind: match j.kind {
                UrdfKind::Revolute => JointKind::Revolute,
                UrdfKind::Prismatic => JointKind::Prismatic,
            },
            parent: j.parent,
            placement: pose(&j.placement),
            axis: j.axis,
            screw_home: j.screw_home,
            home: pose(&j.home),
            inertia: Inertia {
                mass: j.mass,
                com: j.com,
                inertia_com: j.inertia_com,
            },
        }
    };
    let mut tools = [ToolFrame::UNUSED; MAX_TOOL_FRAMES];
    for (slot, t) in tools.iter_mut().zip(tool_descs) {
        *slot = ToolFrame {
            name: leak(&t.name),
            link: t.link,
            placement: pose(&t.placement),
        };
    }
    let model = Model {
        name: leak(&desc.name),
        joints: core::array::from_fn(joint),
        tools,
        n_tools: tool_descs.len(),
    };
    model
        .validate()
        .map_err(|e| format!("model '{}': {e:?}", desc.name))?;
    Ok(model)
}

/// Call `$f::<N>($args...)` with `N` the run-time DoF count `$n` (0 to [`MAX_HOST_DOF`]),
/// or evaluate `$otherwise` when `$n` is out of that range.
#[macro_export]
macro_rules! with_dof {
    ($n:expr, $f:ident ( $($args:expr),* ), $otherwise:expr) => {
        $crate::with_dof!(@arms $n, $f, ($($args),*), $otherwise;
            0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32
            33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64)
    };
    (@arms $n:expr, $f:ident, $args:tt, $otherwise:expr; $($k:literal)*) => {
        match $n {
            $( $k => $crate::with_dof!(@call $f, $k, $args), )*
            _ => $otherwise,
        }
    };
    (@call $f:ident, $k:literal, ($($args:expr),*)) => { $f::<$k>($($args),*) };
}
