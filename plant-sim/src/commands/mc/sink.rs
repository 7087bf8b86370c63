//! A campaign run's sink: folds every sample into the run's summary as it comes (group errors
//! and peaks, the controller's modes, the envelope grid), stops the run when it leaves a bound
//! of `[criteria]`, and streams the decimated trajectory to disk. Its memory is fixed before
//! the run starts: a few numbers per group, the envelope's grid, one buffered writer.

use crate::output::campaign::run_files::{Envelope, ModeCounts};
use crate::output::joints::Group;
use crate::output::summary::JointMap;
use crate::run::{Sample, SampleSink};
use crate::scenario::Criteria;
use controller::regulator::{GainSource, Mode, StepError};
use nalgebra::SVector;
use std::io::Write;

/// Largest number of envelope samples per group (the grid is coarsened to fit).
pub const ENVELOPE_POINTS: u64 = 200;

/// The streamed decimated trajectory: every `every` ticks one CSV row.
pub struct TrajectoryWriter {
    pub out: std::io::BufWriter<std::fs::File>,
    pub every: u64,
}

/// What the sink has folded so far.
pub struct CampaignSink<'a, const N: usize> {
    groups: &'a [Group],
    q_ref: SVector<f64, N>,
    criteria: Option<&'a Criteria>,
    envelope_every: u64,
    tick: u64,
    pub max_abs_u: Vec<f64>,
    pub max_sensor_error: Vec<f64>,
    pub modes: ModeCounts,
    pub min_margin: Option<f64>,
    pub max_base_speed: f64,
    pub max_base_angular_rate: f64,
    pub envelope: Vec<Vec<f64>>,
    trajectory: Option<TrajectoryWriter>,
}

impl<'a, const N: usize> CampaignSink<'a, N> {
    pub fn new(
        groups: &'a [Group],
        q_ref: SVector<f64, N>,
        criteria: Option<&'a Criteria>,
        steps: u64,
        trajectory: Option<TrajectoryWriter>,
    ) -> Self {
        let envelope_every = steps.div_ceil(ENVELOPE_POINTS).max(1);
        let points = (steps / envelope_every + 1) as usize;
        CampaignSink {
            groups,
            q_ref,
            criteria,
            envelope_every,
            tick: 0,
            max_abs_u: vec![0.0; groups.len()],
            max_sensor_error: vec![0.0; groups.len()],
            modes: ModeCounts::default(),
            min_margin: None,
            max_base_speed: 0.0,
            max_base_angular_rate: 0.0,
            envelope: vec![Vec::with_capacity(points); groups.len()],
            trajectory,
        }
    }

    /// The envelope (its grid spacing is `every_ticks` control periods of `dt`).
    pub fn envelope(&self, dt: f64) -> Envelope {
        Envelope {
            dt: dt * self.envelope_every as f64,
            groups: JointMap(
                self.groups
                    .iter()
                    .zip(&self.envelope)
                    .map(|(g, e)| (g.key.to_string(), e.clone()))
                    .collect(),
            ),
        }
    }

    /// Flush the trajectory file (if any).
    pub fn finish(&mut self) -> std::io::Result<()> {
        match &mut self.trajectory {
            Some(w) => w.out.flush(),
            None => Ok(()),
        }
    }

    fn group_max(&self, g: &Group, f: impl Fn(usize) -> f64) -> f64 {
        g.indices.iter().fold(0.0f64, |m, &i| m.max(f(i).abs()))
    }

    fn health(&mut self, s: &Sample<N>) {
        let Some(h) = &s.health else { return };
        let m = &mut self.modes;
        match h.mode {
            Mode::FiniteTime => m.finite_time += 1,
            Mode::StationKeeping => m.station_keeping += 1,
            Mode::InfiniteHorizon => m.infinite_horizon += 1,
            Mode::Lqr => m.lqr += 1,
            Mode::Safe => m.safe += 1,
        }
        match h.source {
            Some(GainSource::Fresh) => m.fresh += 1,
            Some(GainSource::Held { .. }) => m.held += 1,
            Some(GainSource::Fallback) => m.fallback += 1,
            None => {}
        }
        if let Some(e) = &h.error {
            if matches!(e, StepError::Solver(_) | StepError::Dynamics(_)) {
                m.solver_failures += 1;
            }
            if m.first_error.is_none() {
                m.first_error = Some(format!("t = {:.3} s: {e:?}", s.t));
            }
        }
        if let Some(mg) = h.margins {
            let c = mg.controllability;
            self.min_margin = Some(self.min_margin.map_or(c, |v| v.min(c)));
        }
    }

