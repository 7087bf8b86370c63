//! Invariants of the screw-theory dynamics on the 20-DoF robot and on a second, random-ish tree.

mod common;

use common::{rel_err, Rng};
use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::{coriolis_matrix_pinv, coriolis_vector};
use controller::dynamics::crba::crba;
use controller::dynamics::energy::kinetic_energy;
use controller::dynamics::fk::forward_kinematics;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::models::SMS20;
use controller::multibody::spatial::{Transform, Wrench};
use controller::{Data, DynamicsError, Input, Model, State, ToolWrench};
use nalgebra::{SMatrix, SVector, Vector3};

const N: usize = 20;
type V = SVector<f64, N>;
type Mat = SMatrix<f64, N, N>;

/// A random state: base within 2 m and 1 rad, arm joints within 2 rad, rates within 1.
fn state(rng: &mut Rng) -> (V, V, V) {
    let mut q: V = rng.vector(2.0);
    for k in 0..3 {
        q[k] = rng.sym(2.0);
    }
    for k in 3..6 {
        q[k] = rng.sym(1.0);
    }
    (q, rng.vector(1.0), rng.vector(1.0))
}

fn mass(model: &Model<N>, data: &mut Data<N>, q: &V) -> Mat {
    crba(model, data, q).unwrap();
    data.mass
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng::new(1);
    let mut data = Data::new();
    for _ in 0..200 {
        let (q, _, _) = state(&mut rng);
        let m = mass(&SMS20, &mut data, &q);
        assert!(rel_err(&m, &m.transpose(), 1.0) < 1e-14);
        let eig = m.symmetric_eigenvalues();
        assert!(
            eig.min() > 0.0,
            "M not positive definite: min eigenvalue {}",
            eig.min()
        );
        // The total mass sits on the base translation block: M[0..3,0..3] = m_total I.
        let mt = SMS20.total_mass();
        for a in 0..3 {
            assert!((m[(a, a)] - mt).abs() < 1e-10 * mt);
        }
    }
}

#[test]
fn algorithm_1_equals_crba() {
    let mut rng = Rng::new(2);
    let mut data = Data::new();
    for _ in 0..50 {
        let (q, _, _) = state(&mut rng);
        mass_matrix_rnea(&SMS20, &mut data, &q).unwrap();
        let m1 = data.mass;
        let m2 = mass(&SMS20, &mut data, &q);
        // Relative to each entry's scale: the matrix spans 1e-4 (wrist) to 1e3 (base mass).
        for i in 0..N {
            for j in 0..N {
                let scale = (m2[(i, i)] * m2[(j, j)]).sqrt();
                assert!(
                    (m1[(i, j)] - m2[(i, j)]).abs() <= 1e-12 * scale,
                    "M[{i},{j}]: {} vs {}",
                    m1[(i, j)],
                    m2[(i, j)]
                );
            }
        }
    }
}

#[test]
fn rnea_equals_m_qdd_plus_c() {
    let mut rng = Rng::new(3);
    let mut data = Data::new();
    for _ in 0..50 {
        let (q, qd, qdd) = state(&mut rng);
        let m = mass(&SMS20, &mut data, &q);
        coriolis_vector(&SMS20, &mut data, &q, &qd).unwrap();
        let c = data.coriolis_vector;
        rnea(&SMS20, &mut data, &q, &qd, &qdd, &[]).unwrap();
        let tau = data.tau;
        assert!(rel_err(&tau, &(m * qdd + c), 1.0) < 1e-12);
    }
}

#[test]
fn both_coriolis_matrices_reproduce_c() {
    let mut rng = Rng::new(4);
    let mut data = Data::new();
    for _ in 0..50 {
        let (q, qd, _) = state(&mut rng);
        coriolis_vector(&SMS20, &mut data, &q, &qd).unwrap();
        let c = data.coriolis_vector;
        coriolis_matrix_pinv(&SMS20, &mut data, &q, &qd).unwrap();
        assert!(rel_err(&(data.coriolis * qd), &c, 1e-3) < 1e-12);
        coriolis_matrix_christoffel(&SMS20, &mut data, &q, &qd).unwrap();
        assert!(rel_err(&(data.coriolis * qd), &c, 1e-3) < 1e-10);
    }
    // Eq. 7 at rest: C = 0.
    coriolis_matrix_pinv(&SMS20, &mut data, &V::zeros(), &V::zeros()).unwrap();
    assert_eq!(data.coriolis, Mat::zeros());
}

