//! The caller-owned workspace of the dynamics algorithms (Pinocchio's `Data`): every buffer an
//! algorithm writes lives here, so no call allocates or keeps large matrices on the stack.

use crate::linalg::{filled, CholeskyWorkspace};
use crate::multibody::model::MAX_TOOL_FRAMES;
use crate::multibody::spatial::{SpatialInertia, Transform, Twist, Wrench};
use nalgebra::{Const, Matrix6, SMatrix, SVector};

/// Field names say their frame, as Pinocchio's `oMi` / `liMi` do: `world_*` is expressed in
/// the inertial frame N (Pinocchio's `o` prefix), `parent_pose` is each link's pose in its
/// parent's frame (`liMi`), `local_*` is in each link's own frame (the RNEA's body quantities).
pub struct Data<const N: usize> {
    /// Pose of each link in N (forward kinematics, Eq. 1; Pinocchio's `oMi`).
    pub world_pose: [Transform; N],
    /// Pose of each tool frame in N.
    pub world_tool_pose: [Transform; MAX_TOOL_FRAMES],
    /// Product of exponentials up to and including joint i (T_i = P_i M_i).
    pub(crate) poe: [Transform; N],
    /// Screw axis of each joint in N at the current configuration (space Jacobian columns).
    pub world_screw: [Twist; N],
    /// Twist of each link in N (spatial velocity).
    pub world_twist: [Twist; N],
    /// Time derivative of each joint screw in N.
    pub(crate) world_screw_rate: [Twist; N],
    /// Inertia of each link about the origin of N.
    pub(crate) world_inertia: [SpatialInertia; N],
    /// Composite (subtree) inertia about the origin of N.
    pub(crate) world_composite_inertia: [SpatialInertia; N],
    /// Composite Christoffel factor of each subtree.
    pub(crate) world_composite_b: [Matrix6<f64>; N],
    /// RNEA: pose of each link in its parent's frame (Pinocchio's `liMi`).
    pub(crate) parent_pose: [Transform; N],
    /// RNEA, in each link's own frame: body twist, acceleration, wrench.
    pub(crate) local_twist: [Twist; N],
    pub(crate) local_accel: [Twist; N],
    pub(crate) local_wrench: [Wrench; N],
    /// Generalized forces from the last RNEA call.
    pub tau: SVector<f64, N>,
    /// Mass matrix M(q).
    pub mass: SMatrix<f64, N, N>,
    /// Coriolis and centrifugal vector c(q, qd).
    pub coriolis_vector: SVector<f64, N>,
    /// Coriolis matrix (the one last computed: paper Eq. 7 or Christoffel-consistent).
    pub coriolis: SMatrix<f64, N, N>,
    /// Inverse of the mass matrix (computed for the SDC).
    pub mass_inv: SMatrix<f64, N, N>,
    pub(crate) scratch_q: SVector<f64, N>,
    pub(crate) chol: CholeskyWorkspace<Const<N>>,
}

impl<const N: usize> Data<N> {
    /// Every buffer zero (zero poses, not identities), at compile time: the buffers of an
    /// unconfigured controller; [`Self::reset`] gives the values of [`Self::new`].
    pub const ZEROED: Self = {
        const ZERO_POSE: Transform = Transform {
            r: filled(0.0),
            p: filled(0.0),
        };
        Data {
            world_pose: [ZERO_POSE; N],
            world_tool_pose: [ZERO_POSE; MAX_TOOL_FRAMES],
            poe: [ZERO_POSE; N],
            world_screw: [Twist::ZERO; N],
            world_twist: [Twist::ZERO; N],
            world_screw_rate: [Twist::ZERO; N],
            world_inertia: [SpatialInertia::ZERO; N],
            world_composite_inertia: [SpatialInertia::ZERO; N],
            world_composite_b: [filled(0.0); N],
            parent_pose: [ZERO_POSE; N],
            local_twist: [Twist::ZERO; N],
            local_accel: [Twist::ZERO; N],
            local_wrench: [Wrench::ZERO; N],
            tau: filled(0.0),
            mass: filled(0.0),
            coriolis_vector: filled(0.0),
            coriolis: filled(0.0),
            mass_inv: filled(0.0),
            scratch_q: filled(0.0),
            chol: CholeskyWorkspace::ZEROED,
        }
    };

    pub fn new() -> Self {
        let mut data = Self::ZEROED;
        data.reset();
        data
    }

    /// The values of [`Self::new`], in place: identity poses, everything else zero.
    pub fn reset(&mut self) {
        self.world_pose = [Transform::IDENTITY; N];
        self.world_tool_pose = [Transform::IDENTITY; MAX_TOOL_FRAMES];
        self.poe = [Transform::IDENTITY; N];
        self.world_screw = [Twist::ZERO; N];
        self.world_twist = [Twist::ZERO; N];
        self.world_screw_rate = [Twist::ZERO; N];
        self.world_inertia = [SpatialInertia::ZERO; N];
        self.world_composite_inertia = [SpatialInertia::ZERO; N];
        self.world_composite_b = [Matrix6::zeros(); N];
        self.parent_pose = [Transform::IDENTITY; N];
        self.local_twist = [Twist::ZERO; N];
        self.local_accel = [Twist::ZERO; N];
        self.local_wrench = [Wrench::ZERO; N];
        self.tau.fill(0.0);
        self.mass.fill(0.0);
        self.coriolis_vector.fill(0.0);
        self.coriolis.fill(0.0);
        self.mass_inv.fill(0.0);
        self.scratch_q.fill(0.0);
        self.chol = CholeskyWorkspace::ZEROED;
    }

    /// Size of the workspace in bytes (it is all static: no heap).
    pub const BYTES: usize = core::mem::size_of::<Self>();
}

impl<const N: usize> Default for Data<N> {
    fn default() -> Self {
        Self::new()
    }
}
