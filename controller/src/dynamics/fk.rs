//! Forward kinematics by the product of exponentials, paper Eq. (1) (Lynch & Park 4.1.1):
//! T_i(q) = prod_{j in path(i)} exp([S_j] q_j) M_i, evaluated once per joint down the tree.
//! Also the current space-frame screw of each joint, S_j(q) = Ad_{P_parent(j)} S_j(0).

use crate::dynamics::error::{check_finite, DynamicsError, Input};
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use crate::multibody::spatial::{screw_exp, Transform, Twist};
use nalgebra::{SVector, Vector6};

/// Poses of every link and tool frame in N, and the joint screws at `q`.
pub fn forward_kinematics<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    check_finite(q, Input::Q)?;
    for (i, joint) in model.joints.iter().enumerate() {
        let home_screw = Twist::from_vector(&Vector6::from_column_slice(&joint.screw_home));
        let parent_poe = match joint.parent {
            Some(p) => data.poe[p],
            None => Transform::IDENTITY,
        };
        data.world_screw[i] = parent_poe.act_twist(&home_screw);
        data.poe[i] = parent_poe.compose(&screw_exp(&home_screw, q[i]));
        data.world_pose[i] = data.poe[i].compose(&Transform::from_pose(&joint.home));
    }
    for (k, tool) in model.tool_frames().iter().enumerate() {
        data.world_tool_pose[k] =
            data.world_pose[tool.link].compose(&Transform::from_pose(&tool.placement));
    }
    Ok(())
}
