//! Hardware-in-the-loop rehearsal: the plant and the flight controller as two processes
//! exchanging fixed-layout messages over iceoryx2 shared memory at a fixed rate, with deadline
//! evidence (latency, period jitter, misses) and fault handling.
//!
//! * [`messages`]: the `#[repr(C)]` state and command payloads and the service names.
//! * [`model`]: the two seams, [`model::PlantModel`] and [`model::FlightLaw`], the state guard
//!   and the demonstration plant and law; [`rig::build`] picks the pair a rehearsal runs.
//! * [`plant`], [`flight`], [`hil`]: the three programs `sms-plant`, `sms-flight`, `sms-hil`.
//! * [`two_task`]: the two-task law (command and gain threads) and its one-thread two-rate
//!   reference.
//! * [`pil_law`]: the flight image on an emulated flight processor as the law (`--flight`).
//! * [`sim`]: the in-process reference run and the trajectory file.
//! * [`records`]: every file that crosses a process boundary, one typed definition each
//!   (`plant-stats.json`, `flight-N.json`, `timing.csv`, `hil-report.json`).
//! * [`report`], [`plot`]: from the records to `hil-report.json`, the verdict and the figure.
//! * [`timing`], [`transport`]: clocks and real-time set-up; iceoryx2 plumbing and cleanup.
//! * [`view`]: the rehearsal's self-contained HTML page (`sms-hil --view`), built with
//!   `plant_sim::output::page` from the files above.

pub mod faults;
pub mod flight;
pub mod hil;
pub mod messages;
pub mod model;
pub mod pil_law;
pub mod plant;
pub mod plot;
pub mod records;
pub mod report;
pub mod rig;
pub mod robot;
pub mod sim;
pub mod timing;
pub mod transport;
pub mod two_task;
pub mod view;
