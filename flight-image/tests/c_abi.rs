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
    let cases: [(fn(&mut Sms20Config), i32, i32); 7] = [
        (|c| c.q[7] = -1.0, SMS20_ERR_CONFIG_Q, 7),
        (|c| c.r[3] = 0.0, SMS20_ERR_CONFIG_R, 3),
        (|c| c.f[39] = f64::NAN, SMS20_ERR_CONFIG_F, 39),
        (|c| c.tf = -2.0, SMS20_ERR_CONFIG_TF, -1),
        (|c| c.q_ref[12] = f64::INFINITY, SMS20_ERR_CONFIG_Q_REF, 12),
        (|c| c.law = 3, SMS20_ERR_CONFIG_LAW, -1),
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
    assert_eq!(h.reserved, [0; 4]);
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
