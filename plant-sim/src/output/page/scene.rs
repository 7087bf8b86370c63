//! The robot of a page: its shapes (`urdf_import::parse_visuals`, each in the link frame of the
//! joint that carries it) and, per displayed frame, the world pose of every link and tool frame
//! as the controller's forward kinematics computes it (`controller::dynamics::fk`, paper Eq. 1).
//! The page only places shapes at these poses: what it draws is what the controller computes,
//! so its frame conventions are the controller's by construction.
//!
//! Poses travel as little-endian f64 in base64 (exact to the bit): per frame, the model's links
//! in coordinate order and then its tool frames, each `px py pz qx qy qz qw` (position in m,
//! unit quaternion of the rotation N <- link).

use super::encode::f64_base64;
use controller::dynamics::fk::forward_kinematics;
use controller::multibody::spatial::Transform;
use controller::{Data, Model};
use nalgebra::{Matrix3, Rotation3, SVector, UnitQuaternion};
use serde::Serialize;

/// Numbers per pose in [`Track::poses`].
pub const POSE_LEN: usize = 7;

/// What the page needs to build the robot once: body (link) names, tool names, shapes.
#[derive(Clone, Debug, Serialize)]
pub struct SceneModel {
    pub name: String,
    /// The link of each joint, in coordinate order (the bodies the poses place).
    pub bodies: Vec<String>,
    pub tools: Vec<String>,
    /// The body the camera follows: the heaviest link (the spacecraft's base).
    pub base_body: usize,
    pub shapes: Vec<Shape>,
}

/// One shape: in the frame of body `body` (`None`: fixed in the world), at `p`, rotated by the
/// unit quaternion `q` (x, y, z, w).
#[derive(Clone, Debug, Serialize)]
pub struct Shape {
    pub body: Option<usize>,
    pub name: String,
    pub p: [f64; 3],
    pub q: [f64; 4],
    /// `{"box": [x, y, z]}`, `{"cylinder": [radius, length]}` (axis z) or `{"sphere": radius}`.
    pub geometry: serde_json::Value,
    pub rgba: [f64; 4],
}

impl SceneModel {
    /// The scene of `model` with the shapes of the URDF `urdf_text` it was built from.
    pub fn new<const N: usize>(model: &Model<N>, urdf_text: &str) -> Result<Self, String> {
        let visuals = urdf_import::parse_visuals(urdf_text).map_err(|e| e.to_string())?;
        let shapes = visuals
            .into_iter()
            .map(|v| {
                let geometry = match v.geometry {
                    urdf_import::Geometry::Box { size } => serde_json::json!({ "box": size }),
                    urdf_import::Geometry::Cylinder { radius, length } => {
                        serde_json::json!({ "cylinder": [radius, length] })
                    }
                    urdf_import::Geometry::Sphere { radius } => {
                        serde_json::json!({ "sphere": radius })
                    }
                };
                Shape {
                    body: v.carrier,
                    name: format!("{}/{}", v.link, v.name),
                    p: v.origin.p,
                    q: quaternion(&Matrix3::from_fn(|i, j| v.origin.r[i][j])),
                    geometry,
                    rgba: v.rgba.unwrap_or([0.7, 0.7, 0.7, 1.0]),
                }
            })
            .collect();
        let base_body = (0..N)
            .max_by(|&a, &b| {
                let m = |i: usize| model.joints[i].inertia.mass;
                m(a).total_cmp(&m(b))
            })
            .unwrap_or(0);
        Ok(SceneModel {
            name: model.name.to_string(),
            bodies: model.joints.iter().map(|j| j.link.to_string()).collect(),
            tools: model
                .tool_frames()
                .iter()
                .map(|t| t.name.to_string())
                .collect(),
            base_body,
            shapes,
        })
    }
}

/// (x, y, z, w) of the unit quaternion of the rotation matrix `r`.
fn quaternion(r: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    [q.i, q.j, q.k, q.w]
}

/// One robot's motion: the displayed frames (times, the source rows they come from, the poses).
#[derive(Clone, Debug, Serialize)]
pub struct Track {
    pub label: String,
    /// Time of each frame, s.
    pub t: Vec<f64>,
    /// Row (0-based, after the header) of the source trajectory each frame shows.
    pub rows: Vec<usize>,
    /// Poses, [`POSE_LEN`] numbers per body and tool per frame, f64 little-endian, base64.
    pub poses: String,
}

/// The pose of every link then every tool frame at `q`, appended to `out` (the controller's
/// forward kinematics; a non-finite q is an error naming the row).
fn push_poses<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    forward_kinematics(model, data, q).map_err(|e| format!("forward kinematics: {e:?}"))?;
    let tools = model.n_tools;
    for x in data.world_pose.iter().chain(&data.world_tool_pose[..tools]) {
        push_transform(x, out);
    }
    Ok(())
}

fn push_transform(x: &Transform, out: &mut Vec<f64>) {
    out.extend_from_slice(x.p.as_slice());
    out.extend_from_slice(&quaternion(&x.r));
}

/// The frames to display of a trajectory sampled at times `t`: every `stride`-th row and the
/// last one (the final state is always shown).
pub fn frame_rows(n: usize, stride: usize) -> Vec<usize> {
    let stride = stride.max(1);
    let mut rows: Vec<usize> = (0..n).step_by(stride).collect();
    if n > 0 && rows.last() != Some(&(n - 1)) {
        rows.push(n - 1);
    }
    rows
}

/// The track of `q_at(row)` at `rows` of a trajectory with times `t`.
pub fn track<const N: usize>(
    model: &Model<N>,
    label: &str,
    t: &[f64],
    rows: &[usize],
    q_at: impl Fn(usize) -> SVector<f64, N>,
) -> Result<Track, String> {
    let mut data = Box::new(Data::<N>::new());
    let mut poses = Vec::with_capacity(rows.len() * (N + model.n_tools) * POSE_LEN);
    for &r in rows {
        push_poses(model, &mut data, &q_at(r), &mut poses)
            .map_err(|e| format!("{label}: row {} (t = {} s): {e}", r + 1, t[r]))?;
    }
    Ok(Track {
        label: label.to_string(),
        t: rows.iter().map(|&r| t[r]).collect(),
        rows: rows.to_vec(),
        poses: f64_base64(&poses),
    })
}

/// One frame at `q` (the target pose's ghost).
pub fn still<const N: usize>(
    model: &Model<N>,
    label: &str,
    q: &SVector<f64, N>,
) -> Result<Track, String> {
    track(model, label, &[0.0], &[0], |_| *q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_keep_the_last_row() {
        assert_eq!(frame_rows(10, 4), vec![0, 4, 8, 9]);
        assert_eq!(frame_rows(9, 4), vec![0, 4, 8]);
        assert_eq!(frame_rows(1, 20), vec![0]);
        assert!(frame_rows(0, 20).is_empty());
    }

    #[test]
    fn quaternions_rotate_as_the_matrix_does() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.5);
        let [x, y, z, w] = quaternion(r.matrix());
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let v = nalgebra::Vector3::new(0.2, -0.7, 1.3);
        assert!((q * v - r * v).norm() < 1e-15);
    }
}
