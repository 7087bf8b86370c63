//! Recursive Newton-Euler inverse dynamics in screw-theory form, paper Algorithm 2
//! (Lynch & Park, Modern Robotics 8.3.2, Eqs. 8.50-8.56), for a tree, in link frames, no gravity.
//!
//! Forward: T_{p,i} = M_{p,i} exp([A_i] q_i); V_i = Ad_{T_{i,p}} V_p + A_i qd_i;
//!          Vd_i = Ad_{T_{i,p}} Vd_p + ad_{V_i} A_i qd_i + A_i qdd_i.
//! Backward: F_i = sum_children Ad^T F_c + G_i Vd_i - ad_{V_i}^T G_i V_i - F_ext,i; tau_i = A_i^T F_i.

use crate::dynamics::error::{check_finite, DynamicsError, Input};
use crate::multibody::data::Data;
use crate::multibody::joint::{joint_screw, joint_transform};
use crate::multibody::model::Model;
use crate::multibody::spatial::{SpatialInertia, Transform, Twist, Wrench};
use nalgebra::SVector;

/// A wrench applied by the environment on the robot at a tool frame, expressed in that frame
/// (moment about the tool frame origin). It enters as tau = RNEA(q, qd, qdd) - J_tool^T F.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolWrench {
    pub frame: usize,
    pub wrench: Wrench,
}

/// Generalized forces tau = M(q) qdd + c(q, qd) - sum J^T F_ext, written to `data.tau`.
pub fn rnea<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    qdd: &SVector<f64, N>,
    external: &[ToolWrench],
) -> Result<(), DynamicsError> {
    check_finite(q, Input::Q)?;
    check_finite(qd, Input::Qd)?;
    check_finite(qdd, Input::Qdd)?;
    for (k, ext) in external.iter().enumerate() {
        if ext.frame >= model.tool_frames().len() {
            return Err(DynamicsError::ToolFrameOutOfRange { frame: ext.frame });
        }
        let w = ext.wrench;
        if !(w.m.iter().chain(w.f.iter()).all(|x| x.is_finite())) {
            return Err(DynamicsError::NonFinite {
                input: Input::ExternalWrench,
                index: k,
            });
        }
    }
    for (i, joint) in model.joints.iter().enumerate() {
        let a = joint_screw(joint);
        let x = joint_transform(joint, q[i]);
        let (v_p, vd_p) = match joint.parent {
            Some(p) => (data.local_twist[p], data.local_accel[p]),
            None => (Twist::ZERO, Twist::ZERO),
        };
        let v = x.inv_act_twist(&v_p).add(&a.scale(qd[i]));
        let vd = x
            .inv_act_twist(&vd_p)
            .add(&v.cross(&a).scale(qd[i]))
            .add(&a.scale(qdd[i]));
        let g = SpatialInertia::from_link(&joint.inertia);
        data.parent_pose[i] = x;
        data.local_twist[i] = v;
        data.local_accel[i] = vd;
        data.local_wrench[i] = g.mul_twist(&vd).sub(&v.cross_dual_t(&g.mul_twist(&v)));
    }
    for ext in external {
        let tool = &model.tools[ext.frame];
        let in_link = Transform::from_pose(&tool.placement).act_wrench(&ext.wrench);
        data.local_wrench[tool.link] = data.local_wrench[tool.link].sub(&in_link);
    }
    for i in (0..N).rev() {
        let joint = &model.joints[i];
        let f = data.local_wrench[i];
        data.tau[i] = joint_screw(joint).dot(&f);
        if let Some(p) = joint.parent {
            let to_parent = data.parent_pose[i].act_wrench(&f);
            data.local_wrench[p] = data.local_wrench[p].add(&to_parent);
        }
    }
    if data.tau.as_slice().iter().all(|t| t.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}

/// Pose of link `i` in its parent's frame at the `q` of the last `rnea` call (T_{p,i}).
pub fn parent_pose<const N: usize>(data: &Data<N>, i: usize) -> Transform {
    data.parent_pose[i]
}
