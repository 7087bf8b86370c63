//! The actuators between the controller's command and the plant (issue 23), off unless a
//! scenario has an `[actuators]` section: per generalized force i,
//!
//!   tau_i y_i' = c_i - y_i          (first-order lag of time constant tau_i; y_i = c_i if 0)
//!   f_i = sat_{F_i}((1 + s_i) y_i + b_i)   (scale-factor error s_i, bias b_i, limit F_i)
//!
//! with the command c held over each control period (zero-order hold). Over a period of
//! length dt from y(0) the lag is exact: y(h) = c + (y(0) - c) exp(-h / tau), evaluated at
//! every integrator stage, so the plant sees the lagged force within the period, not a
//! staircase. Every clipped evaluation is recorded: the ticks and coordinates that saturated.

use nalgebra::SVector;

/// The actuator settings of a run, one entry per generalized force (SI: N, N m, s).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorSettings {
    /// Largest |f_i| (infinite: no limit).
    pub max_abs_u: Vec<f64>,
    /// Lag time constant, s (0: none).
    pub time_constant_s: Vec<f64>,
    /// Scale-factor error s_i (0: exact).
    pub scale_factor: Vec<f64>,
    /// Bias b_i, N or N m.
    pub bias: Vec<f64>,
}

impl ActuatorSettings {
    /// Ideal actuators for `n` coordinates (no limit, lag, error or bias).
    pub fn ideal(n: usize) -> Self {
        ActuatorSettings {
            max_abs_u: vec![f64::INFINITY; n],
            time_constant_s: vec![0.0; n],
            scale_factor: vec![0.0; n],
            bias: vec![0.0; n],
        }
    }
}

/// Which coordinates were clipped, and in how many ticks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SaturationRecord {
    /// Per coordinate: ticks in which the force was clipped at least once.
    pub ticks: Vec<u64>,
    /// Per coordinate: the first and last such tick.
    pub first_tick: Vec<Option<u64>>,
    pub last_tick: Vec<Option<u64>>,
    /// Ticks in which any coordinate was clipped.
    pub any_ticks: u64,
}

/// The actuators of a run: settings and the lag states.
#[derive(Clone, Debug)]
pub struct Actuators<const N: usize> {
    limit: SVector<f64, N>,
    tau: SVector<f64, N>,
    scale: SVector<f64, N>,
    bias: SVector<f64, N>,
    /// Lag states at the start of the current period (zero force before the clock starts).
    y: SVector<f64, N>,
    record: SaturationRecord,
}

/// The force over one period: the command held, the lag states at its start.
#[derive(Clone, Copy, Debug)]
pub struct Period<'a, const N: usize> {
    actuators: &'a Actuators<N>,
    command: SVector<f64, N>,
}

impl<const N: usize> Actuators<N> {
    /// Actuators of `settings` (N entries each, checked by the scenario), at rest.
    pub fn new(settings: &ActuatorSettings) -> Self {
        let v = |x: &[f64]| SVector::<f64, N>::from_column_slice(x);
        Actuators {
            limit: v(&settings.max_abs_u),
            tau: v(&settings.time_constant_s),
            scale: v(&settings.scale_factor),
            bias: v(&settings.bias),
            y: SVector::zeros(),
            record: SaturationRecord {
                ticks: vec![0; N],
                first_tick: vec![None; N],
                last_tick: vec![None; N],
                any_ticks: 0,
            },
        }
    }

    /// The settings as constructed (what `applied.json` reads back).
    pub fn settings(&self) -> ActuatorSettings {
        let v = |x: &SVector<f64, N>| x.iter().copied().collect();
        ActuatorSettings {
            max_abs_u: v(&self.limit),
            time_constant_s: v(&self.tau),
            scale_factor: v(&self.scale),
            bias: v(&self.bias),
        }
    }

    /// Whether any coordinate has a lag (the force then varies within a period).
    pub fn lags(&self) -> bool {
        self.tau.iter().any(|t| *t > 0.0)
    }

    pub fn saturation(&self) -> &SaturationRecord {
        &self.record
    }

