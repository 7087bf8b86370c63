//! Integrators of the mechanical state x = (q, qd), x' = (qd, f(t, x)), where the stage
//! callback f returns the joint accelerations (the plant's forward dynamics with a torque the
//! caller either holds over a control period or recomputes at every stage).
//!
//! - Classical fixed-step Runge-Kutta of order 4 (Hairer, Norsett, Wanner, Solving ODEs I,
//!   Table II.1.2).
//! - Dormand-Prince 5(4) (HNW I, Table II.5.2), an embedded pair with local extrapolation (the
//!   step is advanced with the 5th-order solution), FSAL within one call, and the step-size
//!   control of HNW I, II.4: err = sqrt(1/n sum((x5 - x4)_i / sc_i)^2) with
//!   sc_i = atol + rtol max(|x0_i|, |x1_i|) (Eq. 4.10-4.11), accepted if err <= 1,
//!   h_new = h min(fac_max, max(fac_min, fac err^(-1/5))) (Eq. 4.13), fac_max = 1 right after a
//!   rejection, and the starting step of II.4 ("Starting Step Size", steps a-f).

use crate::aba::PlantError;
use nalgebra::SVector;

/// Mechanical state: generalized coordinates and rates, the controller's state type (one
/// definition for the plant and the law it flies). A time derivative of a state is also held as
/// a `State` (q-part = qd, qd-part = qdd).
pub use controller::State;

/// x + h sum_j c_j k_j.
fn combine<const N: usize>(x: &State<N>, h: f64, terms: &[(f64, &State<N>)]) -> State<N> {
    let mut out = *x;
    for (c, k) in terms {
        if *c != 0.0 {
            out.q.axpy(h * c, &k.q, 1.0);
            out.qd.axpy(h * c, &k.qd, 1.0);
        }
    }
    out
}

/// The derivative (qd, f(t, x)) of the state.
fn deriv<const N: usize, F>(f: &mut F, t: f64, x: &State<N>) -> Result<State<N>, PlantError>
where
    F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
{
    Ok(State {
        q: x.qd,
        qd: f(t, x)?,
    })
}

fn check_step(h: f64) -> Result<(), PlantError> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(PlantError::InvalidStep { dt: h })
    }
}

fn finite<const N: usize>(x: State<N>) -> Result<State<N>, PlantError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(PlantError::Overflow)
    }
}

/// One classical RK4 step of size `h` from (t, x).
pub fn rk4_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    x: &State<N>,
    h: f64,
) -> Result<State<N>, PlantError>
where
    F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
{
    check_step(h)?;
    let k1 = deriv(f, t, x)?;
    let k2 = deriv(f, t + 0.5 * h, &combine(x, h, &[(0.5, &k1)]))?;
    let k3 = deriv(f, t + 0.5 * h, &combine(x, h, &[(0.5, &k2)]))?;
    let k4 = deriv(f, t + h, &combine(x, h, &[(1.0, &k3)]))?;
    finite(combine(
        x,
        h,
        &[
            (1.0 / 6.0, &k1),
            (1.0 / 3.0, &k2),
            (1.0 / 3.0, &k3),
            (1.0 / 6.0, &k4),
        ],
    ))
}

/// RK4 from t0 to t1 in `steps` equal steps.
pub fn rk4<const N: usize, F>(
    f: &mut F,
    t0: f64,
    x0: &State<N>,
    t1: f64,
    steps: usize,
) -> Result<State<N>, PlantError>
where
    F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
{
    if steps == 0 {
        return Err(PlantError::InvalidConfig("rk4 needs at least one step"));
    }
    let h = (t1 - t0) / steps as f64;
    check_step(h)?;
    let mut x = *x0;
    for k in 0..steps {
        x = rk4_step(f, t0 + k as f64 * h, &x, h)?;
    }
    Ok(x)
}

// Dormand-Prince 5(4) tableau (HNW I, Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights (also row 7 of A: FSAL).
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// b - b_hat (5th minus embedded 4th order weights).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// One Dormand-Prince step: the 5th-order solution, the local error estimate x5 - x4 and the
/// derivative at the new point (the next step's first stage).
#[derive(Clone, Copy, Debug)]
pub struct Dp5Step<const N: usize> {
    pub x: State<N>,
    pub err: State<N>,
    pub k_end: State<N>,
}

