//! The shipped scenario files load; bad fields fail with the field and value named.

use controller::models::SMS20;
use controller::JointKind;
use plant_sim::scenario::{Integrator, LawChoice, Scenario};
use std::path::PathBuf;

fn revolute() -> Vec<bool> {
    SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect()
}

fn scenario_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("scenarios")
}

fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_dir().join(name), &revolute()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn paper_regulation_has_the_printed_weights() {
    let s = load("paper_regulation.toml");
    assert_eq!(s.law, LawChoice::FiniteTimeSdre);
    assert_eq!(s.q.len(), 40);
    assert!(
        s.q[..6].iter().all(|&x| x == 10.0)
            && s.q[6..20].iter().all(|&x| x == 8.0)
            && s.q[20..].iter().all(|&x| x == 1.0)
    );
    assert!(s.r[..6].iter().all(|&x| x == 1e-3) && s.r[6..].iter().all(|&x| x == 10.0));
    assert!(s.f.iter().zip(&s.q).all(|(f, q)| *f == 20.0 * q));
    assert_eq!(s.tf, 10.0);
    assert_eq!(s.integrator, Integrator::Rk4 { substeps: 1 });
    // Degrees converted for revolute joints only: base x stays 1 m, base attitude 40 deg.
    assert_eq!(s.q_ref[0], 1.0);
    assert!((s.q_ref[3] - 40f64.to_radians()).abs() < 1e-15);
    assert!((s.q_ref[6] + 60f64.to_radians()).abs() < 1e-15);
}

#[test]
fn every_shipped_scenario_loads() {
    let mut names: Vec<String> = std::fs::read_dir(scenario_dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 6, "{names:?}");
    for n in &names {
        load(n);
    }
    let f100 = load("paper_regulation_f100.toml");
    assert!(f100.f.iter().zip(&f100.q).all(|(f, q)| *f == 100.0 * q));
    let lqr = load("lqr_comparison.toml");
    assert_eq!(lqr.law, LawChoice::Lqr);
    let depleted = load("depleted_fuel.toml");
    assert_eq!(
        (
            depleted.plant_model.base_mass_scale,
            depleted.controller_model.base_mass_scale
        ),
        (0.7, 0.7)
    );
    let mismatch = load("model_mismatch.toml");
    assert_eq!(
        (
            mismatch.plant_model.base_mass_scale,
            mismatch.controller_model.base_mass_scale
        ),
        (0.7, 1.0)
    );
    let ol = load("open_loop_fl.toml");
    assert_eq!((ol.law, ol.open_loop_horizon), (LawChoice::OpenLoopFl, 5.0));
}

