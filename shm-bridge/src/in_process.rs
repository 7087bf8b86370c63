//! The in-process reference: the same plant and the same law, called in the same order as over
//! the bridge, without processes or clocks, and the comparison of a bridge trajectory with it.
//!
//! Tick semantics (shared by `sms-plant` and [`simulate`]; the rows are
//! [`crate::records::TrajectoryRow`]): state `x_k` at `t_k = k dt` is
//! published; the command `u_k` computed from it is held over `[t_k, t_{k+1})`; the plant applies
//! it at tick `k + 1` (the command "answers the previous tick"), producing `x_{k+1}`. A run of
//! `ticks` steps has `ticks + 1` states and `ticks` commands.

use crate::laws::seams::{
    guarded_step, FlightLaw, PlantError, PlantModel, SafeCommand, StateLimits,
};
use crate::messages::{Health, DOF};
use crate::records::{CommandSource, Comparison, TrajectoryRow};

/// Runs `ticks` steps of plant and law in process, with the bridge's rules: the law runs through
/// [`guarded_step`]; a withheld command is replaced by `safe`.
pub fn simulate(
    plant: &mut dyn PlantModel,
    law: &mut dyn FlightLaw,
    limits: &StateLimits,
    safe: &SafeCommand,
    dt: f64,
    ticks: u64,
) -> Result<Vec<TrajectoryRow>, PlantError> {
    let mut rows = Vec::with_capacity(ticks as usize + 1);
    let mut last_valid: Option<[f64; DOF]> = None;
    let (q0, qd0) = plant.state();
    prepare(law, &q0, &qd0);
    for k in 0..=ticks {
        let t = k as f64 * dt;
        let (q, qd) = plant.state();
        if k == ticks {
            rows.push(TrajectoryRow {
                t,
                q,
                qd,
                u: [0.0; DOF],
                source: CommandSource::Final,
                health: 0,
            });
            break;
        }
        let mut u = [0.0; DOF];
        let h: Health = guarded_step(law, limits, t, &q, &qd, &mut u);
        let source = if h.command_valid() {
            last_valid = Some(u);
            CommandSource::Fresh
        } else {
            u = safe.command(last_valid.as_ref());
            CommandSource::SafeInvalid
        };
        rows.push(TrajectoryRow {
            t,
            q,
            qd,
            u,
            source,
            health: h.flags,
        });
        plant.advance(&u, dt)?;
    }
    Ok(rows)
}

/// Re-runs a bridge run in process on the bridge's own schedule: where the bridge applied a
/// fresh command the law runs and its command is applied; where it held or applied the safe
/// command the same is done, and the law still steps the state (its command discarded) unless
/// the controller never took that state (`skipped`, `flight-N.json`'s `skipped_seqs`): over the
/// bridge the controller ran the law on every state it took, and only the answer came too late.
/// So a law with internal state (warm starts) evolves as it did over the bridge, and the replay
/// equals a bridge run without controller faults bit for bit, deadline misses included.
pub fn replay(
    plant: &mut dyn PlantModel,
    law: &mut dyn FlightLaw,
    limits: &StateLimits,
    safe: &SafeCommand,
    dt: f64,
    sources: &[CommandSource],
    skipped: &[u64],
) -> Result<Vec<TrajectoryRow>, PlantError> {
    let mut rows = Vec::with_capacity(sources.len() + 1);
    let mut last_valid: Option<[f64; DOF]> = None;
    let (q0, qd0) = plant.state();
    prepare(law, &q0, &qd0);
    for (k, &src) in sources.iter().enumerate() {
        let t = k as f64 * dt;
        let (q, qd) = plant.state();
        let mut u = [0.0; DOF];
        let mut flags = 0;
        let source = match src {
            CommandSource::Final => {
                rows.push(TrajectoryRow {
                    t,
                    q,
                    qd,
                    u,
                    source: CommandSource::Final,
                    health: 0,
                });
                break;
            }
            CommandSource::Fresh | CommandSource::SafeInvalid => {
                let h = guarded_step(law, limits, t, &q, &qd, &mut u);
                flags = h.flags;
                if h.command_valid() {
                    last_valid = Some(u);
                    CommandSource::Fresh
                } else {
                    u = safe.command(last_valid.as_ref());
                    CommandSource::SafeInvalid
                }
            }
            CommandSource::Hold | CommandSource::SafeMissing => {
                if !skipped.contains(&(k as u64)) {
                    let mut late = [0.0; DOF];
                    let _ = guarded_step(law, limits, t, &q, &qd, &mut late);
                }
                if src == CommandSource::Hold {
                    u = last_valid.unwrap_or([0.0; DOF]);
                } else {
                    u = safe.command(last_valid.as_ref());
                }
                src
            }
        };
        rows.push(TrajectoryRow {
            t,
            q,
            qd,
            u,
            source,
            health: flags,
        });
        plant.advance(&u, dt)?;
    }
    Ok(rows)
}

