//! A random 12-joint tree (unaligned axes, rotated joint and inertial frames, welded links,
//! branching): M, c and tau against Pinocchio (fixture by `scripts/gen_random_tree_fixture.py`).

use controller::dynamics::coriolis::coriolis_vector;
use controller::dynamics::crba::crba;
use controller::dynamics::rnea::rnea;
use controller::{Data, Model};
use nalgebra::SVector;
use plant_sim::model_loader::to_model;
use test_support::fixtures;

const N: usize = 12;

#[test]
fn random_tree_matches_pinocchio() {
    let desc = urdf_import::load_urdf(&fixtures::path("tests/data/random_tree.urdf")).unwrap();
    let model: Model<N> = to_model(&desc).unwrap();
    let fx = fixtures::load_json("tests/data/random_tree_pinocchio.json");
    let names: Vec<&str> = fx["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        model.joints.iter().map(|j| j.name).collect::<Vec<_>>(),
        "coordinate order"
    );
    let v = |x: &serde_json::Value| {
        SVector::<f64, N>::from_iterator(x.as_array().unwrap().iter().map(|e| e.as_f64().unwrap()))
    };
    let mut data = Box::new(Data::<N>::new());
    let states = fx["states"].as_array().unwrap();
    assert!(states.len() >= 5);
    for s in states {
        let (q, qd, qdd) = (v(&s["q"]), v(&s["qd"]), v(&s["qdd"]));
        crba(&model, &mut data, &q).unwrap();
        for i in 0..N {
            for j in 0..N {
                let p = s["M"][i][j].as_f64().unwrap();
                let scale =
                    (s["M"][i][i].as_f64().unwrap() * s["M"][j][j].as_f64().unwrap()).sqrt();
                assert!(
                    (data.mass[(i, j)] - p).abs() <= 1e-10 * scale,
                    "M[{i},{j}] {} vs {p}",
                    data.mass[(i, j)]
                );
            }
        }
        coriolis_vector(&model, &mut data, &q, &qd).unwrap();
        let c = v(&s["c"]);
        assert!((data.coriolis_vector - c).amax() <= 1e-10 * c.amax(), "c");
        rnea(&model, &mut data, &q, &qd, &qdd, &[]).unwrap();
        let tau = v(&s["tau"]);
        assert!((data.tau - tau).amax() <= 1e-10 * tau.amax(), "tau");
    }
}