fn error_of(text: &str) -> String {
    match Scenario::parse(text, &revolute()) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn bad_fields_are_named_with_their_value() {
    let good = std::fs::read_to_string(scenario_dir().join("paper_regulation.toml")).unwrap();
    let e = error_of(&good.replace(r#"r = "[1e-3; 6, 10; 14]""#, r#"r = "[1e-3; 6, 0; 14]""#));
    assert!(e.contains("controller.r[6] = 0"), "{e}");
    let e = error_of(&good.replace(
        r#"q = "[10; 6, 8; 14, 1; 20]""#,
        r#"q = "[10; 6, 8; 14, 1; 19]""#,
    ));
    assert!(
        e.contains("controller.q") && e.contains("39 entries, expected 40"),
        "{e}"
    );
    let e = error_of(&good.replace("duration = 10.0", "duration = -1.0"));
    assert!(e.contains("duration = -1"), "{e}");
    let e = error_of(&good.replace(r#"law = "finite_time_sdre""#, r#"law = "pid""#));
    assert!(e.contains("pid") && e.contains("law"), "{e}");
    let e = error_of(&good.replace("rk4_substeps = 1", "rk4_substepz = 1"));
    assert!(e.contains("rk4_substepz"), "{e}");
    let e = error_of(&good.replace(r#"f = "20 Q""#, r#"f = "twenty Q""#));
    assert!(e.contains("controller.f") && e.contains("twenty"), "{e}");
    let e = error_of(&good.replace(
        "-60, -25, 10, -45, -15, 25, 0,",
        "-60, -25, 10, -45, -15, 25,",
    ));
    assert!(e.contains("target.q") && e.contains("19 entries"), "{e}");
}

/// The scenario files spell the paper's problem out for their readers; it is defined once, in
/// `controller::paper`, and the files must say the same.
#[test]
fn paper_scenarios_state_the_problem_of_controller_paper() {
    use controller::paper;
    for name in [
        "paper_regulation.toml",
        "paper_regulation_f100.toml",
        "lqr_comparison.toml",
        "depleted_fuel.toml",
        "model_mismatch.toml",
    ] {
        let s = load(name);
        assert_eq!(s.q, paper::Q_DIAG, "{name}: Q");
        assert_eq!(s.r, paper::R_DIAG, "{name}: R");
        assert_eq!(s.tf, paper::TF, "{name}: Tf");
        assert_eq!(s.q_ref, paper::target_q().as_slice(), "{name}: target");
    }
    let s = load("paper_regulation.toml");
    assert!(s.f.iter().zip(&s.q).all(|(f, q)| *f == paper::F_OVER_Q * q));
}

/// The gain schedule: absent, the per-tick law (every shipped scenario); given, the two-rate
/// law with the missing field at its default (period 1, latency 0).
#[test]
fn gain_schedule_fields_select_the_two_rate_law() {
    use plant_sim::scenario::GainSchedule;
    let good = std::fs::read_to_string(scenario_dir().join("paper_regulation.toml")).unwrap();
    // Every shipped scenario flies the per-tick law but the two-rate example.
    for name in [
        "paper_regulation.toml",
        "paper_regulation_f100.toml",
        "lqr_comparison.toml",
        "depleted_fuel.toml",
        "model_mismatch.toml",
        "open_loop_fl.toml",
    ] {
        assert_eq!(load(name).gain_schedule, GainSchedule::PerTick, "{name}");
    }
    let example = load("paper_regulation_two_rate.toml");
    assert_eq!(
        example.gain_schedule,
        GainSchedule::TwoRate {
            period_ticks: 5,
            latency_ticks: 5
        }
    );
    // Otherwise the printed problem of paper_regulation.toml.
    let printed = load("paper_regulation.toml");
    assert_eq!(
        Scenario {
            gain_schedule: GainSchedule::PerTick,
            name: printed.name.clone(),
            ..example
        },
        printed
    );
    let with = |fields: &str| {
        let text = good.replace("coriolis = ", &format!("{fields}\ncoriolis = "));
        assert_ne!(text, good);
        Scenario::parse(&text, &revolute()).map(|s| s.gain_schedule)
    };
    let two = |p, l| {
        Ok(GainSchedule::TwoRate {
            period_ticks: p,
            latency_ticks: l,
        })
    };
    assert_eq!(
        with("gain_period_ticks = 5\ngain_latency_ticks = 5"),
        two(5, 5)
    );
    assert_eq!(with("gain_period_ticks = 20"), two(20, 0));
    assert_eq!(with("gain_latency_ticks = 3"), two(1, 3));
    assert_eq!(with("gain_latency_ticks = 0"), two(1, 0));
}

#[test]
fn bad_gain_schedules_are_named_with_their_value() {
    let good = std::fs::read_to_string(scenario_dir().join("paper_regulation.toml")).unwrap();
    let with =
        |fields: &str| error_of(&good.replace("coriolis = ", &format!("{fields}\ncoriolis = ")));
    for (fields, named) in [
        ("gain_period_ticks = 0", "controller.gain_period_ticks = 0"),
        (
            "gain_period_ticks = -5",
            "controller.gain_period_ticks = -5",
        ),
        (
            "gain_period_ticks = 5.5",
            "controller.gain_period_ticks = 5.5",
        ),
        (
            "gain_period_ticks = 5.0",
            "controller.gain_period_ticks = 5.0",
        ),
        (
            "gain_period_ticks = \"5\"",
            "controller.gain_period_ticks = \"5\"",
        ),
        (
            "gain_period_ticks = 1001",
            "controller.gain_period_ticks = 1001",
        ),
        (
            "gain_latency_ticks = 1001",
            "controller.gain_latency_ticks = 1001",
        ),
        (
            "gain_latency_ticks = -1",
            "controller.gain_latency_ticks = -1",
        ),
        (
            "gain_latency_ticks = 0.5",
            "controller.gain_latency_ticks = 0.5",
        ),
    ] {
        let e = with(fields);
        assert!(e.contains(named), "{fields}: {e}");
    }
    let e = with("gain_period_tick = 5");
    assert!(e.contains("gain_period_tick"), "{e}");
    // The open-loop test solves no gain.
    let ol = std::fs::read_to_string(scenario_dir().join("open_loop_fl.toml")).unwrap();
    let text = ol.replace("[controller]", "[controller]\ngain_period_ticks = 5");
    assert_ne!(text, ol);
    let e = error_of(&text);
    assert!(
        e.contains("controller.gain_period_ticks") && e.contains("open_loop_fl"),
        "{e}"
    );
}

/// The built-in robot's URDF with `<limit effort>` on every joint that has none: joint k's
/// effort is `10 (k + 1)`; the three virtual prismatic joints keep the file's 1e6 N.
fn urdf_with_efforts() -> (String, Vec<f64>) {
    let mut text = String::new();
    let mut efforts = Vec::new();
    let mut in_moving_joint_without_limit = false;
    for line in controller::models::SMS20_URDF.lines() {
        let t = line.trim();
        if t.starts_with("<joint") && !t.contains("type=\"fixed\"") {
            in_moving_joint_without_limit = true;
        }
        if t.starts_with("<limit") {
            efforts.push(1e6);
            in_moving_joint_without_limit = false;
        }
        if t == "</joint>" && in_moving_joint_without_limit {
            let e = 10.0 * (efforts.len() + 1) as f64;
            text.push_str(&format!("    <limit effort=\"{e}\" velocity=\"1\"/>\n"));
            efforts.push(e);
            in_moving_joint_without_limit = false;
        }
        text.push_str(line);
        text.push('\n');
    }
    (text, efforts)
}

#[test]
fn actuator_limits_from_the_urdf_are_its_efforts_in_coordinate_order() {
    let (urdf, efforts) = urdf_with_efforts();
    assert_eq!(efforts.len(), 20);
    let dir = std::env::temp_dir().join(format!("sms-urdf-effort-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    let good = std::fs::read_to_string(scenario_dir().join("paper_regulation.toml")).unwrap();
    let with = |urdf_line: &str, limits: &str| {
        format!(
            "model = \"robot.urdf\"\n{urdf_line}{good}\n[actuators]\nmax_abs_u = \"{limits}\"\n"
        )
    };
    let path = dir.join("scenario.toml");
    std::fs::write(&path, with("", "urdf")).unwrap();
    let s = Scenario::load(&path, &revolute()).unwrap_or_else(|e| panic!("{e}"));
    let limits = s.actuators.expect("[actuators]").max_abs_u;
    assert_eq!(
        limits, efforts,
        "the <limit effort> of each joint, in coordinate order"
    );

    // The built-in model has no effort on its rotations and arm joints: named, not a default.
    let e = error_of(&format!("{good}\n[actuators]\nmax_abs_u = \"urdf\"\n"));
    assert!(
        e.contains("actuators.max_abs_u = \"urdf\": no <limit effort> on joints base_rx, base_ry"),
        "{e}"
    );
    // A bad effort in the model is named with its joint and value.
    let bad = std::fs::read_to_string(dir.join("robot.urdf"))
        .unwrap()
        .replace("effort=\"70\"", "effort=\"-70\"");
    std::fs::write(dir.join("robot.urdf"), bad).unwrap();
    let e = Scenario::load(&path, &revolute()).unwrap_err().to_string();
    assert!(e.contains("<limit effort>") && e.contains("'-70'"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
