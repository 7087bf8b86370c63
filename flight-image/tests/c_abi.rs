//! The C interface behaves as its header says: the paper's configuration is the one of
//! `controller::paper`, every configuration field is checked and named by its error code, a
//! step returns the regulator's command with its health, or the safe command with the reason.

use flight_image::*;
use std::mem::MaybeUninit;
use std::ptr::{null, null_mut};

fn paper() -> Sms20Config {
    let mut c = MaybeUninit::uninit();
    // SAFETY: a pointer to a writable Sms20Config.
    assert_eq!(
        unsafe { sms20_config_paper(c.as_mut_ptr(), SMS20_LAW_FINITE_TIME_SDRE) },
        0
    );
    // SAFETY: sms20_config_paper returned SMS20_OK, so it wrote the struct.
    unsafe { c.assume_init() }
}

fn init(config: &Sms20Config) -> (Box<MaybeUninit<Sms20Controller>>, Sms20ConfigError) {
    let mut slot = Box::new(MaybeUninit::uninit());
    let mut e = Sms20ConfigError {
        code: -99,
        index: -99,
        value: -99.0,
    };
    // SAFETY: live pointers of the right types.
    let code = unsafe { sms20_init(slot.as_mut_ptr(), config, &mut e) };
    assert_eq!(code, e.code);
    (slot, e)
}

#[test]
fn paper_configuration_is_table_3() {
    let c = paper();
    assert_eq!(c.q, controller::paper::Q_DIAG);
    assert_eq!(c.r, controller::paper::R_DIAG);
    assert!(c
        .f
        .iter()
        .zip(&c.q)
        .all(|(f, q)| *f == q * controller::paper::F_OVER_Q));
    assert_eq!(c.tf, controller::paper::TF);
    assert_eq!(c.q_ref.as_slice(), controller::paper::target_q().as_slice());
    // SAFETY: a null config pointer is rejected before use.
    assert_eq!(unsafe { sms20_config_paper(null_mut(), 0) }, SMS20_ERR_NULL);
    let mut c = MaybeUninit::uninit();
    // SAFETY: as above.
    assert_eq!(
        unsafe { sms20_config_paper(c.as_mut_ptr(), 7) },
        SMS20_ERR_CONFIG_LAW
    );
}

#[test]
fn every_bad_field_is_named() {
    let base = paper();
    let cases: [(fn(&mut Sms20Config), i32, i32); 8] = [
        (|c| c.q[7] = -1.0, SMS20_ERR_CONFIG_Q, 7),
        (|c| c.r[3] = 0.0, SMS20_ERR_CONFIG_R, 3),
        (|c| c.f[39] = f64::NAN, SMS20_ERR_CONFIG_F, 39),
        (|c| c.tf = -2.0, SMS20_ERR_CONFIG_TF, -1),
        (|c| c.q_ref[12] = f64::INFINITY, SMS20_ERR_CONFIG_Q_REF, 12),
        (|c| c.law = 3, SMS20_ERR_CONFIG_LAW, -1),
        (
            |c| c.max_gain_age_s = 0.0,
            SMS20_ERR_CONFIG_MAX_GAIN_AGE,
            -1,
        ),
        (|_| {}, SMS20_OK, -1),
    ];
    for (spoil, code, index) in cases {
        let mut c = base;
        spoil(&mut c);
        let (_, e) = init(&c);
        assert_eq!((e.code, e.index), (code, index), "{c:?}");
    }
    // Null and misaligned slots.
    let mut e = Sms20ConfigError {
        code: 0,
        index: 0,
        value: 0.0,
    };
    // SAFETY: null pointers are rejected before use.
    assert_eq!(
        unsafe { sms20_init(null_mut(), &base, &mut e) },
        SMS20_ERR_NULL
    );
    // SAFETY: as above.
    assert_eq!(
        unsafe { sms20_init(null_mut(), null(), null_mut()) },
        SMS20_ERR_NULL
    );
    let mut bytes = vec![0u64; SMS20_CONTROLLER_SIZE / 8 + 1];
    let odd = (bytes.as_mut_ptr() as *mut u8).wrapping_add(4) as *mut Sms20Controller;
    // SAFETY: a misaligned slot is rejected before it is used.
    assert_eq!(unsafe { sms20_init(odd, &base, &mut e) }, SMS20_ERR_ALIGN);
}

