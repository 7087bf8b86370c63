//! Shared by the regulator tests (and the controller bench): the paper's regulation of
//! section 5.2 (Table 3 weights, F = 20 Q) and a short closed loop on the controller's own
//! dynamics (qdd = M^-1 (u - c), semi-implicit Euler at the control rate) to get realistic
//! consecutive states.
#![allow(dead_code)]

use controller::linalg::CareOptions;
use controller::models::SMS20;
use controller::regulator::{Config, Law, Sms20Controller};
use controller::{CoriolisChoice, Data};
use nalgebra::SVector;

/// Diagonal weights written as `(value, count)` runs.
fn runs<const K: usize>(r: &[(f64, usize)]) -> SVector<f64, K> {
    let mut v = SVector::<f64, K>::zeros();
    let mut i = 0;
    for &(x, c) in r {
        for _ in 0..c {
            v[i] = x;
            i += 1;
        }
    }
    assert_eq!(i, K);
    v
}

/// The paper's target: base m / deg, arms deg (scenarios/paper_regulation.toml).
pub fn paper_target() -> SVector<f64, 40> {
    let deg = [
        1.0, 0.0, 1.0, 40.0, 0.0, -25.0, -60.0, -25.0, 10.0, -45.0, -15.0, 25.0, 0.0, -60.0, 25.0,
        -10.0, -45.0, 15.0, -25.0, 0.0,
    ];
    let mut x = SVector::<f64, 40>::zeros();
    for i in 0..20 {
        x[i] = if i < 3 { deg[i] } else { deg[i].to_radians() };
    }
    x
}

pub fn paper_config(law: Law) -> Config<20, 40> {
    let q = runs::<40>(&[(10.0, 6), (8.0, 14), (1.0, 6), (20.0, 14)]);
    Config {
        law,
        q,
        r: runs::<20>(&[(1e-3, 6), (10.0, 14)]),
        f: q * 20.0,
        tf: 10.0,
        x_ref: paper_target(),
        coriolis: CoriolisChoice::PseudoInverse,
        care: CareOptions::default(),
    }
}

pub fn paper_controller(law: Law) -> Box<Sms20Controller> {
    Box::new(Sms20Controller::new(SMS20, paper_config(law)).expect("controller"))
}

/// Plant step of the controller's own model: qdd = M^-1 (u - c), semi-implicit Euler.
pub fn plant_step(
    data: &mut Data<20>,
    x: &SVector<f64, 40>,
    u: &SVector<f64, 20>,
    dt: f64,
) -> SVector<f64, 40> {
    let q: SVector<f64, 20> = x.fixed_rows::<20>(0).into_owned();
    let qd: SVector<f64, 20> = x.fixed_rows::<20>(20).into_owned();
    controller::dynamics::crba::crba(&SMS20, data, &q).unwrap();
    controller::dynamics::coriolis::coriolis_vector(&SMS20, data, &q, &qd).unwrap();
    let qdd = data
        .mass
        .cholesky()
        .unwrap()
        .solve(&(u - data.coriolis_vector));
    let qd2 = qd + qdd * dt;
    let q2 = q + qd2 * dt;
    let mut out = SVector::<f64, 40>::zeros();
    out.fixed_rows_mut::<20>(0).copy_from(&q2);
    out.fixed_rows_mut::<20>(20).copy_from(&qd2);
    out
}

/// `steps` consecutive states (t = k dt, from rest at home) of the paper's regulation under the
/// finite-time controller, with the time of each.
pub fn paper_trajectory(steps: usize, dt: f64) -> Vec<(f64, SVector<f64, 40>)> {
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let mut data = Box::new(Data::<20>::new());
    let mut x = SVector::<f64, 40>::zeros();
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        out.push((t, x));
        let h = c.step(t, &x);
        assert!(h.ok(), "step {k}: {h:?}");
        x = plant_step(&mut data, &x, &c.u, dt);
    }
    out
}