    /// The period that holds `command` from the current lag states.
    pub fn period(&self, command: &SVector<f64, N>) -> Period<'_, N> {
        Period {
            actuators: self,
            command: *command,
        }
    }

    /// End the period of tick `tick` of length `dt` under `command`: advance the lag states
    /// and record the coordinates `clipped` at any of its force evaluations.
    pub fn finish_period(
        &mut self,
        tick: u64,
        command: &SVector<f64, N>,
        dt: f64,
        clipped: &[bool; N],
    ) {
        for i in 0..N {
            self.y[i] = lagged(self.y[i], command[i], self.tau[i], dt);
        }
        let r = &mut self.record;
        for (i, _) in clipped.iter().enumerate().filter(|(_, c)| **c) {
            r.ticks[i] += 1;
            r.first_tick[i].get_or_insert(tick);
            r.last_tick[i] = Some(tick);
        }
        r.any_ticks += u64::from(clipped.iter().any(|c| *c));
    }
}

/// y(h) of the lag from y0 under command c: exact for a held command.
fn lagged(y0: f64, c: f64, tau: f64, h: f64) -> f64 {
    if tau > 0.0 {
        c + (y0 - c) * libm::exp(-h / tau)
    } else {
        c
    }
}

impl<const N: usize> Period<'_, N> {
    /// The force delivered `h` seconds into the period, and which coordinates were clipped.
    pub fn force(&self, h: f64, clipped: &mut [bool; N]) -> SVector<f64, N> {
        let a = self.actuators;
        SVector::from_fn(|i, _| {
            let y = lagged(a.y[i], self.command[i], a.tau[i], h);
            let f = (1.0 + a.scale[i]) * y + a.bias[i];
            let lim = a.limit[i];
            if f.abs() > lim {
                clipped[i] = true;
                f.clamp(-lim, lim)
            } else {
                f
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(limit: f64, tau: f64, scale: f64, bias: f64) -> ActuatorSettings {
        ActuatorSettings {
            max_abs_u: vec![limit; 2],
            time_constant_s: vec![tau; 2],
            scale_factor: vec![scale; 2],
            bias: vec![bias; 2],
        }
    }

    /// Hand-computed: limit 2; commands 3 and -5 clip to 2 and -2, recorded in ticks 4 and 5;
    /// scale 0.1 and bias 0.5 on a command of 1 give 1.6.
    #[test]
    fn saturation_scale_and_bias_by_hand() {
        let mut a = Actuators::<2>::new(&settings(2.0, 0.0, 0.1, 0.5));
        let mut clipped = [false; 2];
        let c = SVector::<f64, 2>::new(1.0, 3.0);
        let f = a.period(&c).force(0.0, &mut clipped);
        assert_eq!((f[0], f[1]), (1.1 * 1.0 + 0.5, 2.0));
        assert_eq!(clipped, [false, true]);
        a.finish_period(4, &c, 1e-3, &clipped);
        let c = SVector::<f64, 2>::new(-5.0, 0.0);
        let mut clipped = [false; 2];
        let f = a.period(&c).force(0.0, &mut clipped);
        assert_eq!((f[0], f[1]), (-2.0, 0.5));
        a.finish_period(5, &c, 1e-3, &clipped);
        let r = a.saturation();
        assert_eq!(r.ticks, vec![1, 1]);
        assert_eq!(r.first_tick, vec![Some(5), Some(4)]);
        assert_eq!(r.any_ticks, 2);
    }

    /// Hand-computed: a unit step command through a lag of 10 ms from rest reaches
    /// 1 - exp(-t / 10 ms) at every instant, across period boundaries.
    #[test]
    fn lag_follows_the_exponential() {
        let (tau, dt) = (0.01, 0.001);
        let mut a = Actuators::<2>::new(&settings(f64::INFINITY, tau, 0.0, 0.0));
        let c = SVector::<f64, 2>::new(1.0, -2.0);
        for k in 0..30u64 {
            let mut clipped = [false; 2];
            for h in [0.0, 0.5 * dt, dt] {
                let f = a.period(&c).force(h, &mut clipped);
                let t = k as f64 * dt + h;
                let want = 1.0 - (-t / tau).exp();
                assert!((f[0] - want).abs() < 1e-14, "t {t}: {} vs {want}", f[0]);
                assert!((f[1] + 2.0 * want).abs() < 2e-14);
            }
            a.finish_period(k, &c, dt, &clipped);
        }
        assert_eq!(a.saturation().any_ticks, 0);
    }
}