    /// The run-time bounds of `[criteria]` at this sample's true state.
    fn bounds(&self, s: &Sample<N>, errors: &[f64]) -> Result<(), String> {
        let Some(c) = self.criteria else {
            return Ok(());
        };
        for (key, limit) in &c.max_error {
            if let Some(k) = self.groups.iter().position(|g| g.key == *key) {
                if !within(errors[k], *limit) {
                    return Err(format!(
                        "left the bound criteria.max_error.{key} = {limit:e}: |q - q_ref| = {:e}",
                        errors[k]
                    ));
                }
            }
        }
        let speed = base_norm(&s.qd, 0);
        let rate = base_norm(&s.qd, 3);
        if let Some(l) = c.max_base_speed.filter(|l| !within(speed, *l)) {
            return Err(format!(
                "left the bound criteria.max_base_rate.linear = {l:e} m/s: {speed:e} m/s"
            ));
        }
        if let Some(l) = c.max_base_angular_rate.filter(|l| !within(rate, *l)) {
            return Err(format!(
                "left the bound criteria.max_base_rate.angular = {l:e} rad/s: {rate:e} rad/s"
            ));
        }
        Ok(())
    }

    fn write_row(&mut self, s: &Sample<N>) -> Result<(), String> {
        let Some(w) = &mut self.trajectory else {
            return Ok(());
        };
        if !self.tick.is_multiple_of(w.every) {
            return Ok(());
        }
        let mut line = format!("{}", s.t);
        let mut push = |v: &SVector<f64, N>| {
            for x in v.iter() {
                line.push(',');
                line.push_str(&x.to_string());
            }
        };
        push(&s.q);
        push(&s.qd);
        push(&s.u);
        if let Some(m) = &s.measured {
            push(&m.q);
            push(&m.qd);
        }
        if let Some(c) = &s.command {
            push(c);
        }
        writeln!(w.out, "{line}").map_err(|e| format!("trajectory.csv: {e}"))
    }
}

/// `value <= limit`, false for NaN (a non-finite value leaves every bound).
pub fn within(value: f64, limit: f64) -> bool {
    value <= limit
}

/// |qd| of the three base coordinates from `at` (0: position, 3: attitude).
fn base_norm<const N: usize>(qd: &SVector<f64, N>, at: usize) -> f64 {
    if N < at + 3 {
        return 0.0;
    }
    (qd[at] * qd[at] + qd[at + 1] * qd[at + 1] + qd[at + 2] * qd[at + 2]).sqrt()
}

impl<const N: usize> SampleSink<N> for CampaignSink<'_, N> {
    fn record(&mut self, s: Sample<N>) -> Result<(), String> {
        let errors: Vec<f64> = self
            .groups
            .iter()
            .map(|g| self.group_max(g, |i| s.q[i] - self.q_ref[i]))
            .collect();
        for (k, g) in self.groups.iter().enumerate() {
            self.max_abs_u[k] = self.max_abs_u[k].max(self.group_max(g, |i| s.u[i]));
            if let Some(m) = &s.measured {
                let e = self.group_max(g, |i| m.q[i] - s.q[i]);
                self.max_sensor_error[k] = self.max_sensor_error[k].max(e);
            }
        }
        if self.tick.is_multiple_of(self.envelope_every) {
            for (env, e) in self.envelope.iter_mut().zip(&errors) {
                env.push(*e);
            }
        }
        self.max_base_speed = self.max_base_speed.max(base_norm(&s.qd, 0));
        self.max_base_angular_rate = self.max_base_angular_rate.max(base_norm(&s.qd, 3));
        self.health(&s);
        self.write_row(&s)?;
        self.tick += 1;
        self.bounds(&s, &errors)
    }
}