/// One Dormand-Prince 5(4) step of size `h` from (t, x), given k1 = x'(t).
pub fn dopri5_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    x: &State<N>,
    k1: &State<N>,
    h: f64,
) -> Result<Dp5Step<N>, PlantError>
where
    F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
{
    check_step(h)?;
    let k2 = deriv(f, t + C2 * h, &combine(x, h, &[(A21, k1)]))?;
    let k3 = deriv(f, t + C3 * h, &combine(x, h, &[(A31, k1), (A32, &k2)]))?;
    let k4 = deriv(
        f,
        t + C4 * h,
        &combine(x, h, &[(A41, k1), (A42, &k2), (A43, &k3)]),
    )?;
    let k5 = deriv(
        f,
        t + C5 * h,
        &combine(x, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
    )?;
    let k6 = deriv(
        f,
        t + h,
        &combine(
            x,
            h,
            &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
        ),
    )?;
    let x5 = finite(combine(
        x,
        h,
        &[(B1, k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
    ))?;
    let k7 = deriv(f, t + h, &x5)?;
    let err = combine(
        &State::zeros(),
        h,
        &[
            (E1, k1),
            (E3, &k3),
            (E4, &k4),
            (E5, &k5),
            (E6, &k6),
            (E7, &k7),
        ],
    );
    Ok(Dp5Step {
        x: x5,
        err,
        k_end: k7,
    })
}

/// Settings of the adaptive Dormand-Prince integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5Config {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (same value for q and qd components).
    pub atol: f64,
    /// Largest step, s.
    pub h_max: f64,
    /// Smallest step before giving up, s.
    pub h_min: f64,
    /// First step, s; 0 = the automatic starting step of HNW II.4.
    pub h_init: f64,
    /// Step budget (accepted + rejected) of one `integrate` call.
    pub max_steps: usize,
    /// Safety factor `fac` of Eq. 4.13.
    pub safety: f64,
    /// Smallest and largest step ratio per step.
    pub fac_min: f64,
    pub fac_max: f64,
}

impl Default for Dopri5Config {
    fn default() -> Self {
        Dopri5Config {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: f64::INFINITY,
            h_min: 1e-12,
            h_init: 0.0,
            max_steps: 100_000,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
        }
    }
}

impl Dopri5Config {
    pub fn validate(&self) -> Result<(), PlantError> {
        let bad = |c: bool, what| {
            if c {
                Err(PlantError::InvalidConfig(what))
            } else {
                Ok(())
            }
        };
        bad(
            !(self.rtol >= 0.0 && self.rtol.is_finite()),
            "rtol must be finite and >= 0",
        )?;
        bad(
            !(self.atol >= 0.0 && self.atol.is_finite()),
            "atol must be finite and >= 0",
        )?;
        bad(
            self.rtol == 0.0 && self.atol == 0.0,
            "rtol and atol cannot both be 0",
        )?;
        bad(
            self.h_max.is_nan() || self.h_max <= 0.0,
            "h_max must be > 0",
        )?;
        bad(
            !(self.h_min >= 0.0 && self.h_min < self.h_max),
            "h_min must be in [0, h_max)",
        )?;
        bad(
            !(self.h_init >= 0.0 && self.h_init.is_finite()),
            "h_init must be finite and >= 0",
        )?;
        bad(self.max_steps == 0, "max_steps must be > 0")?;
        bad(
            !(self.safety > 0.0 && self.safety <= 1.0),
            "safety must be in (0, 1]",
        )?;
        bad(
            !(self.fac_min > 0.0 && self.fac_min < 1.0 && self.fac_max > 1.0),
            "need 0 < fac_min < 1 < fac_max",
        )?;
        Ok(())
    }
}

/// Counters of an adaptive integrator, cumulative over its calls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IntegratorStats {
    pub accepted: usize,
    pub rejected: usize,
    /// Calls of the stage callback.
    pub evaluations: usize,
}

/// Adaptive Dormand-Prince 5(4). Keeps the proposed step between calls, so that a plant
/// advancing one control period per call does not restart the step-size search each period.
#[derive(Clone, Debug)]
pub struct Dopri5 {
    pub config: Dopri5Config,
    pub stats: IntegratorStats,
    h_next: f64,
}

impl Dopri5 {
    pub fn new(config: Dopri5Config) -> Result<Self, PlantError> {
        config.validate()?;
        Ok(Dopri5 {
            config,
            stats: IntegratorStats::default(),
            h_next: 0.0,
        })
    }

    /// Forget the remembered step (use after a discontinuity in the state).
    pub fn reset(&mut self) {
        self.h_next = 0.0;
    }

    /// The weighted RMS norm of `e` with scales atol + rtol max(|a|, |b|).
    fn norm<const N: usize>(&self, e: &State<N>, a: &State<N>, b: &State<N>) -> f64 {
        let (rtol, atol) = (self.config.rtol, self.config.atol);
        let mut sum = 0.0;
        let parts = [(&e.q, &a.q, &b.q), (&e.qd, &a.qd, &b.qd)];
        for (ev, av, bv) in parts {
            for i in 0..N {
                let sc = atol + rtol * av[i].abs().max(bv[i].abs());
                let r = ev[i] / sc;
                sum += r * r;
            }
        }
        (sum / (2 * N) as f64).sqrt()
    }

    /// HNW II.4 starting step (p = 4 for the error estimator's order, exponent 1/(p+1)).
    fn initial_step<const N: usize, F>(
        &mut self,
        f: &mut F,
        t0: f64,
        x0: &State<N>,
        k0: &State<N>,
    ) -> Result<f64, PlantError>
    where
        F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
    {
        let d0 = self.norm(x0, x0, x0);
        let d1 = self.norm(k0, x0, x0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let x1 = combine(x0, h0, &[(1.0, k0)]);
        let k1 = deriv(f, t0 + h0, &x1)?;
        self.stats.evaluations += 1;
        let dk = combine(&k1, -1.0, &[(1.0, k0)]);
        let d2 = self.norm(&dk, x0, x0) / h0;
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dmax).powf(1.0 / 5.0)
        };
        Ok((100.0 * h0).min(h1))
    }

    /// Integrate from (t0, x0) to t1 > t0; returns x(t1).
    pub fn integrate<const N: usize, F>(
        &mut self,
        f: &mut F,
        t0: f64,
        x0: &State<N>,
        t1: f64,
    ) -> Result<State<N>, PlantError>
    where
        F: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
    {
        check_step(t1 - t0)?;
        let cfg = self.config;
        let mut t = t0;
        let mut x = *x0;
        let mut k1 = deriv(f, t, &x)?;
        self.stats.evaluations += 1;
        let mut h = if cfg.h_init > 0.0 {
            cfg.h_init
        } else if self.h_next > 0.0 {
            self.h_next
        } else {
            self.initial_step(f, t, &x, &k1)?
        };
        h = h.min(cfg.h_max);
        let mut last_rejected = false;
        let mut steps = 0usize;
        loop {
            // Land exactly on t1; stretch the step by up to 1 % rather than leave a sliver.
            let remaining = t1 - t;
            let last = 1.01 * h >= remaining;
            let h_step = if last { remaining } else { h };
            if h_step < cfg.h_min && !last {
                return Err(PlantError::StepSizeTooSmall { t, h: h_step });
            }
            if steps >= cfg.max_steps {
                return Err(PlantError::TooManySteps { t, steps });
            }
            steps += 1;
            let st = dopri5_step(f, t, &x, &k1, h_step)?;
            self.stats.evaluations += 6;
            let err = self.norm(&st.err, &x, &st.x);
            if !err.is_finite() {
                return Err(PlantError::Overflow);
            }
            let mut fac = cfg.safety * err.max(1e-300).powf(-1.0 / 5.0);
            fac = fac.clamp(cfg.fac_min, cfg.fac_max);
            if err <= 1.0 {
                self.stats.accepted += 1;
                if last_rejected {
                    fac = fac.min(1.0);
                }
                last_rejected = false;
                let h_new = (h_step * fac).min(cfg.h_max);
                x = st.x;
                k1 = st.k_end;
                if last {
                    // Remember the step the controller wants, not a truncated last one.
                    self.h_next = if h_step < h { h_new.max(h) } else { h_new };
                    return Ok(x);
                }
                t += h_step;
                h = h_new;
            } else {
                self.stats.rejected += 1;
                last_rejected = true;
                h = h_step * fac.min(1.0);
                if h < cfg.h_min {
                    return Err(PlantError::StepSizeTooSmall { t, h });
                }
            }
        }
    }
}
