//! What the controller receives (issue 23), off unless a scenario has a `[sensors]` section:
//! per coordinate i,
//!
//!   q~_i(k) = q_i(k - d_i) + b_i + sigma_i n_i(k),   qd~ likewise with its own bias and sigma,
//!
//! a delay of d_i whole ticks, a constant bias and white Gaussian noise, set per joint group.
//! Before the clock started the sensor read the initial state (k - d < 0 reads x(0)). The noise
//! comes from the run's stream `sensors.noise` ([`crate::dispersion::rng`]): each tick draws,
//! in coordinate order, one normal for each q_i with sigma > 0, then one for each qd_i with
//! sigma > 0. The plant keeps the true state; the run records both.

use crate::dispersion::rng::Stream;
use crate::integrate::State;
use std::collections::VecDeque;

/// Largest sensor delay a scenario may set, ticks.
pub const MAX_SENSOR_DELAY_TICKS: u64 = 1000;

/// The sensor settings of a run, one entry per coordinate (SI units: m, rad, per s).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSettings {
    pub q_noise_sd: Vec<f64>,
    pub qd_noise_sd: Vec<f64>,
    pub q_bias: Vec<f64>,
    pub qd_bias: Vec<f64>,
    pub delay_ticks: Vec<u64>,
}

impl SensorSettings {
    /// Exact sensors for `n` coordinates.
    pub fn exact(n: usize) -> Self {
        SensorSettings {
            q_noise_sd: vec![0.0; n],
            qd_noise_sd: vec![0.0; n],
            q_bias: vec![0.0; n],
            qd_bias: vec![0.0; n],
            delay_ticks: vec![0; n],
        }
    }
}

/// The sensors of a run: settings, the recent true states, the noise stream.
pub struct Sensors<const N: usize> {
    settings: SensorSettings,
    /// The last `max delay + 1` true states, newest last.
    history: VecDeque<State<N>>,
    depth: usize,
    noise: Stream,
}

impl<const N: usize> Sensors<N> {
    /// Sensors of `settings` (N entries each, checked by the scenario), reading `x0` before the
    /// clock starts, noise from the stream `sensors.noise` of `run_seed`.
    pub fn new(settings: SensorSettings, x0: &State<N>, run_seed: u64) -> Self {
        let depth = settings.delay_ticks.iter().copied().max().unwrap_or(0) as usize + 1;
        Sensors {
            history: std::iter::repeat_n(*x0, depth).collect(),
            depth,
            settings,
            noise: Stream::new(run_seed, "sensors.noise"),
        }
    }

    /// The settings as constructed (what `applied.json` reads back).
    pub fn settings(&self) -> &SensorSettings {
        &self.settings
    }

    /// The reading of this tick, whose true state is `x`.
    pub fn measure(&mut self, x: &State<N>) -> State<N> {
        self.history.pop_front();
        self.history.push_back(*x);
        let s = &self.settings;
        let newest = self.depth - 1;
        let mut out = State::zeros();
        for i in 0..N {
            let src = &self.history[newest - s.delay_ticks[i] as usize];
            out.q[i] = src.q[i] + s.q_bias[i];
            out.qd[i] = src.qd[i] + s.qd_bias[i];
        }
        for i in 0..N {
            if s.q_noise_sd[i] > 0.0 {
                out.q[i] += s.q_noise_sd[i] * self.noise.normal();
            }
        }
        for i in 0..N {
            if s.qd_noise_sd[i] > 0.0 {
                out.qd[i] += s.qd_noise_sd[i] * self.noise.normal();
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    fn state(k: f64) -> State<2> {
        State::new(SVector::from([k, 10.0 * k]), SVector::from([-k, 0.5 * k]))
    }

    /// Hand-computed: coordinate 0 delayed 3 ticks with bias 0.25 on q, coordinate 1 exact;
    /// the first three readings of coordinate 0 are the initial state's.
    #[test]
    fn delay_and_bias_by_hand() {
        let mut s = SensorSettings::exact(2);
        s.delay_ticks[0] = 3;
        s.q_bias[0] = 0.25;
        let mut sensors = Sensors::<2>::new(s, &state(0.0), 1);
        for k in 0..10 {
            let m = sensors.measure(&state(k as f64));
            let src = (k as f64 - 3.0).max(0.0);
            assert_eq!(m.q[0], src + 0.25, "tick {k}");
            assert_eq!(m.qd[0], -src);
            assert_eq!((m.q[1], m.qd[1]), (10.0 * k as f64, 0.5 * k as f64));
        }
    }

    /// The noise is sigma times the stream's normals in the documented order (reproduced by a
    /// second stream of the same seed), and its sample deviation is sigma.
    #[test]
    fn noise_is_the_seeded_stream_scaled() {
        let mut s = SensorSettings::exact(2);
        s.q_noise_sd = vec![0.0, 2e-3];
        s.qd_noise_sd = vec![1e-4, 0.0];
        let mut sensors = Sensors::<2>::new(s, &state(0.0), 42);
        let mut reference = Stream::new(42, "sensors.noise");
        let n = 20_000;
        let mut dev = Vec::with_capacity(n);
        for k in 0..n {
            let x = state(k as f64 * 1e-3);
            let m = sensors.measure(&x);
            let (nq, nqd) = (reference.normal(), reference.normal());
            assert_eq!(m.q[1], x.q[1] + 2e-3 * nq);
            assert_eq!(m.qd[0], x.qd[0] + 1e-4 * nqd);
            assert_eq!((m.q[0], m.qd[1]), (x.q[0], x.qd[1]));
            dev.push(m.q[1] - x.q[1]);
        }
        let (mean, sd) = crate::stats::mean_sd(&dev).unwrap();
        assert!(mean.abs() < 5.0 * 2e-3 / (n as f64).sqrt());
        assert!(
            (sd / 2e-3 - 1.0).abs() < 5.0 / (2.0 * n as f64).sqrt(),
            "sd {sd}"
        );
    }
}