#[test]
fn christoffel_coriolis_satisfies_mdot_equals_c_plus_ct() {
    let mut rng = Rng::new(5);
    let mut data = Data::new();
    for _ in 0..20 {
        let (q, qd, _) = state(&mut rng);
        // Mdot along qd by a fourth-order central difference.
        let h = 1e-4;
        let mp1 = mass(&SMS20, &mut data, &(q + qd * h));
        let mm1 = mass(&SMS20, &mut data, &(q - qd * h));
        let mp2 = mass(&SMS20, &mut data, &(q + qd * (2.0 * h)));
        let mm2 = mass(&SMS20, &mut data, &(q - qd * (2.0 * h)));
        let mdot = (mm2 - mp2 + (mp1 - mm1) * 8.0) / (12.0 * h);
        coriolis_matrix_christoffel(&SMS20, &mut data, &q, &qd).unwrap();
        let c = data.coriolis;
        let e = rel_err(&(c + c.transpose()), &mdot, 1e-3);
        assert!(e < 1e-8, "Mdot vs C + C^T: relative error {e}");
        // Skew-symmetry of Mdot - 2C (the passivity property it is used for).
        let n = mdot - c * 2.0;
        assert!(rel_err(&(n + n.transpose()), &Mat::zeros(), mdot.amax()) < 1e-8);
    }
}

#[test]
fn kinetic_energy_from_twists_equals_quadratic_form() {
    let mut rng = Rng::new(6);
    let mut data = Data::new();
    for _ in 0..50 {
        let (q, qd, _) = state(&mut rng);
        let m = mass(&SMS20, &mut data, &q);
        let t_quad = 0.5 * qd.dot(&(m * qd));
        let t_links = kinetic_energy(&SMS20, &mut data, &q, &qd).unwrap();
        assert!(
            (t_quad - t_links).abs() <= 1e-12 * t_quad.abs().max(1e-9),
            "{t_quad} vs {t_links}"
        );
    }
}

#[test]
fn product_of_exponentials_matches_recursive_link_transforms() {
    let mut rng = Rng::new(7);
    let mut data = Data::new();
    for _ in 0..20 {
        let (q, qd, qdd) = state(&mut rng);
        forward_kinematics(&SMS20, &mut data, &q).unwrap();
        let poe = data.world_pose;
        let tools = data.world_tool_pose;
        rnea(&SMS20, &mut data, &q, &qd, &qdd, &[]).unwrap();
        // Compose the RNEA's local transforms T_{p,i}(q) down the tree.
        let mut world = [Transform::IDENTITY; N];
        for (i, j) in SMS20.joints.iter().enumerate() {
            world[i] = match j.parent {
                Some(p) => world[p].compose(&controller_local(&data, i)),
                None => controller_local(&data, i),
            };
            assert!(
                (world[i].r - poe[i].r).amax() < 1e-12 && (world[i].p - poe[i].p).amax() < 1e-12
            );
        }
        for (k, t) in SMS20.tool_frames().iter().enumerate() {
            let expect = world[t.link].compose(&Transform::from_pose(&t.placement));
            assert!((expect.p - tools[k].p).amax() < 1e-12);
        }
    }
    // Home: the right tool frame sits at the shoulder minus 0.25 + 0.25 + 0.08 + 0.12 m along z.
    forward_kinematics(&SMS20, &mut data, &V::zeros()).unwrap();
    let r_tool = SMS20.tool_index("r_tool").unwrap();
    assert!(
        (data.world_tool_pose[r_tool].p - Vector3::new(0.75, -0.25, 0.2 - 0.70)).amax() < 1e-15
    );
}

fn controller_local(data: &Data<N>, i: usize) -> Transform {
    controller::dynamics::rnea::parent_pose(data, i)
}

