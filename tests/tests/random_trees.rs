//! The dynamics are not tuned to the reference robot: on random tree URDFs (random branching,
//! joint types, axes, origins with rotations, inertial frames with rotations, fixed links and
//! tool frames), imported at run time, the controller's algorithms agree with each other and
//! with the plant's articulated-body algorithm.

use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::coriolis_vector;
use controller::dynamics::crba::crba;
use controller::dynamics::energy::kinetic_energy;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::{Data, Model};
use nalgebra::{SMatrix, SVector};
use plant_sim::aba::{aba, AbaWorkspace};
use plant_sim::model_loader::to_model;
use std::fmt::Write;

use test_support::Rng;

/// Three numbers uniform in [-a, a), as a URDF `xyz` / `rpy` attribute.
fn vec3(r: &mut Rng, a: f64) -> String {
    format!("{} {} {}", r.sym(a), r.sym(a), r.sym(a))
}

/// A random tree of `n` moving joints (plus fixed links) as URDF text.
fn random_urdf(n: usize, seed: u64) -> String {
    let mut r = Rng::new(seed);
    let mut s = String::from("<robot name=\"random\"><link name=\"world\"/>\n");
    let mut links = vec!["world".to_string()];
    let inertial = |r: &mut Rng| {
        // A box-like principal inertia (triangle inequality holds), rotated by a random rpy.
        let (a, b, c) = (0.05 + r.uniform(), 0.05 + r.uniform(), 0.05 + r.uniform());
        let m = 0.5 + 3.0 * r.uniform();
        let (ix, iy, iz) = (
            m * (b * b + c * c) / 12.0,
            m * (a * a + c * c) / 12.0,
            m * (a * a + b * b) / 12.0,
        );
        format!(
            "<inertial><origin xyz=\"{}\" rpy=\"{}\"/><mass value=\"{m}\"/><inertia ixx=\"{ix}\" ixy=\"0\" ixz=\"0\" iyy=\"{iy}\" iyz=\"0\" izz=\"{iz}\"/></inertial>",
            vec3(r, 0.3),
            vec3(r, 3.0)
        )
    };
    let mut k = 0;
    while k < n {
        let parent = links[(r.uniform() * links.len() as f64) as usize % links.len()].clone();
        let name = format!("l{k}");
        let kind = if r.uniform() < 0.25 {
            "prismatic"
        } else {
            "revolute"
        };
        let _ = writeln!(
            s,
            "<link name=\"{name}\">{}</link><joint name=\"j{k}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{name}\"/><origin xyz=\"{}\" rpy=\"{}\"/><axis xyz=\"{}\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>",
            inertial(&mut r),
            vec3(&mut r, 0.5),
            vec3(&mut r, 3.0),
            vec3(&mut r, 1.0)
        );
        links.push(name.clone());
        // Sometimes weld a massive link to it (merged inertia) and sometimes a tool frame.
        if r.uniform() < 0.3 {
            let _ = writeln!(
                s,
                "<link name=\"{name}_welded\">{}</link><joint name=\"{name}_weld\" type=\"fixed\"><parent link=\"{name}\"/><child link=\"{name}_welded\"/><origin xyz=\"{}\" rpy=\"{}\"/></joint>",
                inertial(&mut r),
                vec3(&mut r, 0.3),
                vec3(&mut r, 3.0)
            );
        }
        k += 1;
    }
    s.push_str("</robot>\n");
    s
}

fn check_tree<const N: usize>(seed: u64) {
    let desc = urdf_import::parse_urdf(&random_urdf(N, seed)).unwrap();
    let model: Model<N> = to_model(&desc).unwrap();
    let mut data = Box::new(Data::<N>::new());
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut r = Rng::new(seed + 99);
    for _ in 0..10 {
        let q = SVector::<f64, N>::from_fn(|_, _| r.sym(2.0));
        let qd = SVector::<f64, N>::from_fn(|_, _| r.sym(1.0));
        let tau = SVector::<f64, N>::from_fn(|_, _| r.sym(1.0));
        crba(&model, &mut data, &q).unwrap();
        let m = data.mass;
        assert!(
            m.cholesky().is_some() && (m - m.transpose()).amax() == 0.0,
            "seed {seed}: M not symmetric positive definite"
        );
        mass_matrix_rnea(&model, &mut data, &q).unwrap();
        let scale = m.amax();
        assert!(
            (data.mass - m).amax() <= 1e-12 * scale,
            "seed {seed}: Algorithm 1 vs CRBA"
        );
        coriolis_vector(&model, &mut data, &q, &qd).unwrap();
        let c = data.coriolis_vector;
        // Plant ABA against the controller's M^-1 (tau - c).
        let qdd_aba = aba(&model, &mut ws, &q, &qd, &tau).unwrap();
        let qdd = m.cholesky().unwrap().solve(&(tau - c));
        assert!(
            (qdd_aba - qdd).amax() <= 1e-9 * qdd.amax().max(1.0),
            "seed {seed}: ABA vs M^-1 (tau - c)"
        );
        rnea(&model, &mut data, &q, &qd, &qdd_aba, &[]).unwrap();
        assert!(
            (data.tau - tau).amax() <= 1e-9,
            "seed {seed}: RNEA(ABA) != tau"
        );
        // Energy and the Christoffel property.
        let t = kinetic_energy(&model, &mut data, &q, &qd).unwrap();
        assert!((t - 0.5 * qd.dot(&(m * qd))).abs() <= 1e-12 * t.max(1e-9));
        let h = 1e-5;
        crba(&model, &mut data, &(q + qd * h)).unwrap();
        let mp = data.mass;
        crba(&model, &mut data, &(q - qd * h)).unwrap();
        let mdot: SMatrix<f64, N, N> = (mp - data.mass) / (2.0 * h);
        coriolis_matrix_christoffel(&model, &mut data, &q, &qd).unwrap();
        let cc = data.coriolis;
        assert!(
            (cc * qd - c).amax() <= 1e-10 * c.amax().max(1.0),
            "seed {seed}: C qd != c"
        );
        assert!(
            (cc + cc.transpose() - mdot).amax() <= 1e-6 * mdot.amax().max(1e-3),
            "seed {seed}: Mdot != C + C'"
        );
    }
}

#[test]
fn random_trees_of_7_joints() {
    for seed in 1..=20 {
        check_tree::<7>(seed);
    }
}

#[test]
fn random_trees_of_16_joints() {
    for seed in 100..=110 {
        check_tree::<16>(seed);
    }
}
