//! Forward dynamics by Featherstone's articulated-body algorithm (Rigid Body Dynamics
//! Algorithms, 2008, ch. 7, Table 7.1), in link frames, no gravity, the base of the tree fixed
//! in the inertial frame N (the free-flying base is the chain of six virtual joints):
//!
//! Pass 1 (root to leaves): X_i = Ad_{T_{i,p}}, v_i = X_i v_p + S_i qd_i,
//!         c_i = v_i x S_i qd_i, I^A_i = I_i, p^A_i = v_i x* I_i v_i.
//! Pass 2 (leaves to root): U_i = I^A_i S_i, D_i = S_i^T U_i, u_i = tau_i - S_i^T p^A_i,
//!         I^a = I^A_i - U_i U_i^T / D_i, p^a = p^A_i + I^a c_i + U_i u_i / D_i,
//!         I^A_p += X_i^T I^a X_i, p^A_p += X_i^T p^a.
//! Pass 3 (root to leaves): a'_i = X_i a_p + c_i, qdd_i = (u_i - U_i^T a'_i) / D_i,
//!         a_i = a'_i + S_i qdd_i.
//!
//! In a uniform gravity field g (ground tests of the arms), the base of the tree gets the
//! fictitious acceleration a_0 = (0, -g) (RBDA 5.3, "gravity as a base acceleration"): pass 3
//! starts from it instead of zero, and the link accelerations it stores include it.
//!
//! This is the plant's own code path: it shares with the controller only the model data and the
//! geometry helpers of `controller::multibody::spatial` (transforms, twists, wrenches, the screw
//! exponential, a link's 6x6 inertia), never its RNEA, CRBA or Coriolis code, and it never forms
//! or inverts the mass matrix. Twists are (omega, v), wrenches (moment, force), both about the
//! link frame origin, so a wrench-twist pairing is a plain dot product of 6-vectors.

use controller::multibody::model::{JointKind, Model, ModelError};
use controller::multibody::spatial::{screw_exp, skew, SpatialInertia, Transform, Twist, Wrench};
use nalgebra::{Matrix6, SVector, Vector3, Vector6};

/// Which input of a plant call was bad.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantInput {
    Q,
    Qd,
    Tau,
}

/// Errors of the plant: its forward dynamics, its integrators and its control callback.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// `input[index]` is NaN or infinite.
    NonFinite { input: PlantInput, index: usize },
    /// The articulated inertia about joint `joint`'s axis, D = S^T I^A S, is not positive
    /// (within round-off of the articulated inertia in the joint's units): a singular configuration such as
    /// gimbal lock of the virtual Euler joints, or a massless subtree.
    NonPositiveArticulatedInertia { joint: usize, value: f64 },
    /// A computed quantity came out non-finite from finite inputs (overflow).
    Overflow,
    /// The model breaks an invariant (see `Model::validate`).
    Model(ModelError),
    /// A step or period that is not finite and positive.
    InvalidStep { dt: f64 },
    /// An integrator setting out of range; the message names it.
    InvalidConfig(&'static str),
    /// The adaptive integrator needed a step below its minimum at time `t`.
    StepSizeTooSmall { t: f64, h: f64 },
    /// The adaptive integrator took more than its step budget before reaching the end.
    TooManySteps { t: f64, steps: usize },
    /// The control callback failed (its own message).
    Control(String),
}

impl core::fmt::Display for PlantError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            PlantError::NonFinite { input, index } => {
                write!(f, "non-finite {}[{index}]", input_name(*input))
            }
            PlantError::NonPositiveArticulatedInertia { joint, value } => write!(
                f,
                "articulated inertia about joint {joint} is not positive ({value:e}): singular configuration"
            ),
            PlantError::Overflow => write!(f, "forward dynamics overflowed to a non-finite value"),
            PlantError::Model(e) => write!(f, "invalid model: {e:?}"),
            PlantError::InvalidStep { dt } => write!(f, "step {dt} is not finite and positive"),
            PlantError::InvalidConfig(what) => write!(f, "invalid integrator setting: {what}"),
            PlantError::StepSizeTooSmall { t, h } => {
                write!(f, "adaptive step fell to {h:e} s at t = {t} s")
            }
            PlantError::TooManySteps { t, steps } => {
                write!(f, "adaptive integrator took {steps} steps and stopped at t = {t} s")
            }
            PlantError::Control(msg) => write!(f, "control callback failed: {msg}"),
        }
    }
}

impl std::error::Error for PlantError {}

fn input_name(i: PlantInput) -> &'static str {
    match i {
        PlantInput::Q => "q",
        PlantInput::Qd => "qd",
        PlantInput::Tau => "tau",
    }
}

fn check_finite<const N: usize>(x: &SVector<f64, N>, input: PlantInput) -> Result<(), PlantError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PlantError::NonFinite { input, index }),
        None => Ok(()),
    }
}