/// Compares a bridge trajectory with the in-process one (see [`Comparison`]). The last compared
/// row's command is skipped when it was not `Fresh` (the in-process run had a fresh one).
pub fn compare(bridge: &[TrajectoryRow], reference: &[TrajectoryRow]) -> Comparison {
    let first_not_fresh = bridge
        .iter()
        .position(|r| r.source != CommandSource::Fresh && r.source != CommandSource::Final);
    let n = first_not_fresh
        .map(|k| k + 1)
        .unwrap_or(bridge.len())
        .min(reference.len());
    compare_rows(bridge, reference, n, first_not_fresh.is_none())
}

/// Compares every row of two trajectories, commands included; a row whose command sources
/// differ counts as a difference. Used against [`replay`].
pub fn compare_full(bridge: &[TrajectoryRow], reference: &[TrajectoryRow]) -> Comparison {
    let all_fresh = bridge
        .iter()
        .all(|r| r.source == CommandSource::Fresh || r.source == CommandSource::Final);
    let mut c = compare_rows(
        bridge,
        reference,
        bridge.len().min(reference.len()),
        all_fresh,
    );
    if bridge.len() != reference.len() {
        c.first_difference_row
            .get_or_insert(bridge.len().min(reference.len()));
        c.bitwise_equal = false;
    }
    c
}

fn compare_rows(
    bridge: &[TrajectoryRow],
    reference: &[TrajectoryRow],
    n: usize,
    all_fresh: bool,
) -> Comparison {
    let mut max_abs_diff: f64 = 0.0;
    let mut first_difference_row = None;
    for k in 0..n {
        let (b, r) = (&bridge[k], &reference[k]);
        let mut pairs: Vec<(f64, f64)> = vec![(b.t, r.t)];
        pairs.extend(b.q.iter().copied().zip(r.q.iter().copied()));
        pairs.extend(b.qd.iter().copied().zip(r.qd.iter().copied()));
        let same_source = b.source == r.source;
        // The last compared row of a prefix comparison may be the bridge's first non-fresh
        // command; its command legitimately differs from the reference's fresh one.
        let prefix_end = k + 1 == n && !all_fresh && b.source != CommandSource::Fresh;
        if same_source && b.source != CommandSource::Final {
            pairs.extend(b.u.iter().copied().zip(r.u.iter().copied()));
        } else if !same_source && !prefix_end {
            first_difference_row.get_or_insert(k);
        }
        for (x, y) in pairs {
            if x.to_bits() != y.to_bits() {
                first_difference_row.get_or_insert(k);
                let d = (x - y).abs();
                max_abs_diff = if d.is_nan() {
                    f64::INFINITY
                } else {
                    max_abs_diff.max(d)
                };
            }
        }
    }
    Comparison {
        compared_rows: n,
        bridge_rows: bridge.len(),
        all_fresh,
        first_difference_row,
        max_abs_diff,
        bitwise_equal: first_difference_row.is_none() && n > 0,
    }
}