#[test]
fn layout_constants_are_the_rust_layout() {
    assert_eq!(
        SMS20_CONTROLLER_SIZE,
        std::mem::size_of::<Sms20Controller>()
    );
    assert_eq!(
        SMS20_CONTROLLER_ALIGN,
        std::mem::align_of::<Sms20Controller>()
    );
    assert_eq!(SMS20_TWO_TASK_SIZE, std::mem::size_of::<Sms20TwoTask>());
    assert_eq!(SMS20_TWO_TASK_ALIGN, std::mem::align_of::<Sms20TwoTask>());
}

#[test]
fn step_command_health_and_safe_command() {
    let (mut slot, e) = init(&paper());
    assert_eq!(e.code, SMS20_OK);
    let ctrl = slot.as_mut_ptr();
    let mut u = [f64::NAN; 20];
    // SAFETY: all-zero bytes are a value of Sms20Health.
    let mut h: Sms20Health = unsafe { std::mem::zeroed() };
    // SAFETY: an initialised controller and arrays of the required sizes.
    assert_eq!(
        unsafe { sms20_step(ctrl, 0.0, [0.0; 40].as_ptr(), u.as_mut_ptr(), &mut h) },
        SMS20_OK
    );
    assert!(u.iter().all(|v| v.is_finite()));
    // The target of section 5.2: base +x and the right shoulder towards -60 deg.
    assert!(u[0] > 0.0 && u[6] < 0.0, "{u:?}");
    assert_eq!(
        (h.mode, h.error, h.care_path),
        (SMS20_MODE_FINITE_TIME, SMS20_STEP_OK, SMS20_CARE_COLD)
    );
    assert!(
        h.care_residual_plus > 0.0 && h.care_residual_plus < 1e-8,
        "{h:?}"
    );
    assert_eq!(h.time_to_go, controller::paper::TF);
    // The first step's own gain, fresh, of age 0 (the single task solves every tick).
    assert_eq!(
        (h.gain_state, h.gain_age_ticks, h.gain_age_s),
        (SMS20_GAIN_FRESH, 0, 0.0)
    );
    assert_eq!((h.gain_failed_solves, h.reserved), (0, 0));
    // The finite-time solve's margins (the Rust health's, `controller::control::health::Margins`):
    // Table 3's weights 1 to 10 give sqrt(1 / 10) for observability.
    assert_eq!(h.margins, SMS20_MARGINS_FINITE_TIME);
    assert!(
        h.controllability_margin > 0.0 && h.controllability_margin <= 1.0,
        "{h:?}"
    );
    assert_eq!(h.observability_margin, 0.1f64.sqrt());
    // SAFETY: as above.
    assert_eq!(
        unsafe { sms20_step(ctrl, 0.001, [0.0; 40].as_ptr(), u.as_mut_ptr(), &mut h) },
        SMS20_OK
    );
    assert_eq!(h.care_path, SMS20_CARE_WARM);
    let mut x = [0.0; 40];
    x[25] = f64::NAN;
    // SAFETY: as above.
    assert_eq!(
        unsafe { sms20_step(ctrl, 0.002, x.as_ptr(), u.as_mut_ptr(), &mut h) },
        SMS20_ERR_STEP
    );
    assert!(u.iter().all(|&v| v == 0.0));
    assert_eq!(
        (h.mode, h.error, h.error_index),
        (SMS20_MODE_SAFE, SMS20_STEP_NON_FINITE_STATE, 25)
    );
    // SAFETY: null pointers are rejected before use.
    assert_eq!(
        unsafe { sms20_step(ctrl, 0.0, null(), u.as_mut_ptr(), null_mut()) },
        SMS20_ERR_NULL
    );
}

fn zeroed<T>() -> T {
    // SAFETY: used for the C records only (integers and doubles: all-zero bytes are a value).
    unsafe { std::mem::zeroed() }
}

