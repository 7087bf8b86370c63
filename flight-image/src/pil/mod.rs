//! The host side of processor in the loop (issue 24): QEMU (`qemu`), the virtual time base's
//! link (`fifo`) and its lock-step session (`session`), the plant it closes the loop with
//! (`plant`), the injected faults (`faults`), what a run records (`evidence`) and its report
//! (`report`). `flight-pil-host` is the standalone harness (the plant-sim plant in process);
//! the rig's relay (`sms-hil --flight qemu-m7|qemu-a53`) is shm-bridge's.

pub mod evidence;
pub mod fault_check;
pub mod faults;
pub mod fifo;
pub mod plant;
pub mod qemu;
pub mod realtime;
pub mod report;
pub mod scenario;
pub mod session;
pub mod uart;
