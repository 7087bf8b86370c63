//! Composite-rigid-body algorithm (Featherstone, Rigid Body Dynamics Algorithms, 6.2):
//! M_ij = S_i^T I^c_i S_j for j an ancestor-or-self of i, 0 between branches, with I^c_i the
//! inertia of the subtree rooted at link i.

use crate::dynamics::error::{check_finite, DynamicsError, Input};
use crate::multibody::data::Data;
use crate::multibody::joint::{joint_screw, joint_transform};
use crate::multibody::model::Model;
use crate::multibody::spatial::SpatialInertia;
use nalgebra::SVector;

/// Link and composite inertias about the origin of N, after `forward_kinematics` (for the
/// world-frame Christoffel factorisation).
pub(crate) fn composite_inertias<const N: usize>(model: &Model<N>, data: &mut Data<N>) {
    for (i, joint) in model.joints.iter().enumerate() {
        let w = SpatialInertia::from_link(&joint.inertia).transformed(&data.world_pose[i]);
        data.world_inertia[i] = w;
        data.world_composite_inertia[i] = w;
    }
    for i in (0..N).rev() {
        if let Some(p) = model.joints[i].parent {
            data.world_composite_inertia[p] =
                data.world_composite_inertia[p].add(&data.world_composite_inertia[i]);
        }
    }
}

/// M(q) into `data.mass`, in link frames (Featherstone Table 6.2): composite inertias are
/// accumulated child to parent through the local transforms, so round-off stays at the scale of
/// the links, not of their distance from the origin of N.
pub fn crba<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    check_finite(q, Input::Q)?;
    for (i, joint) in model.joints.iter().enumerate() {
        data.parent_pose[i] = joint_transform(joint, q[i]);
        data.world_composite_inertia[i] = SpatialInertia::from_link(&joint.inertia);
    }
    for i in (0..N).rev() {
        if let Some(p) = model.joints[i].parent {
            let up = data.world_composite_inertia[i].transformed(&data.parent_pose[i]);
            data.world_composite_inertia[p] = data.world_composite_inertia[p].add(&up);
        }
    }
    // Entries between different branches stay zero.
    data.mass.as_mut_slice().fill(0.0);
    for i in 0..N {
        let joint = &model.joints[i];
        let mut f = data.world_composite_inertia[i].mul_twist(&joint_screw(joint));
        data.mass[(i, i)] = joint_screw(joint).dot(&f);
        let mut j = i;
        while let Some(a) = model.joints[j].parent {
            f = data.parent_pose[j].act_wrench(&f);
            let ja = &model.joints[a];
            let mij = joint_screw(ja).dot(&f);
            data.mass[(i, a)] = mij;
            data.mass[(a, i)] = mij;
            j = a;
        }
    }
    if data.mass.as_slice().iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}