/// The two-task entry points and their degraded modes: no gain before arming (the safe
/// command), the arming LQR fallback before the first gain, a fresh published gain with its
/// age, a failed gain solve (nothing published, the gain held and the failure counted), and
/// the fallback again once the held gain is older than `max_gain_age_s`.
#[test]
fn two_task_entry_points_and_degraded_modes() {
    let config = paper();
    let mut slot = Box::new(MaybeUninit::<Sms20TwoTask>::uninit());
    let ctrl = slot.as_mut_ptr();
    let mut e: Sms20ConfigError = zeroed();
    // SAFETY: live pointers of the right types; one thread plays both tasks.
    unsafe {
        assert_eq!(sms20_two_task_init(ctrl, &config, &mut e), SMS20_OK);
        let x0 = [0.0; 40];
        let (mut u, mut h, mut g) = (
            [f64::NAN; 20],
            zeroed::<Sms20Health>(),
            zeroed::<Sms20GainHealth>(),
        );
        // Not armed, nothing published: the safe command.
        assert_eq!(
            sms20_command(ctrl, 0, 0.0, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_ERR_STEP
        );
        assert_eq!(
            (h.error, h.gain_state, h.mode),
            (SMS20_STEP_NO_GAIN, SMS20_GAIN_NONE, SMS20_MODE_SAFE)
        );
        assert_eq!((h.gain_age_ticks, h.gain_age_s), (u64::MAX, f64::INFINITY));
        assert!(u.iter().all(|&v| v == 0.0));
        // Armed: the LQR fallback designed and the first gain solved cold (not published);
        // the command flies that gain until the gain task publishes one.
        assert_eq!(
            sms20_two_task_arm(ctrl, 0, 0.0, x0.as_ptr(), &mut g),
            SMS20_OK
        );
        assert_eq!(
            (g.mode, g.error, g.care_path, g.serial),
            (SMS20_MODE_FINITE_TIME, SMS20_STEP_OK, SMS20_CARE_COLD, 0)
        );
        assert_eq!(
            sms20_command(ctrl, 0, 0.0, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_OK
        );
        assert_eq!(
            (h.gain_state, h.mode, h.gain_age_ticks),
            (SMS20_GAIN_FRESH, SMS20_MODE_FINITE_TIME, 0)
        );
        let armed_u = u;
        // The first gain solve: warm from arming's, published as serial 1; the command applies
        // it a tick later.
        assert_eq!(
            sms20_gain_solve(ctrl, 0, 0.0, x0.as_ptr(), &mut g),
            SMS20_OK
        );
        assert_eq!(
            (g.mode, g.care_path, g.serial),
            (SMS20_MODE_FINITE_TIME, SMS20_CARE_WARM, 1)
        );
        assert!(
            g.care_residual_minus > 0.0 && g.care_residual_minus < 1e-8,
            "{g:?}"
        );
        assert_eq!(
            sms20_command(ctrl, 1, 0.001, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_OK
        );
        assert_eq!(
            (h.gain_state, h.gain_age_ticks, h.gain_age_s),
            (SMS20_GAIN_FRESH, 1, 0.001)
        );
        assert_eq!(
            (h.mode, h.time_to_go),
            (SMS20_MODE_FINITE_TIME, config.tf - 0.001)
        );
        // The same state's gain, solved warm instead of cold: the same command to rounding.
        let scale = armed_u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            armed_u
                .iter()
                .zip(&u)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * scale),
            "{armed_u:?} vs {u:?}"
        );
        let fresh_u = u;
        // A failed solve (a NaN state): nothing published, the gain is held.
        let mut bad = x0;
        bad[7] = f64::NAN;
        assert_eq!(
            sms20_gain_solve(ctrl, 2, 0.002, bad.as_ptr(), &mut g),
            SMS20_ERR_STEP
        );
        assert_eq!(
            (g.error, g.error_index, g.serial),
            (SMS20_STEP_NON_FINITE_STATE, 7, 0)
        );
        assert_eq!(
            sms20_command(ctrl, 3, 0.001, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_OK
        );
        assert_eq!(
            (h.gain_state, h.gain_failed_solves, h.gain_age_ticks),
            (SMS20_GAIN_HELD, 1, 3)
        );
        assert_eq!(u, fresh_u);
        // Older than max_gain_age_s (0.1 s): the LQR fallback again.
        assert_eq!(
            sms20_command(ctrl, 200, 0.2, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_OK
        );
        assert_eq!(
            (h.gain_state, h.mode, h.gain_age_ticks),
            (SMS20_GAIN_FALLBACK, SMS20_MODE_LQR, 200)
        );
        assert_ne!(u, fresh_u);
        assert!(u.iter().all(|v| v.is_finite()) && u.iter().any(|&v| v != 0.0));
        // Null pointers.
        assert_eq!(
            sms20_command(null_mut(), 0, 0.0, x0.as_ptr(), u.as_mut_ptr(), &mut h),
            SMS20_ERR_NULL
        );
        assert_eq!(
            sms20_gain_solve(ctrl, 0, 0.0, null(), &mut g),
            SMS20_ERR_NULL
        );
    }
}

/// The gain-freshness compensations through the C interface (issue 25): a bad field is named
/// by its number and value and changes nothing; with all three on, the gain task leads its
/// gain by the latency the command task reported for the gain before (its first use 5 ticks
/// after its snapshot), and the command with it stays finite and fresh.
#[test]
fn two_task_compensation_leads_by_the_reported_latency() {
    let config = paper();
    let mut slot = Box::new(MaybeUninit::<Sms20TwoTask>::uninit());
    let ctrl = slot.as_mut_ptr();
    let mut e: Sms20ConfigError = zeroed();
    let all = Sms20Compensation {
        solve_time_expected_use: 1,
        state_sdc_model: 1,
        interpolation_extrapolate: 1,
        latency_window: 16,
        latency_percentile: 0.9,
        latency_initial_s: 0.0,
        latency_max_s: 0.1,
    };
    // SAFETY: live pointers of the right types; one thread plays both tasks.
    unsafe {
        assert_eq!(sms20_two_task_init(ctrl, &config, &mut e), SMS20_OK);
        for (bad, index, value) in [
            (
                Sms20Compensation {
                    state_sdc_model: 2,
                    ..all
                },
                1,
                2.0,
            ),
            (
                Sms20Compensation {
                    latency_window: 0,
                    ..all
                },
                3,
                0.0,
            ),
            (
                Sms20Compensation {
                    latency_percentile: 1.5,
                    ..all
                },
                4,
                1.5,
            ),
            (
                Sms20Compensation {
                    latency_initial_s: 0.5,
                    ..all
                },
                5,
                0.5,
            ),
            (
                Sms20Compensation {
                    latency_max_s: -1.0,
                    ..all
                },
                6,
                -1.0,
            ),
        ] {
            let code = sms20_two_task_set_compensation(ctrl, &bad, &mut e);
            assert_eq!(code, SMS20_ERR_CONFIG_COMPENSATION, "{bad:?}");
            assert_eq!((e.code, e.index, e.value), (code, index, value), "{bad:?}");
        }
        assert_eq!(
            sms20_two_task_set_compensation(ctrl, null(), &mut e),
            SMS20_ERR_NULL
        );
        assert_eq!(
            sms20_two_task_set_compensation(ctrl, &all, &mut e),
            SMS20_OK
        );
        let x0 = [0.0; 40];
        let (mut u, mut h, mut g) = (
            [f64::NAN; 20],
            zeroed::<Sms20Health>(),
            zeroed::<Sms20GainHealth>(),
        );
        assert_eq!(
            sms20_two_task_arm(ctrl, 0, 0.0, x0.as_ptr(), &mut g),
            SMS20_OK
        );
        // Arming: the state's own time and state, but extrapolated by the command once a
        // second gain arrives (bit 2 only).
        assert_eq!((g.lead_s, g.compensation), (0.0, 0b100));
        let command = |tick: u64, u: &mut [f64; 20], h: &mut Sms20Health| {
            let t = tick as f64 * 0.001;
            sms20_command(ctrl, tick, t, x0.as_ptr(), u.as_mut_ptr(), h)
        };
        assert_eq!(command(0, &mut u, &mut h), SMS20_OK);
        // No latency observed yet: the first gain leads by latency_initial_s = 0.
        assert_eq!(
            sms20_gain_solve(ctrl, 0, 0.0, x0.as_ptr(), &mut g),
            SMS20_OK
        );
        assert_eq!((g.serial, g.lead_s), (1, 0.0));
        // First used 5 ticks after its snapshot; reported at the next command.
        for tick in [5, 6] {
            assert_eq!(command(tick, &mut u, &mut h), SMS20_OK);
        }
        assert_eq!(
            sms20_gain_solve(ctrl, 6, 0.006, x0.as_ptr(), &mut g),
            SMS20_OK
        );
        assert_eq!(
            (g.serial, g.lead_s, g.compensation),
            (2, 0.005, 0b111),
            "{g:?}"
        );
        assert_eq!(g.time_to_go, config.tf - 0.006, "the snapshot's time to go");
        assert_eq!(command(11, &mut u, &mut h), SMS20_OK);
        assert_eq!(h.gain_state, SMS20_GAIN_FRESH);
        assert!(u.iter().all(|v| v.is_finite()), "{u:?}");
    }
}