#[test]
fn external_tool_wrench_enters_as_minus_jacobian_transpose() {
    // Virtual power: (tau_ext - tau) . qd = -F . V_tool, with V_tool the tool frame's body twist,
    // here from a central difference of the forward kinematics.
    let mut rng = Rng::new(8);
    let mut data = Data::new();
    let frame = SMS20.tool_index("l_tool").unwrap();
    for _ in 0..10 {
        let (q, qd, qdd) = state(&mut rng);
        let w = Wrench {
            m: Vector3::new(rng.sym(1.0), rng.sym(1.0), rng.sym(1.0)),
            f: Vector3::new(rng.sym(5.0), rng.sym(5.0), rng.sym(5.0)),
        };
        rnea(&SMS20, &mut data, &q, &qd, &qdd, &[]).unwrap();
        let tau0 = data.tau;
        rnea(
            &SMS20,
            &mut data,
            &q,
            &qd,
            &qdd,
            &[ToolWrench { frame, wrench: w }],
        )
        .unwrap();
        let dtau = data.tau - tau0;
        let h = 1e-6;
        forward_kinematics(&SMS20, &mut data, &(q + qd * h)).unwrap();
        let tp = data.world_tool_pose[frame];
        forward_kinematics(&SMS20, &mut data, &(q - qd * h)).unwrap();
        let tm = data.world_tool_pose[frame];
        forward_kinematics(&SMS20, &mut data, &q).unwrap();
        let t0 = data.world_tool_pose[frame];
        // Body twist: v = R^T pdot, [w] = R^T Rdot.
        let pdot = (tp.p - tm.p) / (2.0 * h);
        let rdot = (tp.r - tm.r) / (2.0 * h);
        let wb = t0.r.transpose() * rdot;
        let omega = Vector3::new(wb[(2, 1)], wb[(0, 2)], wb[(1, 0)]);
        let v = t0.r.transpose() * pdot;
        let power = w.m.dot(&omega) + w.f.dot(&v);
        assert!(
            (dtau.dot(&qd) + power).abs() < 1e-7 * (1.0 + power.abs()),
            "{} vs {}",
            dtau.dot(&qd),
            -power
        );
    }
    let bad = ToolWrench {
        frame: 99,
        wrench: Wrench::ZERO,
    };
    let e = rnea(
        &SMS20,
        &mut data,
        &V::zeros(),
        &V::zeros(),
        &V::zeros(),
        &[bad],
    );
    assert_eq!(e, Err(DynamicsError::ToolFrameOutOfRange { frame: 99 }));
}

#[test]
fn non_finite_input_is_reported_not_propagated() {
    let mut data = Data::new();
    let mut q = V::zeros();
    q[7] = f64::NAN;
    assert_eq!(
        crba(&SMS20, &mut data, &q),
        Err(DynamicsError::NonFinite {
            input: Input::Q,
            index: 7
        })
    );
    let mut qd = V::zeros();
    qd[13] = f64::INFINITY;
    assert_eq!(
        coriolis_matrix_christoffel(&SMS20, &mut data, &V::zeros(), &qd),
        Err(DynamicsError::NonFinite {
            input: Input::Qd,
            index: 13
        })
    );
    assert_eq!(
        coriolis_matrix_pinv(&SMS20, &mut data, &V::zeros(), &qd),
        Err(DynamicsError::NonFinite {
            input: Input::Qd,
            index: 13
        })
    );
    let mut qdd = V::zeros();
    qdd[0] = f64::NEG_INFINITY;
    assert_eq!(
        rnea(&SMS20, &mut data, &V::zeros(), &V::zeros(), &qdd, &[]),
        Err(DynamicsError::NonFinite {
            input: Input::Qdd,
            index: 0
        })
    );
    // Huge but finite rates overflow: reported, never a NaN in the output.
    let big = V::from_element(1e160);
    assert_eq!(
        coriolis_vector(&SMS20, &mut data, &V::zeros(), &big),
        Err(DynamicsError::Overflow)
    );
}

#[test]
fn sdc_reproduces_the_equations_of_motion() {
    // Eq. 11: f(x) + g(x) u = A(x) x + B(x) u = [qd; M^-1 (u - c)] for either Coriolis matrix.
    use controller::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
    let mut rng = Rng::new(9);
    let mut data = Data::new();
    let mut out = Box::new(Sdc::<N, 40>::new());
    for _ in 0..20 {
        let (q, qd, u) = state(&mut rng);
        let m = mass(&SMS20, &mut data, &q);
        coriolis_vector(&SMS20, &mut data, &q, &qd).unwrap();
        let qdd = m.cholesky().unwrap().solve(&(u - data.coriolis_vector));
        let x: SVector<f64, 40> = State::new(q, qd).to_vector();
        for choice in [CoriolisChoice::PseudoInverse, CoriolisChoice::Christoffel] {
            sdc(&SMS20, &mut data, &mut out, &q, &qd, choice).unwrap();
            let xdot = State::<N>::from_vector(&(out.a * x + out.b * u));
            assert!(rel_err(&xdot.q, &qd, 1.0) < 1e-15);
            let e = rel_err(&xdot.qd, &qdd, 1e-6);
            assert!(e < 1e-9, "{choice:?}: {e}");
            assert!((data.mass_inv * m - Mat::identity()).amax() < 1e-9);
        }
    }
}
