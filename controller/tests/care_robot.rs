//! The Riccati solver on the 20-DoF robot's own SDC (paper Eq. 12) at random states, with the
//! paper's weights (Table 3): residuals, the two solutions' defining properties, and the E
//! identity, each checked independently with plain nalgebra.

mod common;

use common::Rng;
use controller::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
use controller::linalg::{
    lyapunov, CareOptions, CareWorkspace, LyapunovForm, LyapunovWorkspace, Weight,
};
use controller::models::SMS20;
use controller::Data;
use nalgebra::{DMatrix, SMatrix, U20, U40, U80};

#[test]
fn care_on_the_robot_sdc_at_random_states() {
    let mut q_w = SMatrix::<f64, 40, 40>::zeros();
    let mut r_w = SMatrix::<f64, 20, 20>::zeros();
    for i in 0..40 {
        q_w[(i, i)] = if i < 6 {
            10.0
        } else if i < 20 {
            8.0
        } else {
            1.0
        };
    }
    for i in 0..20 {
        r_w[(i, i)] = if i < 6 { 1e-3 } else { 10.0 };
    }
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    let mut ws = Box::new(CareWorkspace::new(U40, U20, U80).unwrap());
    let mut lyap = Box::new(LyapunovWorkspace::new(U40));
    let mut rng = Rng::new(31);
    for k in 0..12 {
        let q = rng.vector::<20>(1.5);
        let qd = rng.vector::<20>(0.5);
        let choice = if k % 2 == 0 {
            CoriolisChoice::PseudoInverse
        } else {
            CoriolisChoice::Christoffel
        };
        sdc(&SMS20, &mut data, &mut out, &q, &qd, choice).unwrap();
        let rep = ws
            .solve_cold(
                &out.a,
                &out.b,
                Weight::dense(&q_w).unwrap(),
                &r_w,
                &CareOptions::default(),
            )
            .unwrap();
        assert!(
            rep.stabilizing.unwrap().residual <= 1e-10
                && rep.antistabilizing.unwrap().residual <= 1e-10,
            "{rep:?}"
        );

        // Independent residuals and properties.
        let a = DMatrix::from_column_slice(40, 40, out.a.as_slice());
        let b = DMatrix::from_column_slice(40, 20, out.b.as_slice());
        let qm = DMatrix::from_column_slice(40, 40, q_w.as_slice());
        let rinv = DMatrix::from_column_slice(20, 20, r_w.as_slice())
            .try_inverse()
            .unwrap();
        let s = &b * rinv * b.transpose();
        let kp = DMatrix::from_column_slice(40, 40, ws.stabilizing().as_slice());
        let km = DMatrix::from_column_slice(40, 40, ws.antistabilizing().as_slice());
        for (name, kk) in [("K+", &kp), ("K-", &km)] {
            let res = a.transpose() * kk + kk * &a - kk * &s * kk + &qm;
            let scale = 2.0 * (kk * &a).norm() + (kk * &s * kk).norm() + qm.norm();
            assert!(
                res.norm() / scale <= 1e-10,
                "state {k}: {name} residual {}",
                res.norm() / scale
            );
        }
        let eig = |m: DMatrix<f64>| {
            m.complex_eigenvalues()
                .iter()
                .map(|z| z.re)
                .collect::<Vec<f64>>()
        };
        assert!(
            eig(&a - &s * &kp).iter().all(|&re| re < 0.0),
            "state {k}: A - S K+ not Hurwitz"
        );
        assert!(
            eig(&a - &s * &km).iter().all(|&re| re > 0.0),
            "state {k}: A - S K- not anti-Hurwitz"
        );
        let gap = &kp - &km;
        assert!(
            gap.clone().cholesky().is_some(),
            "state {k}: K+ - K- not positive definite"
        );
        assert!(
            km.clone().map(|x| -x).cholesky().is_some(),
            "state {k}: K- not negative definite"
        );

        // E from the Lyapunov equation (A - S K-) E + E (A - S K-)' = S equals (K+ - K-)^-1.
        let acl = SMatrix::<f64, 40, 40>::from_column_slice((&a - &s * &km).as_slice());
        let s_fixed = SMatrix::<f64, 40, 40>::from_column_slice(s.as_slice());
        let mut e = SMatrix::<f64, 40, 40>::zeros();
        let lr = lyapunov(&mut lyap, &acl, &s_fixed, LyapunovForm::Standard, &mut e).unwrap();
        assert!(lr.residual <= 1e-12, "{lr:?}");
        let e_identity = gap.try_inverse().unwrap();
        let e_dyn = DMatrix::from_column_slice(40, 40, e.as_slice());
        let rel = (&e_dyn - &e_identity).norm() / e_identity.norm();
        assert!(rel <= 1e-8, "state {k}: E vs (K+ - K-)^-1: {rel}");
    }
}
