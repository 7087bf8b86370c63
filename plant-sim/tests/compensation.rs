//! Gain freshness in simulation (issue 25, item 2): `[controller.compensation]` is read with
//! every error naming its field and value, and the two-rate law flies it as the schedule
//! defines: a gain of the snapshot of tick jP first used at tick jP + L, the latency the solver
//! learns, so that (after the first observation) each gain is solved for the tick it is used.

use controller::control::compensation::{
    Compensated, Compensation, Extrapolation, GainInterpolation, LatencyOptions, SolveTime,
    StatePrediction,
};
use controller::models::SMS20;
use controller::regulator::GainSource;
use controller::{JointKind, State};
use nalgebra::SVector;
use plant_sim::run::{build_models, command_options, controller_config, run};
use plant_sim::scenario::Scenario;
use plant_sim::two_rate::{Schedule, TwoRateLaw};
use std::path::Path;

fn revolute() -> Vec<bool> {
    SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect()
}

fn two_rate_text() -> String {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_regulation_two_rate.toml");
    std::fs::read_to_string(p).unwrap()
}

fn parse(table: &str) -> Result<Scenario, String> {
    Scenario::parse(
        &format!("{}\n[controller.compensation]\n{table}\n", two_rate_text()),
        &revolute(),
    )
}

#[test]
fn the_table_selects_each_compensation_and_none_by_default() {
    let plain = Scenario::parse(&two_rate_text(), &revolute()).unwrap();
    assert_eq!(plain.compensation, Compensation::NONE);
    assert_eq!(parse("").unwrap().compensation, Compensation::NONE);
    let all = parse(
        "solve_time = \"expected_use\"\nstate = \"sdc_model\"\ninterpolation = \"extrapolate\"",
    )
    .unwrap();
    assert_eq!(all.compensation, Compensation::ALL);
    let s = parse("state = \"sdc_model\"\n[controller.compensation.latency]\npercentile = 0.5\nwindow = 4\ninitial_s = 0.005\nmax_s = 0.05").unwrap();
    assert_eq!(
        s.compensation,
        Compensation {
            state: StatePrediction::SdcModel,
            latency: LatencyOptions {
                percentile: 0.5,
                window: 4,
                initial_s: 0.005,
                max_s: 0.05
            },
            ..Compensation::NONE
        }
    );
}

#[test]
fn bad_compensations_are_named_with_their_value() {
    for (table, named) in [
        (
            "solve_time = \"later\"",
            "controller.compensation.solve_time = \"later\"",
        ),
        ("state = \"rk4\"", "controller.compensation.state = \"rk4\""),
        (
            "interpolation = \"linear\"",
            "controller.compensation.interpolation = \"linear\"",
        ),
        (
            "[controller.compensation.latency]\npercentile = 1.5",
            "controller.compensation.latency.percentile = 1.5",
        ),
        (
            "[controller.compensation.latency]\nwindow = 0",
            "controller.compensation.latency.window = 0",
        ),
        (
            "[controller.compensation.latency]\nwindow = 33",
            "controller.compensation.latency.window = 33",
        ),
        (
            "[controller.compensation.latency]\nwindow = -1",
            "controller.compensation.latency.window = -1",
        ),
        (
            "[controller.compensation.latency]\nwindow = 4.0",
            "controller.compensation.latency.window = 4.0",
        ),
        (
            "[controller.compensation.latency]\nmax_s = 0",
            "controller.compensation.latency.max_s = 0",
        ),
        (
            "[controller.compensation.latency]\ninitial_s = 0.2",
            "controller.compensation.latency.initial_s = 0.2",
        ),
        ("lead = 5", "lead"),
    ] {
        let e = parse(table).expect_err(table);
        assert!(e.contains(named), "{table}: {e}");
    }
    // The per-tick law solves every gain for its own time: no compensation to choose.
    let per_tick = two_rate_text()
        .replace("gain_period_ticks = 5", "")
        .replace("gain_latency_ticks = 5", "");
    let e = Scenario::parse(
        &format!("{per_tick}\n[controller.compensation]\nsolve_time = \"expected_use\"\n"),
        &revolute(),
    )
    .unwrap_err();
    assert!(
        e.contains("controller.compensation") && e.contains("per-tick"),
        "{e}"
    );
}

/// P = L = 10 ticks with K(t) solved for the expected use: the first scheduled gain has no
/// observation yet (no lead); from the second on the solver has seen its gains first used 10
/// ticks after their snapshots, and each gain is solved for the tick it is first used.
#[test]
fn each_gain_is_solved_for_the_tick_of_its_first_use() {
    let mut s = Scenario::parse(&two_rate_text(), &revolute()).unwrap();
    s.duration = 0.1;
    let r = run::<20, 40, 80>(&SMS20, &s, |_, _| {}).unwrap();
    let (p, l) = (10u64, 10u64);
    let (_, ctrl) = build_models(&SMS20, &s).unwrap();
    let schedule = Schedule::new(std::num::NonZeroU64::new(p).unwrap(), l);
    let mut law = TwoRateLaw::<20, 40, 80>::new(
        ctrl,
        controller_config::<20, 40>(&s),
        command_options(&s),
        schedule,
    )
    .unwrap();
    let c = Compensation {
        solve_time: SolveTime::ExpectedUse,
        interpolation: GainInterpolation::Extrapolate,
        ..Compensation::NONE
    };
    law.set_compensation(&c).unwrap();
    let x0 = State::new(r.samples[0].q, r.samples[0].qd);
    law.arm(0.0, &x0).unwrap();
    let mut u = SVector::<f64, 20>::zeros();
    let mut extrapolated = 0;
    for (k, smp) in r.samples.iter().enumerate() {
        let k = k as u64;
        let h = law.step(smp.t, &State::new(smp.q, smp.qd), &mut u);
        assert!(u.iter().all(|v| v.is_finite()), "tick {k}");
        let held = law.command_law().held_gain().unwrap();
        let comp = h.compensation.expect("a solved gain's command");
        if k < l + p {
            // The arming gain and the first scheduled one: no latency observed yet.
            assert_eq!(held.lead.seconds, 0.0, "tick {k}");
            continue;
        }
        let first_use = (k - l) / p * p + l;
        let used_at = r.samples[first_use as usize].t;
        assert_eq!(held.lead.ticks, l, "tick {k}");
        assert!((held.solved_for() - used_at).abs() < 1e-12, "tick {k}");
        assert_eq!(comp.gain.solve_time, SolveTime::ExpectedUse);
        assert_eq!(h.source, Some(GainSource::Fresh));
        // The gain before the second scheduled one is the first, solved with no lead.
        if let (true, Extrapolation::Linear { fraction }) = (k >= l + 2 * p, comp.extrapolation) {
            // Spacing P ticks, from the tick of its first use.
            let want = (k - first_use) as f64 / p as f64;
            assert!(
                (fraction - want).abs() < 1e-9,
                "tick {k}: s = {fraction}, {want}"
            );
            extrapolated += 1;
        }
    }
    assert!(extrapolated > 50, "{extrapolated} extrapolated commands");
    assert_ne!(
        law.command_law().held_gain().unwrap().compensation,
        Compensated::NONE
    );
}