/// Caller-owned buffers of [`aba`] (about 0.8 kB per joint; box it for large N). After a call
/// the kinematic fields hold the state of that call.
#[derive(Clone, Debug)]
pub struct AbaWorkspace<const N: usize> {
    /// Pose of link i in its parent's frame, T_{p,i}(q_i).
    pub local_pose: [Transform; N],
    /// Pose of link i in N.
    pub link_pose: [Transform; N],
    /// Body twist of link i, in its own frame.
    pub twist: [Twist; N],
    /// Body acceleration of link i, in its own frame (pass 3).
    pub accel: [Twist; N],
    /// Velocity-product acceleration c_i.
    bias_accel: [Vector6<f64>; N],
    /// Articulated inertia I^A_i.
    art_inertia: [Matrix6<f64>; N],
    /// Articulated bias force p^A_i.
    bias_force: [Vector6<f64>; N],
    /// U_i = I^A_i S_i.
    u_force: [Vector6<f64>; N],
    /// D_i = S_i^T I^A_i S_i.
    d: [f64; N],
    /// u_i = tau_i - S_i^T p^A_i.
    u: [f64; N],
}

impl<const N: usize> AbaWorkspace<N> {
    pub fn new() -> Self {
        AbaWorkspace {
            local_pose: [Transform::IDENTITY; N],
            link_pose: [Transform::IDENTITY; N],
            twist: [Twist::ZERO; N],
            accel: [Twist::ZERO; N],
            bias_accel: [Vector6::zeros(); N],
            art_inertia: [Matrix6::zeros(); N],
            bias_force: [Vector6::zeros(); N],
            u_force: [Vector6::zeros(); N],
            d: [0.0; N],
            u: [0.0; N],
        }
    }

    /// Size of the workspace in bytes (no heap).
    pub const BYTES: usize = core::mem::size_of::<Self>();
}

impl<const N: usize> Default for AbaWorkspace<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Joint screw S_i in its own link frame, (omega, v).
fn joint_screw(kind: JointKind, axis: &[f64; 3]) -> Twist {
    let a = Vector3::new(axis[0], axis[1], axis[2]);
    match kind {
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

/// X^T I X for X = Ad_{T^-1}, T = T_{p,i} = (R, p): an articulated inertia of link i's frame
/// expressed in the parent's frame, in 3x3 blocks I = [[A, B], [B^T, C]]. With X = diag(R^T, R^T)
/// [[1, 0], [-[p], 1]]: rotate, A' = R A R^T (B', C' alike), then shift by p:
/// A'' = A' - B'[p] - (B'[p])^T - [p] C' [p], B'' = B' + [p] C', C'' = C'.
fn inertia_to_parent(ia: &Matrix6<f64>, t: &Transform) -> Matrix6<f64> {
    let (r, rt) = (t.r, t.r.transpose());
    let pm = skew(&t.p);
    let a = r * ia.fixed_view::<3, 3>(0, 0) * rt;
    let b = r * ia.fixed_view::<3, 3>(0, 3) * rt;
    let c = r * ia.fixed_view::<3, 3>(3, 3) * rt;
    let pc = pm * c;
    let bp = b * pm;
    let a2 = a - bp - bp.transpose() - pc * pm;
    let b2 = b + pc;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a2);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b2.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c);
    out
}

/// Pass 1: poses, body twists, velocity-product accelerations, rigid inertias and bias forces.
fn forward_pass<const N: usize>(
    model: &Model<N>,
    ws: &mut AbaWorkspace<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) {
    for (i, joint) in model.joints.iter().enumerate() {
        let s = joint_screw(joint.kind, &joint.axis);
        let x = Transform::from_pose(&joint.placement).compose(&screw_exp(&s, q[i]));
        let (v_p, pose_p) = match joint.parent {
            Some(p) => (ws.twist[p], ws.link_pose[p]),
            None => (Twist::ZERO, Transform::IDENTITY),
        };
        let vj = s.scale(qd[i]);
        let v = x.inv_act_twist(&v_p).add(&vj);
        let g = SpatialInertia::from_link(&joint.inertia);
        // v x* (I v) = -ad_v^T (I v).
        let h = g.mul_twist(&v);
        let bias = v.cross_dual_t(&h);
        ws.local_pose[i] = x;
        ws.link_pose[i] = pose_p.compose(&x);
        ws.twist[i] = v;
        ws.bias_accel[i] = v.cross(&vj).to_vector();
        ws.art_inertia[i] = g.to_matrix();
        ws.bias_force[i] = -bias.to_vector();
    }
}

/// Joint accelerations qdd = FD(q, qd, tau) by the articulated-body algorithm, no gravity.
/// `model` is taken by reference so that a plant can run on a modified copy (plant overrides).
pub fn aba<const N: usize>(
    model: &Model<N>,
    ws: &mut AbaWorkspace<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
) -> Result<SVector<f64, N>, PlantError> {
    aba_with_base_accel(model, ws, q, qd, tau, None)
}

