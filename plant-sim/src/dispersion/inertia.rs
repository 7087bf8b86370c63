//! Physical dispersion of a rotational inertia (issue 23): the principal moments each scaled by
//! (1 + d_i) and the principal axes turned by a small rotation, I' = R V diag(m') V' R', with V
//! the principal axes of the nominal I and R = exp(theta [a]x) about a uniformly random unit
//! axis a (Rodrigues' formula). A rigid body's inertia has positive principal moments obeying
//! the triangle inequality m_i <= m_j + m_k (Featherstone, Rigid Body Dynamics Algorithms,
//! 2008, 2.16; the URDF importer's check): a draw that breaks it is redrawn by the caller.

use super::rng::Stream;
use super::spec::Dist;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Whether `i` (symmetric) is a rigid body's rotational inertia: positive principal moments
/// obeying the triangle inequality (with a relative tolerance of 1e-12 for round-off).
pub fn is_physical(i: &[[f64; 3]; 3]) -> bool {
    let m = Matrix3::from_fn(|r, c| i[r][c]);
    if (m - m.transpose()).abs().max() > 1e-12 * m.abs().max() {
        return false;
    }
    let e = SymmetricEigen::new(m).eigenvalues;
    let tol = 1e-12 * e.abs().max();
    e.iter().all(|v| *v > 0.0) && (0..3).all(|k| e[k] <= e[(k + 1) % 3] + e[(k + 2) % 3] + tol)
}

/// One draw from `moments` and `rotation` applied to the nominal inertia `i0`.
pub fn draw(
    i0: &[[f64; 3]; 3],
    moments: &Dist,
    rotation: &Dist,
    s: &mut Stream,
    deviation: impl Fn(&Dist, &mut Stream) -> f64,
) -> [[f64; 3]; 3] {
    let m0 = Matrix3::from_fn(|r, c| i0[r][c]);
    let e = SymmetricEigen::new(m0);
    let scaled = Vector3::from_fn(|k, _| e.eigenvalues[k] * (1.0 + deviation(moments, s)));
    let theta = deviation(rotation, s);
    let axis = loop {
        let a = Vector3::new(s.normal(), s.normal(), s.normal());
        let n = a.norm();
        if n > 1e-6 {
            break a / n;
        }
    };
    let r = rodrigues(&axis, theta);
    let v = r * e.eigenvectors;
    let m = v * Matrix3::from_diagonal(&scaled) * v.transpose();
    // Exactly symmetric: the mean of the two triangles.
    let mut out = [[0.0; 3]; 3];
    for (rr, row) in out.iter_mut().enumerate() {
        for (cc, x) in row.iter_mut().enumerate() {
            *x = 0.5 * (m[(rr, cc)] + m[(cc, rr)]);
        }
    }
    out
}

/// exp(theta [a]x) for a unit axis a.
fn rodrigues(a: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let k = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
    Matrix3::identity() + k * libm::sin(theta) + k * k * (1.0 - libm::cos(theta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physical_rules() {
        assert!(is_physical(&[
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.9]
        ]));
        // 1 + 1 < 2.5: no rigid body.
        assert!(!is_physical(&[
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 2.5]
        ]));
        assert!(!is_physical(&[
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0]
        ]));
        assert!(!is_physical(&[
            [1.0, 0.1, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0]
        ]));
    }

    /// With no moment change, a rotation keeps the principal moments (the trace and the
    /// eigenvalues) and turns the axes by the drawn angle.
    #[test]
    fn a_rotation_keeps_the_moments() {
        let i0 = [[3.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.5]];
        let mut s = Stream::new(3, "x");
        let zero = Dist::Fixed(0.0);
        let angle = Dist::Fixed(0.1);
        let dev = |d: &Dist, _: &mut Stream| match d {
            Dist::Fixed(v) => *v,
            _ => unreachable!(),
        };
        let i = draw(&i0, &zero, &angle, &mut s, dev);
        let m = Matrix3::from_fn(|r, c| i[r][c]);
        let mut e: Vec<f64> = SymmetricEigen::new(m).eigenvalues.iter().copied().collect();
        e.sort_by(f64::total_cmp);
        for (a, b) in e.iter().zip([1.5, 2.0, 3.0]) {
            assert!((a - b).abs() < 1e-13, "{e:?}");
        }
        assert!(m[(0, 1)].abs() + m[(0, 2)].abs() + m[(1, 2)].abs() > 1e-3);
        assert!(is_physical(&i));
    }
}
