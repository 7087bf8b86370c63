//! The paper's regulation of section 5.2 (Table 3 weights, F = 20 Q, t_f = 10 s, the target of
//! `scenarios/paper_regulation.toml`), taken from `controller::paper`, and a short closed loop on
//! the controller's own dynamics (qdd = M^-1 (u - c), semi-implicit Euler at the control rate)
//! to get realistic consecutive states for the regulator's tests and benches.

use controller::models::SMS20;
use controller::regulator::{Config, Law, Sms20Controller};
use controller::{Data, State};

/// The paper's regulation problem for `law` (`controller::paper::regulation_config`).
pub fn paper_config(law: Law) -> Config<20, 40> {
    controller::paper::regulation_config(law)
}

/// A controller of the reference robot on the paper's problem, boxed (it is large).
pub fn paper_controller(law: Law) -> Box<Sms20Controller> {
    Box::new(Sms20Controller::new(SMS20, paper_config(law)).expect("controller"))
}

/// Plant step of the controller's own model: qdd = M^-1 (u - c), semi-implicit Euler.
pub fn plant_step(
    data: &mut Data<20>,
    x: &State<20>,
    u: &nalgebra::SVector<f64, 20>,
    dt: f64,
) -> State<20> {
    controller::dynamics::crba::crba(&SMS20, data, &x.q).unwrap();
    controller::dynamics::coriolis::coriolis_vector(&SMS20, data, &x.q, &x.qd).unwrap();
    let qdd = data
        .mass
        .cholesky()
        .unwrap()
        .solve(&(u - data.coriolis_vector));
    let qd2 = x.qd + qdd * dt;
    State::new(x.q + qd2 * dt, qd2)
}

/// `steps` consecutive states (t = k dt, from rest at home) of the paper's regulation under the
/// finite-time controller, with the time of each.
pub fn paper_trajectory(steps: usize, dt: f64) -> Vec<(f64, State<20>)> {
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let mut data = Box::new(Data::<20>::new());
    let mut x = State::<20>::zeros();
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
