//! `sms-sim dynamics` as a user runs it: JSON Lines in, JSON Lines out, bad lines answered with
//! an error naming the line, the following lines still answered.

use controller::dynamics::coriolis::coriolis_matrix_pinv;
use controller::dynamics::crba::crba;
use controller::models::SMS20;
use controller::Data;
use nalgebra::SVector;
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn run(args: &[&str], input: &str) -> (Vec<Value>, Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sms-sim"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sms-sim starts");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (
        lines,
        out.status.code(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn state_line(q: &[f64], qd: &[f64]) -> String {
    serde_json::json!({"q": q, "qd": qd}).to_string()
}

#[test]
fn answers_every_line_and_names_the_bad_ones() {
    let q: Vec<f64> = (0..20).map(|k| 0.05 * k as f64 - 0.3).collect();
    let qd: Vec<f64> = (0..20).map(|k| 0.02 * (k as f64) - 0.1).collect();
    let input = [
        state_line(&q, &qd),
        "{\"q\": [1, 2], \"qd\": []}".to_string(),
        "not json".to_string(),
        state_line(&vec![0.0; 20], &vec![0.0; 20]),
    ]
    .join("\n");
    let (lines, code, _) = run(&["dynamics"], &input);
    assert_eq!(lines.len(), 4);
    assert_eq!(code, Some(1), "exit status 1 when some lines failed");
    let e1 = lines[1]["error"].as_str().unwrap();
    assert!(
        e1.starts_with("line 2:") && e1.contains("\"q\"") && e1.contains("expected 20"),
        "{e1}"
    );
    let e2 = lines[2]["error"].as_str().unwrap();
    assert!(
        e2.starts_with("line 3:") && e2.contains("malformed JSON"),
        "{e2}"
    );

    // The numbers are the library's, row-major.
    let mut data = Data::<20>::new();
    let (qv, qdv) = (
        SVector::<f64, 20>::from_column_slice(&q),
        SVector::<f64, 20>::from_column_slice(&qd),
    );
    crba(&SMS20, &mut data, &qv).unwrap();
    let m = data.mass;
    coriolis_matrix_pinv(&SMS20, &mut data, &qv, &qdv).unwrap();
    let l0 = &lines[0];
    for i in 0..20 {
        assert_eq!(l0["c"][i].as_f64().unwrap(), data.coriolis_vector[i]);
        for j in 0..20 {
            assert_eq!(l0["M"][i][j].as_f64().unwrap(), m[(i, j)]);
            assert_eq!(l0["C"][i][j].as_f64().unwrap(), data.coriolis[(i, j)]);
        }
    }
    assert_eq!(l0["C_christoffel"].as_array().unwrap().len(), 20);
    // At rest both Coriolis matrices vanish.
    assert!(lines[3]["C"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .all(|x| x.as_f64() == Some(0.0)));
}

#[test]
fn another_urdf_gives_another_model() {
    // A 2-DoF planar arm: two revolute joints about z, 1 m links with 1 kg point-like masses.
    let urdf = r#"<robot name="two_link">
      <link name="world"/>
      <link name="a"><inertial><origin xyz="1 0 0"/><mass value="1"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
      <link name="b"><inertial><origin xyz="1 0 0"/><mass value="1"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="world"/><child link="a"/><axis xyz="0 0 1"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
    </robot>"#;
    let path = std::env::temp_dir().join(format!("two_link_{}.urdf", std::process::id()));
    std::fs::write(&path, urdf).unwrap();
    let (lines, code, _) = run(
        &["dynamics", "--model", path.to_str().unwrap()],
        "{\"q\": [0, 0.5], \"qd\": [0, 0]}\n",
    );
    assert_eq!(code, Some(0));
    // Textbook two-link arm (l1 = l2 = 1, point masses at the link ends, m = 1):
    // M11 = 2 + 2 cos q2 + 1 + (izz terms), M12 = 1 + cos q2, M22 = 1.
    let m = &lines[0]["M"];
    let c2 = 0.5f64.cos();
    let izz = 1e-6;
    assert!((m[0][0].as_f64().unwrap() - (3.0 + 2.0 * c2 + 2.0 * izz)).abs() < 1e-12);
    assert!((m[0][1].as_f64().unwrap() - (1.0 + c2 + izz)).abs() < 1e-12);
    assert!((m[1][1].as_f64().unwrap() - (1.0 + izz)).abs() < 1e-12);
    std::fs::remove_file(&path).ok();
}

#[test]
fn unreadable_or_unsupported_model_is_an_error_naming_it() {
    let (_, code, err) = run(&["dynamics", "--model", "/nonexistent/robot.urdf"], "");
    assert_eq!(code, Some(2));
    assert!(err.contains("/nonexistent/robot.urdf"), "{err}");
    let path = std::env::temp_dir().join(format!("floating_{}.urdf", std::process::id()));
    std::fs::write(&path, r#"<robot name="f"><link name="w"/><link name="b"/><joint name="free" type="floating"><parent link="w"/><child link="b"/></joint></robot>"#).unwrap();
    let (_, code, err) = run(&["dynamics", "--model", path.to_str().unwrap()], "");
    assert_eq!(code, Some(2));
    assert!(
        err.contains("joint 'free'") && err.contains("floating"),
        "{err}"
    );
    std::fs::remove_file(&path).ok();
}

#[test]
fn every_line_names_the_coordinate_order() {
    let q = vec![0.0; 20];
    let input = [state_line(&q, &q), "not json".to_string()].join("\n");
    let (lines, _, _) = run(&["dynamics"], &input);
    let expect: Vec<Value> = controller::models::SMS20_JOINT_NAMES
        .iter()
        .map(|n| Value::from(*n))
        .collect();
    for line in &lines {
        assert_eq!(line["joints"].as_array().unwrap(), &expect);
        assert_eq!(line["gravity"], serde_json::json!([0.0, 0.0, 0.0]));
    }
    // The generated names are the model's own.
    let from_model: Vec<&str> = SMS20.joints.iter().map(|j| j.name).collect();
    assert_eq!(from_model, controller::models::SMS20_JOINT_NAMES);
}

#[test]
fn gravity_enters_qdd_only() {
    // One prismatic joint along z carrying 2 kg: qdd = tau / m + g_z; M and c do not change.
    let urdf = r#"<robot name="lift"><link name="w"/>
      <link name="b"><inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="z" type="prismatic"><parent link="w"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"#;
    let path = std::env::temp_dir().join(format!("lift_{}.urdf", std::process::id()));
    std::fs::write(&path, urdf).unwrap();
    let line = "{\"q\": [0.3], \"qd\": [0.1], \"tau\": [1.0]}\n";
    let p = path.to_str().unwrap();
    let (orbit, code, _) = run(&["dynamics", "--model", p], line);
    assert_eq!(code, Some(0));
    let (ground, code, _) = run(&["dynamics", "--model", p, "--gravity", "0,0,-9.81"], line);
    assert_eq!(code, Some(0));
    assert_eq!(orbit[0]["qdd"][0].as_f64().unwrap(), 0.5);
    assert!((ground[0]["qdd"][0].as_f64().unwrap() - (0.5 - 9.81)).abs() < 1e-12);
    assert_eq!(orbit[0]["M"], ground[0]["M"]);
    assert_eq!(orbit[0]["c"], ground[0]["c"]);
    assert_eq!(ground[0]["gravity"], serde_json::json!([0.0, 0.0, -9.81]));
    let (_, code, err) = run(&["dynamics", "--model", p, "--gravity", "0,1"], "");
    assert_eq!(code, Some(2));
    assert!(err.contains("--gravity"), "{err}");
    std::fs::remove_file(&path).ok();
}

#[test]
fn xacro_file_and_unknown_tool_are_errors_naming_file_and_element() {
    let path = std::env::temp_dir().join(format!("ur3_{}.urdf", std::process::id()));
    std::fs::write(&path, "<robot xmlns:xacro=\"http://wiki.ros.org/xacro\">\n<xacro:include filename=\"ur3.urdf.xacro\"/>\n</robot>").unwrap();
    let p = path.to_str().unwrap();
    let (_, code, err) = run(&["dynamics", "--model", p], "");
    assert_eq!(code, Some(2));
    assert!(
        err.contains(p) && err.contains("<xacro:include>") && err.contains("unexpanded xacro"),
        "{err}"
    );
    std::fs::remove_file(&path).ok();
    let (_, code, err) = run(&["dynamics", "--tool", "r_link3"], "");
    assert_eq!(code, Some(2));
    assert!(err.contains("tool 'r_link3'"), "{err}");
    let (_, code, _) = run(&["dynamics", "--tool", "r_tool"], "");
    assert_eq!(code, Some(0));
}
