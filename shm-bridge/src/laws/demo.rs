//! The demonstration pair: 20 unit-mass double integrators under a PD law, whose closed loop is
//! known in closed form (`in_process::tests`), and a wrapper that makes a law overrun its
//! compute budget on purpose. The fault and transport tests fly it: a fault's handling does not
//! depend on the law.

use super::seams::{FlightLaw, PlantError, PlantModel};
use crate::messages::{all_finite, health, Health, DOF};

/// Test and demonstration plant: 20 decoupled unit-mass double integrators, integrated exactly
/// under zero-order hold: `q += qd dt + u dt^2 / 2`, `qd += u dt`.
#[derive(Debug, Clone)]
pub struct DoubleIntegrators {
    /// Positions.
    pub q: [f64; DOF],
    /// Velocities.
    pub qd: [f64; DOF],
}

impl PlantModel for DoubleIntegrators {
    fn state(&self) -> ([f64; DOF], [f64; DOF]) {
        (self.q, self.qd)
    }

    #[allow(clippy::needless_range_loop)]
    fn advance(&mut self, u: &[f64; DOF], dt: f64) -> Result<(), PlantError> {
        if !all_finite(u) || !dt.is_finite() || dt <= 0.0 {
            return Err(PlantError::BadInput {
                plant: "double integrators",
                dt,
            });
        }
        for i in 0..DOF {
            self.q[i] += self.qd[i] * dt + 0.5 * u[i] * dt * dt;
            self.qd[i] += u[i] * dt;
        }
        Ok(())
    }
}

/// Test and demonstration law: `u = -kp q - kd qd` on every coordinate.
#[derive(Debug, Clone, Copy)]
pub struct PdLaw {
    /// Position gain.
    pub kp: f64,
    /// Rate gain.
    pub kd: f64,
}

impl FlightLaw for PdLaw {
    #[allow(clippy::needless_range_loop)]
    fn step(&mut self, _t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        for i in 0..DOF {
            u[i] = -self.kp * q[i] - self.kd * qd[i];
        }
        Health::NOMINAL
    }
}

/// Wraps a law and makes every `every`-th step burn `spin_ns` of CPU first: a controlled
/// compute overrun, to show that such misses are told apart from operating-system lateness.
pub struct ComputeSpike<L> {
    /// The wrapped law.
    pub inner: L,
    /// CPU time to burn on a spiking step.
    pub spin_ns: u64,
    /// Spike on steps `every, 2 every, ...` (0: never).
    pub every: u64,
    /// Steps done.
    pub calls: u64,
}

/// Health bit of a [`ComputeSpike`] step that burned its CPU time (a law-specific bit): the
/// overrun is known by the command itself, so a test can tell it from the host's doing.
pub const SPIKED: u32 = 1 << health::LAW_SPECIFIC_SHIFT;

impl<L: FlightLaw> FlightLaw for ComputeSpike<L> {
    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        self.calls += 1;
        let spike = self.every > 0 && self.calls.is_multiple_of(self.every);
        if spike {
            let start = crate::timing::thread_cpu_ns();
            while crate::timing::thread_cpu_ns() - start < self.spin_ns {
                std::hint::spin_loop();
            }
        }
        let mut h = self.inner.step(t, q, qd, u);
        if spike {
            h.flags |= SPIKED;
        }
        h
    }
}
