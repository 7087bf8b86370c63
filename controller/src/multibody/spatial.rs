//! Screw-theory spatial algebra (Lynch & Park, Modern Robotics ch. 3 and 8): twists
//! V = (omega, v), wrenches F = (m, f), rigid transforms, their adjoints and the rigid-body
//! inertia, on 3-vectors so that no 6x6 adjoint matrix is ever formed.

use crate::multibody::model::{Inertia, Pose};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Twist: angular velocity `w` and linear velocity `v` of the point at the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    pub w: Vector3<f64>,
    pub v: Vector3<f64>,
}

/// Wrench: moment `m` about the frame origin and force `f`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub m: Vector3<f64>,
    pub f: Vector3<f64>,
}

impl Twist {
    pub const ZERO: Twist = Twist {
        w: Vector3::new(0.0, 0.0, 0.0),
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Twist {
            w: Vector3::new(x[0], x[1], x[2]),
            v: Vector3::new(x[3], x[4], x[5]),
        }
    }
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.w.x, self.w.y, self.w.z, self.v.x, self.v.y, self.v.z)
    }
    #[inline]
    pub fn scale(&self, s: f64) -> Twist {
        Twist {
            w: self.w * s,
            v: self.v * s,
        }
    }
    #[inline]
    pub fn add(&self, o: &Twist) -> Twist {
        Twist {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
    /// Lie bracket ad_self(o) = [self, o] (MR Eq. 8.38).
    #[inline]
    pub fn cross(&self, o: &Twist) -> Twist {
        Twist {
            w: self.w.cross(&o.w),
            v: self.w.cross(&o.v) + self.v.cross(&o.w),
        }
    }
    /// ad_self^T F (MR Eq. 8.38): the dual bracket acting on a wrench.
    #[inline]
    pub fn cross_dual_t(&self, f: &Wrench) -> Wrench {
        Wrench {
            m: -(self.w.cross(&f.m) + self.v.cross(&f.f)),
            f: -self.w.cross(&f.f),
        }
    }
    /// Power pairing F^T V.
    #[inline]
    pub fn dot(&self, f: &Wrench) -> f64 {
        self.w.dot(&f.m) + self.v.dot(&f.f)
    }
}

impl Wrench {
    pub const ZERO: Wrench = Wrench {
        m: Vector3::new(0.0, 0.0, 0.0),
        f: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Wrench {
            m: Vector3::new(x[0], x[1], x[2]),
            f: Vector3::new(x[3], x[4], x[5]),
        }
    }
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.m.x, self.m.y, self.m.z, self.f.x, self.f.y, self.f.z)
    }
    #[inline]
    pub fn add(&self, o: &Wrench) -> Wrench {
        Wrench {
            m: self.m + o.m,
            f: self.f + o.f,
        }
    }
    #[inline]
    pub fn sub(&self, o: &Wrench) -> Wrench {
        Wrench {
            m: self.m - o.m,
            f: self.f - o.f,
        }
    }
}

/// Rigid transform T_ab (x_a = r x_b + p) in nalgebra form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn from_pose(p: &Pose) -> Self {
        Transform {
            r: Matrix3::new(
                p.r[0][0], p.r[0][1], p.r[0][2], p.r[1][0], p.r[1][1], p.r[1][2], p.r[2][0],
                p.r[2][1], p.r[2][2],
            ),
            p: Vector3::new(p.p[0], p.p[1], p.p[2]),
        }
    }
    #[inline]
    pub fn to_pose(&self) -> Pose {
        let r = &self.r;
        Pose {
            r: [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            p: [self.p.x, self.p.y, self.p.z],
        }
    }
    /// T_ab * T_bc.
    #[inline]
    pub fn compose(&self, o: &Transform) -> Transform {
        Transform {
            r: self.r * o.r,
            p: self.r * o.p + self.p,
        }
    }
    #[inline]
    pub fn inverse(&self) -> Transform {
        let rt = self.r.transpose();
        Transform {
            r: rt,
            p: -(rt * self.p),
        }
    }
    /// Ad_T V: a twist in frame b expressed in frame a.
    #[inline]
    pub fn act_twist(&self, t: &Twist) -> Twist {
        let w = self.r * t.w;
        Twist {
            w,
            v: self.r * t.v + self.p.cross(&w),
        }
    }
    /// Ad_T^-1 V: a twist in frame a expressed in frame b.
    #[inline]
    pub fn inv_act_twist(&self, t: &Twist) -> Twist {
        Twist {
            w: self.r.tr_mul(&t.w),
            v: self.r.tr_mul(&(t.v - self.p.cross(&t.w))),
        }
    }
    /// Ad_{T^-1}^T F: a wrench in frame b expressed in frame a.
    #[inline]
    pub fn act_wrench(&self, w: &Wrench) -> Wrench {
        let f = self.r * w.f;
        Wrench {
            m: self.r * w.m + self.p.cross(&f),
            f,
        }
    }
    /// A wrench in frame a expressed in frame b.
    #[inline]
    pub fn inv_act_wrench(&self, w: &Wrench) -> Wrench {
        Wrench {
            m: self.r.tr_mul(&(w.m - self.p.cross(&w.f))),
            f: self.r.tr_mul(&w.f),
        }
    }
    /// The point x_b expressed in a.
    #[inline]
    pub fn act_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }
}

