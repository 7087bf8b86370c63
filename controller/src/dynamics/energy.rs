//! Kinetic energy as the sum of the links' energies 1/2 V_i^T G_i V_i from their body twists
//! (paper Eq. 2-3 read link by link), and the system's momentum about the origin of N. Used to
//! check M and, in the plant, conservation laws.

use crate::dynamics::error::DynamicsError;
use crate::dynamics::rnea::rnea;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use crate::multibody::spatial::{SpatialInertia, Wrench};
use nalgebra::SVector;

/// Kinetic energy from the RNEA's body twists at (q, qd).
pub fn kinetic_energy<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<f64, DynamicsError> {
    rnea(model, data, q, qd, &SVector::zeros(), &[])?;
    Ok(model
        .joints
        .iter()
        .zip(data.local_twist.iter())
        .map(|(j, v)| SpatialInertia::from_link(&j.inertia).kinetic_energy(v))
        .sum())
}

/// Total momentum (angular about the origin of N, linear) in N, from the RNEA's body twists
/// at (q, qd) and the links' poses composed from the RNEA's local transforms.
pub fn momentum<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<Wrench, DynamicsError> {
    rnea(model, data, q, qd, &SVector::zeros(), &[])?;
    let mut total = Wrench::ZERO;
    for (i, joint) in model.joints.iter().enumerate() {
        let pose = match joint.parent {
            Some(p) => data.world_pose[p].compose(&data.parent_pose[i]),
            None => data.parent_pose[i],
        };
        data.world_pose[i] = pose;
        let h = SpatialInertia::from_link(&joint.inertia).mul_twist(&data.local_twist[i]);
        total = total.add(&pose.act_wrench(&h));
    }
    Ok(total)
}