/// Arms the law on the initial state as `sms-flight` does: a failed arming is reported and the
/// law flies on (so that the reference runs the same law as the rehearsal).
fn prepare(law: &mut dyn FlightLaw, q0: &[f64; DOF], qd0: &[f64; DOF]) {
    if let Err(e) = law.prepare(0.0, q0, qd0) {
        eprintln!("in-process reference: {e}; the law flies on");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::demo::{DoubleIntegrators, PdLaw};
    use crate::records::{read_trajectory_csv, write_trajectory_csv};

    /// The PD loop on unit-mass double integrators under exact zero-order hold is the linear
    /// recursion x_{k+1} = Phi x_k, Phi = [[1 - kp dt^2/2, dt - kd dt^2/2], [-kp dt, 1 - kd dt]].
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn closed_loop_matches_its_analytic_recursion_and_converges() {
        let (kp, kd, dt, ticks) = (100.0, 20.0, 1e-3, 2000u64);
        let mut q0 = [0.0; DOF];
        for (i, q) in q0.iter_mut().enumerate() {
            *q = (i as f64 + 1.0) * 0.05 * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        let mut plant = DoubleIntegrators {
            q: q0,
            qd: [0.0; DOF],
        };
        let mut law = PdLaw { kp, kd };
        let rows = simulate(
            &mut plant,
            &mut law,
            &StateLimits::uniform(1e3, 1e3),
            &SafeCommand::Zero,
            dt,
            ticks,
        )
        .unwrap();
        assert_eq!(rows.len(), ticks as usize + 1);
        let phi = [
            [1.0 - kp * dt * dt / 2.0, dt - kd * dt * dt / 2.0],
            [-kp * dt, 1.0 - kd * dt],
        ];
        // Phi^ticks by repeated squaring-free multiplication, in f64.
        let mut p = [[1.0, 0.0], [0.0, 1.0]];
        for _ in 0..ticks {
            p = [
                [
                    phi[0][0] * p[0][0] + phi[0][1] * p[1][0],
                    phi[0][0] * p[0][1] + phi[0][1] * p[1][1],
                ],
                [
                    phi[1][0] * p[0][0] + phi[1][1] * p[1][0],
                    phi[1][0] * p[0][1] + phi[1][1] * p[1][1],
                ],
            ];
        }
        let last = rows.last().unwrap();
        for i in 0..DOF {
            let q_expect = p[0][0] * q0[i];
            let qd_expect = p[1][0] * q0[i];
            assert!((last.q[i] - q_expect).abs() <= 1e-12 * q0[i].abs(), "q{i}");
            assert!(
                (last.qd[i] - qd_expect).abs() <= 1e-12 * q0[i].abs(),
                "qd{i}"
            );
        }
        // Continuous critically damped solution q(t) = q0 (1 + w t) e^{-w t}, w = 10: the
        // zero-order-hold loop is within O(dt) of it.
        let t = ticks as f64 * dt;
        let w: f64 = 10.0;
        for i in 0..DOF {
            let qc = q0[i] * (1.0 + w * t) * (-w * t).exp();
            assert!((last.q[i] - qc).abs() < 1e-2 * q0[i].abs() + 1e-9);
        }
    }

    /// A law with internal state: its command depends on how many states it has stepped.
    struct Counting {
        steps: u32,
    }
    impl FlightLaw for Counting {
        fn step(
            &mut self,
            _t: f64,
            q: &[f64; DOF],
            _qd: &[f64; DOF],
            u: &mut [f64; DOF],
        ) -> Health {
            self.steps += 1;
            for (u, q) in u.iter_mut().zip(q) {
                *u = -q * (1.0 + f64::from(self.steps) * 1e-3);
            }
            Health::NOMINAL
        }
    }

    fn plant() -> DoubleIntegrators {
        DoubleIntegrators {
            q: [0.25; DOF],
            qd: [0.0; DOF],
        }
    }

    /// With every command fresh, the replay is the plain run, bit for bit. With held and safe
    /// commands it applies them, and the law still steps every state but the skipped ones (as
    /// the controller did over the bridge, its late answers discarded).
    #[test]
    fn replay_of_an_all_fresh_schedule_is_the_plain_run() {
        let limits = StateLimits::uniform(1e3, 1e3);
        let (dt, ticks) = (1e-2, 12u64);
        let plain = simulate(
            &mut plant(),
            &mut Counting { steps: 0 },
            &limits,
            &SafeCommand::Zero,
            dt,
            ticks,
        )
        .unwrap();
        let sources: Vec<CommandSource> = plain.iter().map(|r| r.source).collect();
        let replayed = replay(
            &mut plant(),
            &mut Counting { steps: 0 },
            &limits,
            &SafeCommand::Zero,
            dt,
            &sources,
            &[],
        )
        .unwrap();
        let c = compare_full(&replayed, &plain);
        assert!(c.bitwise_equal && c.all_fresh, "{c:?}");

        use CommandSource::*;
        let schedule = [Fresh, Hold, Hold, SafeMissing, Fresh, Fresh, Final];
        let mut law = Counting { steps: 0 };
        let rows = replay(
            &mut plant(),
            &mut law,
            &limits,
            &SafeCommand::Zero,
            dt,
            &schedule,
            &[2],
        )
        .unwrap();
        // Six states answered or late, one of them never taken by the controller.
        assert_eq!(law.steps, 5);
        assert_eq!(rows.iter().map(|r| r.source).collect::<Vec<_>>(), schedule);
        assert_eq!(rows[1].u, rows[0].u, "held");
        assert_eq!(rows[3].u, [0.0; DOF], "safe");
        // Row 4's command is the law's 4th step (states 0, 1, 3 before it; 2 skipped).
        assert_eq!(rows[4].u[0], -rows[4].q[0] * (1.0 + 4e-3));
    }

    #[test]
    fn trajectory_csv_round_trips_bitwise() {
        let mut plant = DoubleIntegrators {
            q: [0.3; DOF],
            qd: [-0.1; DOF],
        };
        let mut law = PdLaw {
            kp: 3.0,
            kd: 1.0 / 3.0,
        };
        let rows = simulate(
            &mut plant,
            &mut law,
            &StateLimits::uniform(1e3, 1e3),
            &SafeCommand::Zero,
            1e-3,
            50,
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("shm-bridge-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("trajectory.csv");
        write_trajectory_csv(&path, &rows).unwrap();
        let back = read_trajectory_csv(&path).unwrap();
        let c = compare(&back, &rows);
        assert!(
            c.bitwise_equal && c.all_fresh && c.compared_rows == rows.len(),
            "{c:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
