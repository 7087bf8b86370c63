//! The plant's side of the command service: every waiting command is taken out of iceoryx2 and
//! sorted into the answer the next tick needs, late answers, and foreign commands.

use crate::messages::{health, CommandMsg};
use crate::records::LateCommand;
use crate::timing::now_ns;
use crate::transport::CommandSubscriber;

/// Most late answers and controller stalls kept (the memory is bounded and allocated up front).
const RECORD_LIMIT: usize = 100_000;
/// Foreign pids kept.
const FOREIGN_PID_LIMIT: usize = 16;

/// The answer to the state the next tick needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pending {
    pub cmd: CommandMsg,
    /// When the plant saw it.
    pub observed_ns: u64,
    /// Seen while polling right after the publish (its round trip is then exact).
    pub exact: bool,
}

#[derive(Default)]
pub(super) struct Inbox {
    pub pending: Option<Pending>,
    pub late: Vec<LateCommand>,
    pub foreign: u64,
    pub foreign_pids: Vec<u64>,
    pub receive_errors: u64,
    pub late_this_tick: u32,
    /// Controller stalls reported in its commands.
    pub stalls: Vec<[u64; 2]>,
}

impl Inbox {
    /// An inbox whose records are allocated before the clock starts.
    pub fn with_capacity() -> Inbox {
        Inbox {
            late: Vec::with_capacity(1024),
            stalls: Vec::with_capacity(4096),
            ..Default::default()
        }
    }

    /// Takes every waiting command out of iceoryx2 and sorts it: the answer to `expected`
    /// becomes pending, older answers are late, anything from another session is foreign.
    pub fn drain(
        &mut self,
        sub: &CommandSubscriber,
        session: u64,
        expected: u64,
        tick: u64,
        exact: bool,
    ) -> bool {
        let mut got_expected = false;
        loop {
            let c = match sub.receive() {
                Ok(Some(s)) => *s.payload(),
                Ok(None) => break,
                Err(_) => {
                    self.receive_errors += 1;
                    break;
                }
            };
            let observed_ns = now_ns();
            if c.session_echo != session {
                self.note_foreign(c.controller_pid);
                continue;
            }
            self.note_stall(&c);
            if c.health.flags & health::ARMING_ACK != 0 {
                continue;
            }
            if c.seq_echo == expected {
                self.pending = Some(Pending {
                    cmd: c,
                    observed_ns,
                    exact,
                });
                got_expected = true;
            } else if c.seq_echo < expected {
                self.note_late(&c, tick, observed_ns);
            } else {
                // An answer to a state not yet published: not ours.
                self.foreign += 1;
            }
        }
        got_expected
    }

    fn note_foreign(&mut self, pid: u64) {
        self.foreign += 1;
        if self.foreign_pids.len() < FOREIGN_PID_LIMIT && !self.foreign_pids.contains(&pid) {
            self.foreign_pids.push(pid);
        }
    }

    fn note_stall(&mut self, c: &CommandMsg) {
        if c.stall_end_ns != 0
            && self.stalls.last().map(|w| w[0]) != Some(c.stall_start_ns)
            && self.stalls.len() < RECORD_LIMIT
        {
            self.stalls.push([c.stall_start_ns, c.stall_end_ns]);
        }
    }

    fn note_late(&mut self, c: &CommandMsg, tick: u64, observed_ns: u64) {
        self.late_this_tick += 1;
        if self.late.len() < RECORD_LIMIT {
            self.late.push(LateCommand {
                seq_echo: c.seq_echo,
                observed_tick: tick,
                observed_ns,
                compute_ns: c.compute_ns,
                compute_cpu_ns: c.compute_cpu_ns,
                state_pub_ns: c.state_pub_ns,
                rx_ns: c.rx_ns,
                tx_ns: c.tx_ns,
                controller_pid: c.controller_pid,
                health: c.health.flags,
            });
        }
    }
}
