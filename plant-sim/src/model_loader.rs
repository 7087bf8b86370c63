//! A `controller::Model<N>` from a URDF file at run time. The DoF count is a const generic in the
//! flight code, so host tools dispatch on it with [`with_dof!`] over the supported sizes.

use controller::multibody::model::{
    Inertia, Joint, JointKind, Model, Pose, ToolFrame, MAX_TOOL_FRAMES,
};
use urdf_import::{Description, JointKind as UrdfKind};

/// Largest DoF count the host tools are compiled for.
pub const MAX_HOST_DOF: usize = 32;

/// The built-in robot's URDF (the project's `models/sms20.urdf`, embedded at compile time).
pub const DEFAULT_URDF: &str = controller::models::SMS20_URDF;

/// Names must be `'static` in the flight model; a host model lives for the whole process.
fn leak(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

fn pose(p: &urdf_import::Pose) -> Pose {
    Pose { r: p.r, p: p.p }
}

/// The description as a model with exactly `N` joints.
pub fn to_model<const N: usize>(desc: &Description) -> Result<Model<N>, String> {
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
    for (k, t) in desc.tools.iter().enumerate().take(MAX_TOOL_FRAMES) {
        tools[k] = ToolFrame {
            name: leak(&t.name),
            link: t.link,
            placement: pose(&t.placement),
        };
    }
    let model = Model {
        name: leak(&desc.name),
        joints: core::array::from_fn(joint),
        tools,
        n_tools: desc.tools.len(),
    };
    model
        .validate()
        .map_err(|e| format!("model '{}': {e:?}", desc.name))?;
    Ok(model)
}

/// Call `$f::<N>($args...)` with `N` the run-time DoF count `$n` (1 to [`MAX_HOST_DOF`]),
/// or evaluate `$otherwise` when `$n` is out of that range.
#[macro_export]
macro_rules! with_dof {
    ($n:expr, $f:ident ( $($args:expr),* ), $otherwise:expr) => {
        $crate::with_dof!(@arms $n, $f, ($($args),*), $otherwise;
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32)
    };
    (@arms $n:expr, $f:ident, $args:tt, $otherwise:expr; $($k:literal)*) => {
        match $n {
            $( $k => $crate::with_dof!(@call $f, $k, $args), )*
            _ => $otherwise,
        }
    };
    (@call $f:ident, $k:literal, ($($args:expr),*)) => { $f::<$k>($($args),*) };
}
