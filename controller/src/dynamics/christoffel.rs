//! Christoffel-consistent Coriolis matrix, C qd = c and Mdot = C + C^T, in the inertial frame N
//! (Garofalo, Ott, Albu-Schaeffer, "On the closed form computation of the dynamic matrices and
//! their differentiations", IROS 2013; Echeandia & Wensing 2021, Eq. 11):
//! C = sum_i J_i^T (I_i Jd_i + B_i J_i), B_i = 1/2 [ (v_i x*) I_i - I_i (v_i x) + (I_i v_i) xbar* ],
//! gathered over subtrees as M is in the CRBA.

use crate::dynamics::crba::composite_inertias;
use crate::dynamics::error::{check_finite, DynamicsError, Input};
use crate::dynamics::fk::forward_kinematics;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use crate::multibody::spatial::{skew, SpatialInertia, Twist};
use nalgebra::{Matrix6, SVector, Vector6};

/// B(v) for one body with inertia `g` about the origin of N moving with twist `v` in N.
fn body_factor(g: &SpatialInertia, v: &Twist) -> Matrix6<f64> {
    let (sw, sv) = (skew(&v.w), skew(&v.v));
    // Motion cross product (v x) in (angular, linear) ordering; (v x*) = -(v x)^T.
    let mut vx = Matrix6::zeros();
    vx.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
    vx.fixed_view_mut::<3, 3>(3, 0).copy_from(&sv);
    vx.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
    let gm = g.to_matrix();
    let h = g.mul_twist(v);
    // (h xbar*) v = v x* h: [[-[n], -[f]], [-[f], 0]].
    let (sn, sf) = (skew(&h.m), skew(&h.f));
    let mut hx = Matrix6::zeros();
    hx.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-sn));
    hx.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sf));
    hx.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sf));
    (-(vx.transpose() * gm) - gm * vx + hx) * 0.5
}

/// The Christoffel-consistent C(q, qd) into `data.coriolis`.
pub fn coriolis_matrix_christoffel<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    check_finite(qd, Input::Qd)?;
    forward_kinematics(model, data, q)?;
    composite_inertias(model, data);
    for (i, joint) in model.joints.iter().enumerate() {
        let v_parent = match joint.parent {
            Some(p) => data.world_twist[p],
            None => Twist::ZERO,
        };
        let s = data.world_screw[i];
        data.world_screw_rate[i] = v_parent.cross(&s);
        data.world_twist[i] = v_parent.add(&s.scale(qd[i]));
        data.world_composite_b[i] = body_factor(&data.world_inertia[i], &data.world_twist[i]);
    }
    for i in (0..N).rev() {
        if let Some(p) = model.joints[i].parent {
            let bi = data.world_composite_b[i];
            data.world_composite_b[p] += bi;
        }
    }
    data.coriolis.as_mut_slice().fill(0.0);
    for d in 0..N {
        let s_d = data.world_screw[d].to_vector();
        let ic = &data.world_composite_inertia[d];
        let b = &data.world_composite_b[d];
        // a_d = Ic_d Sdot_d + Bc_d S_d, b_d = Ic_d S_d, e_d = Bc_d^T S_d.
        let a_d = ic.mul_twist(&data.world_screw_rate[d]).to_vector() + b * s_d;
        let b_d = ic.mul_twist(&data.world_screw[d]).to_vector();
        let e_d: Vector6<f64> = b.tr_mul(&s_d);
        data.coriolis[(d, d)] = s_d.dot(&a_d);
        let mut k = model.joints[d].parent;
        while let Some(a) = k {
            let s_a = data.world_screw[a].to_vector();
            let sdot_a = data.world_screw_rate[a].to_vector();
            data.coriolis[(d, a)] = b_d.dot(&sdot_a) + e_d.dot(&s_a);
            data.coriolis[(a, d)] = s_a.dot(&a_d);
            k = model.joints[a].parent;
        }
    }
    if data.coriolis.as_slice().iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}