/// Skew-symmetric matrix [x] with [x] y = x cross y.
#[inline]
pub fn skew(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// Exponential of a screw S = (w, v) times theta (MR Prop. 3.25; Rodrigues for the rotation).
#[inline]
pub fn screw_exp(s: &Twist, theta: f64) -> Transform {
    let wn = s.w.norm();
    if wn == 0.0 {
        return Transform {
            r: Matrix3::identity(),
            p: s.v * theta,
        };
    }
    // A screw with |w| != 1 is rescaled so that the formula's unit-axis form applies.
    let w = s.w / wn;
    let v = s.v / wn;
    let th = theta * wn;
    let (sn, cs) = (libm::sin(th), libm::cos(th));
    let k = skew(&w);
    let k2 = k * k;
    let r = Matrix3::identity() + k * sn + k2 * (1.0 - cs);
    let g = Matrix3::identity() * th + k * (1.0 - cs) + k2 * (th - sn);
    Transform { r, p: g * v }
}

/// Rigid-body inertia about a frame origin, by its ten parameters: mass, first moment h = m c,
/// rotational inertia about the origin. Composite inertias add parameter-wise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub i_o: Matrix3<f64>,
}

impl SpatialInertia {
    pub const ZERO: SpatialInertia = SpatialInertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i_o: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From a link's inertia in its own frame.
    #[inline]
    pub fn from_link(li: &Inertia) -> Self {
        let c = Vector3::new(li.com[0], li.com[1], li.com[2]);
        let ic = Transform::from_pose(&Pose {
            r: li.inertia_com,
            p: [0.0; 3],
        })
        .r;
        Self::from_com(li.mass, &c, &ic)
    }
    /// From mass, centre of mass and rotational inertia about the centre of mass (parallel-axis).
    #[inline]
    pub fn from_com(mass: f64, c: &Vector3<f64>, ic: &Matrix3<f64>) -> Self {
        let sc = skew(c);
        SpatialInertia {
            mass,
            h: c * mass,
            i_o: ic - sc * sc * mass,
        }
    }
    /// The same body's inertia expressed in frame a, given T_ab (self expressed in b):
    /// h_a = R h + m p, I_a = R I R' - (p h_a' + h_a p') + 2 (h_a . p) 1 - m (p p' - |p|^2 1),
    /// the parallel-axis theorem written without forming the centre of mass (no division).
    #[inline]
    pub fn transformed(&self, t: &Transform) -> Self {
        let p = t.p;
        let h_rot = t.r * self.h;
        let h = h_rot + p * self.mass;
        let ph = p * h_rot.transpose();
        let hp = h_rot.dot(&p);
        let mut i_o = t.r * self.i_o * t.r.transpose()
            - ph
            - ph.transpose()
            - (p * p.transpose()) * self.mass;
        let d = 2.0 * hp + self.mass * p.norm_squared();
        i_o[(0, 0)] += d;
        i_o[(1, 1)] += d;
        i_o[(2, 2)] += d;
        SpatialInertia {
            mass: self.mass,
            h,
            i_o,
        }
    }
    #[inline]
    pub fn add(&self, o: &SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            i_o: self.i_o + o.i_o,
        }
    }
    /// Momentum G V of a body moving with twist V.
    #[inline]
    pub fn mul_twist(&self, t: &Twist) -> Wrench {
        Wrench {
            m: self.i_o * t.w + self.h.cross(&t.v),
            f: t.v * self.mass - self.h.cross(&t.w),
        }
    }
    /// Kinetic energy 1/2 V^T G V.
    #[inline]
    pub fn kinetic_energy(&self, t: &Twist) -> f64 {
        0.5 * t.dot(&self.mul_twist(t))
    }
    /// The 6x6 matrix of the inertia in (angular, linear) ordering.
    #[inline]
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let sh = skew(&self.h);
        let mut g = Matrix6::zeros();
        g.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.i_o);
        g.fixed_view_mut::<3, 3>(0, 3).copy_from(&sh);
        g.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sh));
        g.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.mass));
        g
    }
}
