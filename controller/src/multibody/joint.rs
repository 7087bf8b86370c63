//! Joint motion in the link frame: the screw A_i and the transform T_{p,i}(q_i) =
//! M_{p,i} exp([A_i] q_i) of Modern Robotics Eq. 8.50, for joints whose axis passes through the
//! link frame origin (Rodrigues: R = cos q 1 + sin q [a] + (1 - cos q) a a').

use crate::multibody::model::{Joint, JointKind};
use crate::multibody::spatial::{skew, Transform, Twist};
use nalgebra::{Matrix3, Vector3};

/// Screw axis A_i of the joint in its own link frame.
#[inline]
pub fn joint_screw(joint: &Joint) -> Twist {
    let a = Vector3::new(joint.axis[0], joint.axis[1], joint.axis[2]);
    match joint.kind {
        JointKind::Revolute => Twist {
            w: a,
            v: Vector3::zeros(),
        },
        JointKind::Prismatic => Twist {
            w: Vector3::zeros(),
            v: a,
        },
    }
}

/// Pose of the joint's link in its parent's frame at joint coordinate `q`.
#[inline]
pub fn joint_transform(joint: &Joint, q: f64) -> Transform {
    let placement = Transform::from_pose(&joint.placement);
    let a = Vector3::new(joint.axis[0], joint.axis[1], joint.axis[2]);
    match joint.kind {
        JointKind::Revolute => {
            let (s, c) = libm::sincos(q);
            let r = Matrix3::identity() * c + skew(&a) * s + (a * a.transpose()) * (1.0 - c);
            Transform {
                r: placement.r * r,
                p: placement.p,
            }
        }
        JointKind::Prismatic => Transform {
            r: placement.r,
            p: placement.p + placement.r * (a * q),
        },
    }
}