/// [`aba`] in the uniform gravity field `gravity` (m/s^2, in N, e.g. (0, 0, -9.81) on the
/// ground). A zero vector gives exactly [`aba`]'s result.
pub fn aba_with_gravity<const N: usize>(
    model: &Model<N>,
    ws: &mut AbaWorkspace<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
    gravity: &Vector3<f64>,
) -> Result<SVector<f64, N>, PlantError> {
    if !gravity.iter().all(|x| x.is_finite()) {
        return Err(PlantError::InvalidConfig("gravity is not finite"));
    }
    let base = (*gravity != Vector3::zeros()).then(|| Twist {
        w: Vector3::zeros(),
        v: -gravity,
    });
    aba_with_base_accel(model, ws, q, qd, tau, base)
}

/// The three passes, with the base of the tree accelerating at `base_accel` (in N), `None` for
/// an unaccelerated base (kept apart from a zero twist so that the orbit case is unchanged).
fn aba_with_base_accel<const N: usize>(
    model: &Model<N>,
    ws: &mut AbaWorkspace<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
    base_accel: Option<Twist>,
) -> Result<SVector<f64, N>, PlantError> {
    check_finite(q, PlantInput::Q)?;
    check_finite(qd, PlantInput::Qd)?;
    check_finite(tau, PlantInput::Tau)?;
    forward_pass(model, ws, q, qd);

    for i in (0..N).rev() {
        let joint = &model.joints[i];
        let s = joint_screw(joint.kind, &joint.axis).to_vector();
        let ia = ws.art_inertia[i];
        let uf = ia * s;
        let d = s.dot(&uf);
        // Round-off is judged against the block of I^A in the joint's own units (kg m^2 for a
        // revolute joint, kg for a prismatic one): a light wrist on a heavy arm is not singular.
        let scale = match joint.kind {
            JointKind::Revolute => ia.fixed_view::<3, 3>(0, 0).amax(),
            JointKind::Prismatic => ia.fixed_view::<3, 3>(3, 3).amax(),
        };
        if d.is_nan() || d <= 1e-12 * scale || !d.is_finite() {
            return Err(PlantError::NonPositiveArticulatedInertia { joint: i, value: d });
        }
        let u = tau[i] - s.dot(&ws.bias_force[i]);
        ws.u_force[i] = uf;
        ws.d[i] = d;
        ws.u[i] = u;
        if let Some(p) = joint.parent {
            let i_a = ia - uf * (uf.transpose() / d);
            let p_a = ws.bias_force[i] + i_a * ws.bias_accel[i] + uf * (u / d);
            let t = ws.local_pose[i];
            ws.art_inertia[p] += inertia_to_parent(&i_a, &t);
            ws.bias_force[p] += t.act_wrench(&Wrench::from_vector(&p_a)).to_vector();
        }
    }

    let mut qdd = SVector::<f64, N>::zeros();
    for (i, joint) in model.joints.iter().enumerate() {
        let s = joint_screw(joint.kind, &joint.axis);
        let a_p = match joint.parent {
            Some(p) => ws.local_pose[i].inv_act_twist(&ws.accel[p]),
            None => match &base_accel {
                Some(a0) => ws.local_pose[i].inv_act_twist(a0),
                None => Twist::ZERO,
            },
        };
        let a = a_p.to_vector() + ws.bias_accel[i];
        let qddi = (ws.u[i] - ws.u_force[i].dot(&a)) / ws.d[i];
        qdd[i] = qddi;
        ws.accel[i] = Twist::from_vector(&(a + s.to_vector() * qddi));
    }
    if qdd.iter().all(|x| x.is_finite()) {
        Ok(qdd)
    } else {
        Err(PlantError::Overflow)
    }
}

/// The system's kinetic energy and total momentum at (q, qd), from the ABA's own pass 1
/// (body twists and link poses), for conservation checks of the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Invariants {
    /// Kinetic energy, J.
    pub kinetic_energy: f64,
    /// Total linear momentum in N, kg m/s.
    pub linear: Vector3<f64>,
    /// Total angular momentum about the origin of N, in N, kg m^2/s.
    pub angular: Vector3<f64>,
}

/// Kinetic energy and momentum (about the origin of N, in N) at (q, qd).
pub fn invariants<const N: usize>(
    model: &Model<N>,
    ws: &mut AbaWorkspace<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<Invariants, PlantError> {
    check_finite(q, PlantInput::Q)?;
    check_finite(qd, PlantInput::Qd)?;
    forward_pass(model, ws, q, qd);
    let mut energy = 0.0;
    let mut total = Wrench::ZERO;
    for (i, joint) in model.joints.iter().enumerate() {
        let g = SpatialInertia::from_link(&joint.inertia);
        let h = g.mul_twist(&ws.twist[i]);
        energy += 0.5 * ws.twist[i].dot(&h);
        total = total.add(&ws.link_pose[i].act_wrench(&h));
    }
    let out = Invariants {
        kinetic_energy: energy,
        linear: total.f,
        angular: total.m,
    };
    if energy.is_finite() && total.to_vector().iter().all(|x| x.is_finite()) {
        Ok(out)
    } else {
        Err(PlantError::Overflow)
    }
}
