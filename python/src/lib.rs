//! The Python package's native module, `sms_sdre._native`: the controller (single task and two
//! tasks), its health, the dynamics of any URDF the CLI accepts, the simulation and its plant.
//! The pure-Python side (`sms_sdre/`) adds the exceptions, the `Run` result and the readers of
//! a run's and a rehearsal's files.
//!
//! Every class is `frozen` with its mutable parts behind locks (no `unsendable`): any thread
//! may call any object, and the long calls release the GIL.

mod arrays;
mod dynamics;
mod errors;
mod health;
mod setup;
mod simulate;
mod single_task;
mod two_task;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<single_task::Controller>()?;
    m.add_class::<two_task::TwoTask>()?;
    m.add_class::<health::Health>()?;
    m.add_class::<health::GainHealth>()?;
    m.add_class::<health::CareReport>()?;
    m.add_class::<health::Margins>()?;
    m.add_class::<health::StepErrorInfo>()?;
    m.add_class::<health::Mode>()?;
    m.add_class::<health::GainSource>()?;
    m.add_class::<health::CarePath>()?;
    m.add_class::<dynamics::Dynamics>()?;
    m.add_class::<simulate::Plant>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate_raw, m)?)?;
    m.add("DOF", setup::DOF)?;
    m.add("STATES", setup::STATES)?;
    m.add(
        "JOINT_NAMES",
        controller::models::SMS20_JOINT_NAMES.to_vec(),
    )?;
    m.add("PAPER_TF", controller::paper::TF)?;
    m.add("PAPER_Q_DIAG", controller::paper::Q_DIAG.to_vec())?;
    m.add("PAPER_R_DIAG", controller::paper::R_DIAG.to_vec())?;
    m.add("PAPER_F_OVER_Q", controller::paper::F_OVER_Q)?;
    m.add(
        "PAPER_TARGET_Q",
        controller::paper::target_q()
            .iter()
            .copied()
            .collect::<Vec<f64>>(),
    )?;
    Ok(())
}
