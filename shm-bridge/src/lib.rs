//! Hardware-in-the-loop rehearsal: the plant and the flight controller as two processes
//! exchanging fixed-layout messages over iceoryx2 shared memory at a fixed rate, with deadline
//! evidence (latency, period jitter, misses) and fault handling.
//!
//! * [`records`], [`messages`]: the ground floor. Every file that crosses a process boundary,
//!   one typed definition each (`plant-stats.json`, `flight-N.json`, `timing.csv`,
//!   `trajectory.csv`, `hil-report.json`), and the `#[repr(C)]` state and command payloads.
//! * [`laws`]: the two seams ([`laws::seams::PlantModel`], [`laws::seams::FlightLaw`]) with the
//!   state guard and the safe command, and the plants and laws behind them (the demonstration
//!   pair, a scenario's pair, the two-task law, the flight image on an emulated processor);
//!   [`rig_choice::build`] picks the pair a rehearsal runs.
//! * [`plant`], [`flight`], [`hil`]: the three programs `sms-plant`, `sms-flight`, `sms-hil`.
//! * [`in_process`]: the in-process reference run, its replay of a bridge run, and the
//!   trajectory comparison.
//! * [`report`], [`latency_figure`]: from the records to `hil-report.json`, the verdict and
//!   `latency.png`.
//! * [`timing`], [`transport`]: clocks and real-time set-up; iceoryx2 plumbing and cleanup.
//! * [`view`]: the rehearsal's self-contained HTML page (`sms-hil --view`), built with
//!   `plant_sim::output::page` from the files above.

pub mod faults;
pub mod flight;
pub mod hil;
pub mod in_process;
pub mod latency_figure;
pub mod laws;
pub mod messages;
pub mod option_error;
pub mod plant;
pub mod records;
pub mod report;
pub mod rig_choice;
pub mod timing;
pub mod transport;
pub mod view;
