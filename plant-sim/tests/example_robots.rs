//! Real robot descriptions from the `example-robot-data` package (Panda: massless frames and
//! finger joints; Baxter: a branching tree with more tool frames than a flight model holds;
//! ANYmal C: four legs) against Pinocchio, from the committed fixtures of
//! `scripts/check_example_robot_data.py --fixtures` (URDF and LICENSE committed beside them).
//! The fixture's joint order comes from the script's own depth-first walk of the file.

use controller::dynamics::coriolis::coriolis_vector;
use controller::dynamics::crba::crba;
use controller::Data;
use nalgebra::{SVector, Vector3};
use plant_sim::aba::{aba, aba_with_gravity, AbaWorkspace};
use plant_sim::model_loader::{to_joint_model, to_model};
use serde_json::Value;
use std::path::PathBuf;

const RTOL: f64 = 1e-10;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../urdf-import/tests/data/example-robot-data")
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        x => vec![x.as_f64().expect("a number")],
    }
}

fn assert_close(what: &str, ours: &[f64], reference: &[f64]) {
    assert_eq!(ours.len(), reference.len(), "{what}: length");
    let scale = reference
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1e-300);
    let err = ours
        .iter()
        .zip(reference)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        err / scale <= RTOL,
        "{what}: relative error {:e}",
        err / scale
    );
}

/// Import `NAME.urdf` with the host options (`lenient`: non-physical inertia accepted, as
/// `--allow-non-physical-inertia`) and compare M, c and ABA qdd (gravity off and on)
/// with Pinocchio's in every fixture state. Returns the description for further checks.
fn check<const N: usize>(name: &str, lenient: bool) -> urdf_import::Description {
    let urdf = dir().join(format!("{name}.urdf"));
    let fixture: Value = serde_json::from_str(
        &std::fs::read_to_string(dir().join(format!("{name}.pinocchio.json"))).unwrap(),
    )
    .unwrap();
    assert!(dir().join(format!("{name}.LICENSE")).exists());
    let options = urdf_import::ImportOptions {
        inertia: if lenient {
            urdf_import::InertiaCheck::Warn
        } else {
            urdf_import::InertiaCheck::Reject
        },
        ..urdf_import::ImportOptions::host()
    };
    let desc = urdf_import::load_urdf_with(&urdf, &options).unwrap();
    assert_eq!(desc.warnings.is_empty(), !lenient, "{:?}", desc.warnings);
    let names: Vec<&str> = desc.joints.iter().map(|j| j.name.as_str()).collect();
    let expect: Vec<&str> = fixture["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names, expect, "{name}: coordinate order");
    let model = to_joint_model::<N>(&desc).unwrap();
    let g = numbers(&fixture["gravity"]);
    let gravity = Vector3::new(g[0], g[1], g[2]);
    let mut data = Box::new(Data::<N>::new());
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    for (k, s) in fixture["states"].as_array().unwrap().iter().enumerate() {
        let v = |key: &str| SVector::<f64, N>::from_column_slice(&numbers(&s[key]));
        let (q, qd, tau) = (v("q"), v("qd"), v("tau"));
        crba(&model, &mut data, &q).unwrap();
        let m: Vec<f64> = (0..N)
            .flat_map(|i| (0..N).map(move |j| (i, j)))
            .map(|ij| data.mass[ij])
            .collect();
        assert_close(&format!("{name} state {k} M"), &m, &numbers(&s["M"]));
        coriolis_vector(&model, &mut data, &q, &qd).unwrap();
        assert_close(
            &format!("{name} state {k} c"),
            data.coriolis_vector.as_slice(),
            &numbers(&s["c"]),
        );
        let qdd = aba(&model, &mut ws, &q, &qd, &tau).unwrap();
        assert_close(
            &format!("{name} state {k} qdd"),
            qdd.as_slice(),
            &numbers(&s["qdd"]),
        );
        // Zero gravity is exactly the orbit case.
        let zero = aba_with_gravity(&model, &mut ws, &q, &qd, &tau, &Vector3::zeros()).unwrap();
        assert_eq!(zero, qdd);
        let qdd_g = aba_with_gravity(&model, &mut ws, &q, &qd, &tau, &gravity).unwrap();
        assert_close(
            &format!("{name} state {k} qdd with gravity"),
            qdd_g.as_slice(),
            &numbers(&s["qdd_gravity"]),
        );
    }
    desc
}

#[test]
fn panda_matches_pinocchio() {
    let d = check::<9>("panda", false);
    // panda_link8 and panda_hand are massless or welded frames: tool frames, no joints.
    assert!(d.tools.iter().any(|t| t.name == "panda_link8"));
}

#[test]
fn baxter_branching_tree_matches_pinocchio() {
    let d = check::<BAXTER_DOF>("baxter", false);
    // More links on fixed joints than a flight model holds: all kept on the host, and a
    // controller model needs them named.
    assert!(d.tools.len() > controller::multibody::model::MAX_TOOL_FRAMES);
    let e = to_model::<BAXTER_DOF>(&d).unwrap_err();
    assert!(e.contains("--tool"), "{e}");
}

#[test]
fn anymal_c_four_legs_match_pinocchio() {
    // Some of its links' inertias break the triangle inequality slightly: rejected by default,
    // accepted with a warning under the option.
    let text = std::fs::read_to_string(dir().join("anymal_c.urdf")).unwrap();
    let e = urdf_import::parse_urdf(&text).unwrap_err().to_string();
    assert!(e.contains("<inertia>") && e.contains("link '"), "{e}");
    check::<12>("anymal_c", true);
}

const BAXTER_DOF: usize = 19;

#[test]
fn a_light_rotor_carrying_mass_on_its_axis_is_not_singular() {
    // iCub's neck: a link of 1 kg with its centre of mass on the joint axis and 1e-13 kg m^2
    // about it. D = S^T I^A S = I_zz is tiny next to the mass but not singular: the round-off
    // test compares it with the articulated inertia in kg m^2, not with the mass. qdd = tau / I_zz.
    let urdf = r#"<robot name="rotor"><link name="w"/>
      <link name="r"><inertial><mass value="1"/><inertia ixx="1e-13" ixy="0" ixz="0" iyy="1e-13" iyz="0" izz="1e-13"/></inertial></link>
      <joint name="spin" type="continuous"><parent link="w"/><child link="r"/><axis xyz="0 0 1"/></joint></robot>"#;
    let model = to_joint_model::<1>(&urdf_import::parse_urdf(urdf).unwrap()).unwrap();
    let mut ws = AbaWorkspace::<1>::new();
    let z = SVector::<f64, 1>::zeros();
    let tau = SVector::<f64, 1>::new(2e-13);
    let qdd = aba(&model, &mut ws, &z, &z, &tau).unwrap();
    assert!((qdd[0] - 2.0).abs() < 1e-12, "{qdd}");
}
