//! Small fixed-size geometry on arrays (the importer needs no linear-algebra crate).

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub r: [[f64; 3]; 3],
    pub p: [f64; 3],
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        p: [0.0; 3],
    };
}

pub fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

pub fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

pub fn mat_vec(a: &[[f64; 3]; 3], x: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
}

pub fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// T_ab * T_bc.
pub fn compose(a: &Pose, b: &Pose) -> Pose {
    let p = mat_vec(&a.r, &b.p);
    Pose {
        r: mat_mul(&a.r, &b.r),
        p: [p[0] + a.p[0], p[1] + a.p[1], p[2] + a.p[2]],
    }
}

pub fn act_point(t: &Pose, x: &[f64; 3]) -> [f64; 3] {
    let y = mat_vec(&t.r, x);
    [y[0] + t.p[0], y[1] + t.p[1], y[2] + t.p[2]]
}

/// URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn rpy_to_matrix(rpy: &[f64; 3]) -> [[f64; 3]; 3] {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// R I R^T.
pub fn rotate_inertia(r: &[[f64; 3]; 3], i: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    mat_mul(&mat_mul(r, i), &transpose(r))
}

/// Two bodies' (mass, centre of mass, inertia about the centre of mass) as one body. A massless
/// body adds its rotational inertia only; two make a massless body at the first one's centre.
pub fn merge_inertia(
    m1: f64,
    c1: &[f64; 3],
    i1: &[[f64; 3]; 3],
    m2: f64,
    c2: &[f64; 3],
    i2: &[[f64; 3]; 3],
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    // A massless body moves no centre of mass (exactly, not to round-off).
    let m = m1 + m2;
    let c = if m2 == 0.0 {
        *c1
    } else if m1 == 0.0 {
        *c2
    } else {
        [0, 1, 2].map(|k| (m1 * c1[k] + m2 * c2[k]) / m)
    };
    let mut i = [[0.0; 3]; 3];
    for (mk, ck, ik) in [(m1, c1, i1), (m2, c2, i2)] {
        let d = [ck[0] - c[0], ck[1] - c[1], ck[2] - c[2]];
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for a in 0..3 {
            for b in 0..3 {
                let delta = if a == b { 1.0 } else { 0.0 };
                i[a][b] += ik[a][b] + mk * (d2 * delta - d[a] * d[b]);
            }
        }
    }
    (m, c, i)
}
