//! Robot model: an immutable, `const`-constructible description of a tree of rigid links joined
//! by one-DoF revolute or prismatic joints (paper section 2.3; Lynch & Park, Modern Robotics 4.1).
//!
//! Joint `i` moves link `i`; link frames sit at their joint (URDF convention). Joints are stored
//! in topological order (`parent < i`), which is the coordinate order of `q`.

/// A rigid transform `T_ab`: maps coordinates in frame `b` to frame `a`, `x_a = r x_b + p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation matrix, row-major.
    pub r: [[f64; 3]; 3],
    /// Translation.
    pub p: [f64; 3],
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        p: [0.0; 3],
    };
}

/// Rigid-body inertia of one link, in its link frame (the paper's M_i of Eq. 3, stored by its
/// ten parameters rather than as a 6x6 matrix).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass, kg (0 for a virtual link).
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: [f64; 3],
    /// Rotational inertia about the centre of mass, link-frame axes, kg m^2 (row-major).
    pub inertia_com: [[f64; 3]; 3],
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: [0.0; 3],
        inertia_com: [[0.0; 3]; 3],
    };
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// One joint and the link it moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// Joint name (URDF `<joint name>`).
    pub name: &'static str,
    /// Name of the link this joint moves (URDF `<child link>`).
    pub link: &'static str,
    pub kind: JointKind,
    /// Index of the parent joint (whose link carries this joint), `None` for a root joint
    /// attached to the inertial frame N.
    pub parent: Option<usize>,
    /// Pose of this link's frame in the parent link's frame at q_i = 0.
    pub placement: Pose,
    /// Unit joint axis in this link's frame (the axis passes through the frame origin).
    pub axis: [f64; 3],
    /// Screw axis S_i = (omega, v) in N at the home configuration, for the product of
    /// exponentials (paper Eq. 1).
    pub screw_home: [f64; 6],
    /// Pose of this link's frame in N at the home configuration, M_i of Eq. 1.
    pub home: Pose,
    /// Inertia of the link, including links welded to it by fixed joints.
    pub inertia: Inertia,
}

/// A frame rigidly attached to a link (a tool or end-effector frame, URDF fixed joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolFrame {
    pub name: &'static str,
    /// Index of the joint whose link carries the frame.
    pub link: usize,
    /// Pose of the frame in that link's frame.
    pub placement: Pose,
}

impl ToolFrame {
    pub const UNUSED: ToolFrame = ToolFrame {
        name: "",
        link: 0,
        placement: Pose::IDENTITY,
    };
}

/// Most tool frames a model can carry: a fixed array and a count, so that a model is a `const`
/// (the bounded collection needs no allocation and no `heapless`).
pub const MAX_TOOL_FRAMES: usize = 8;

/// An `N`-joint tree robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model<const N: usize> {
    pub name: &'static str,
    pub joints: [Joint; N],
    /// Tool frames; the first `n_tools` entries are used.
    pub tools: [ToolFrame; MAX_TOOL_FRAMES],
    pub n_tools: usize,
}

impl<const N: usize> Model<N> {
    /// Number of generalized coordinates.
    pub const DOF: usize = N;

    /// The used tool frames.
    pub fn tool_frames(&self) -> &[ToolFrame] {
        &self.tools[..self.n_tools.min(MAX_TOOL_FRAMES)]
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of a tool frame by name.
    pub fn tool_index(&self, name: &str) -> Option<usize> {
        self.tool_frames().iter().position(|t| t.name == name)
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.joints.iter().map(|j| j.inertia.mass).sum()
    }

    /// Check the invariants the algorithms rely on: topological order, finite numbers,
    /// unit axes, non-negative masses. A model built from a URDF by `urdf-import` passes.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(ModelError::NotTopological { joint: i });
                }
            }
            let finite = j
                .axis
                .iter()
                .chain(j.placement.p.iter())
                .chain(j.inertia.com.iter())
                .chain(j.placement.r.iter().flatten())
                .chain(j.inertia.inertia_com.iter().flatten())
                .all(|x| x.is_finite())
                && j.inertia.mass.is_finite();
            if !finite {
                return Err(ModelError::NonFinite { joint: i });
            }
            let n2 = j.axis[0] * j.axis[0] + j.axis[1] * j.axis[1] + j.axis[2] * j.axis[2];
            if (n2 - 1.0).abs() > 1e-9 {
                return Err(ModelError::AxisNotUnit { joint: i });
            }
            if j.inertia.mass < 0.0 {
                return Err(ModelError::NegativeMass { joint: i });
            }
        }
        for t in self.tool_frames() {
            if t.link >= N {
                return Err(ModelError::ToolLinkOutOfRange { link: t.link });
            }
        }
        Ok(())
    }
}

/// A model that breaks an invariant of [`Model::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelError {
    NotTopological { joint: usize },
    NonFinite { joint: usize },
    AxisNotUnit { joint: usize },
    NegativeMass { joint: usize },
    ToolLinkOutOfRange { link: usize },
}
