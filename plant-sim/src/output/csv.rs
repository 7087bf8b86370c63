//! `trajectory.csv`: one row per control period, SI units (m, rad, N, N m), shortest
//! round-trip numbers; written by `sms-sim run`, read back by `sms-sim compare`.

use super::joints::Joints;
use super::names::{mode_name, schedule_ticks, source_name, MARGIN_COLUMNS};
use crate::run::RunResult;
use crate::scenario::GainSchedule;
use controller::linalg::{CarePath, SolutionReport};
use controller::regulator::Health;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// A run's time histories, in SI units, indexed `[joint][sample]`. Built from a finished run or
/// read back from its `trajectory.csv`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
    /// Desired acceleration of the open-loop test (empty otherwise).
    pub qdd_des: Vec<Vec<f64>>,
    /// Acceleration error just before each update (end of the hold; open-loop test only).
    pub qdd_err_hold: Vec<Vec<f64>>,
    /// Target position of each joint.
    pub q_ref: Vec<f64>,
    /// The controllability and observability margins at each sample (empty series when a
    /// file has no such columns).
    pub margins: MarginSeries,
}

/// The columns [`MARGIN_COLUMNS`] of `trajectory.csv`, one entry per sample (`None`: an empty
/// field, nothing computed at that step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarginSeries {
    /// The controller's Gramian margin and weight margin (its health).
    pub controller_controllability: Vec<Option<f64>>,
    pub controller_observability: Vec<Option<f64>>,
    /// The simulation's PBH margins and numerical ranks.
    pub pbh_controllability: Vec<Option<f64>>,
    pub pbh_observability: Vec<Option<f64>>,
    pub pbh_rank_controllability: Vec<Option<f64>>,
    pub pbh_rank_observability: Vec<Option<f64>>,
}

impl MarginSeries {
    /// The series of a run's samples, in [`MARGIN_COLUMNS`] order.
    fn from_samples<const N: usize>(samples: &[crate::run::Sample<N>]) -> Self {
        let mut m = MarginSeries::default();
        for s in samples {
            for (col, v) in m.columns_mut().into_iter().zip(margin_values(s)) {
                col.push(v);
            }
        }
        m
    }

    /// One CSV row's fields of the columns `cols` ([`MARGIN_COLUMNS`] order): an empty field is
    /// `None`, anything else must be a number (`num` names the line and column when not).
    fn push_fields(
        &mut self,
        cols: &[usize],
        fields: &[&str],
        num: impl Fn(usize) -> Result<f64, String>,
    ) -> Result<(), String> {
        for (series, &c) in self.columns_mut().into_iter().zip(cols) {
            series.push(if fields[c].is_empty() {
                None
            } else {
                Some(num(c)?)
            });
        }
        Ok(())
    }

    /// The six series in [`MARGIN_COLUMNS`] order.
    fn columns_mut(&mut self) -> [&mut Vec<Option<f64>>; 6] {
        [
            &mut self.controller_controllability,
            &mut self.controller_observability,
            &mut self.pbh_controllability,
            &mut self.pbh_observability,
            &mut self.pbh_rank_controllability,
            &mut self.pbh_rank_observability,
        ]
    }
}

/// The values of [`MARGIN_COLUMNS`] of one sample.
fn margin_values<const N: usize>(s: &crate::run::Sample<N>) -> [Option<f64>; 6] {
    let ctrl = s.health.as_ref().and_then(|h| h.margins);
    let pbh = s.pbh.as_ref().and_then(|r| r.as_ref().ok());
    [
        ctrl.map(|m| m.controllability),
        ctrl.map(|m| m.observability),
        pbh.map(|p| p.controllability.margin()),
        pbh.map(|p| p.observability.margin()),
        pbh.map(|p| p.controllability.rank as f64),
        pbh.map(|p| p.observability.rank as f64),
    ]
}

/// Extra series of the open-loop test, computed by the caller that owns the plant.
#[derive(Clone, Debug, Default)]
pub struct OpenLoopSeries {
    /// `[joint][sample]`.
    pub qdd_des: Vec<Vec<f64>>,
    pub qdd_err_hold: Vec<Vec<f64>>,
}

impl Trajectory {
    pub fn from_run<const N: usize>(r: &RunResult<N>, open_loop: Option<OpenLoopSeries>) -> Self {
        let col = |f: &dyn Fn(&crate::run::Sample<N>) -> f64| -> Vec<f64> {
            r.samples.iter().map(f).collect()
        };
        let ol = open_loop.unwrap_or_default();
        Trajectory {
            t: col(&|s| s.t),
            q: (0..N).map(|i| col(&|s| s.q[i])).collect(),
            qd: (0..N).map(|i| col(&|s| s.qd[i])).collect(),
            u: (0..N).map(|i| col(&|s| s.u[i])).collect(),
            qdd: (0..N).map(|i| col(&|s| s.qdd[i])).collect(),
            qdd_des: ol.qdd_des,
            qdd_err_hold: ol.qdd_err_hold,
            q_ref: r.q_ref.iter().copied().collect(),
            margins: MarginSeries::from_samples(&r.samples),
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Read `trajectory.csv` (the target comes from the summary: `q_ref`).
    pub fn read_csv(path: &Path, joints: &Joints, q_ref: Vec<f64>) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| format!("{}: empty file", path.display()))?
            .split(',')
            .collect();
        let find = |name: &str| -> Result<usize, String> {
            header
                .iter()
                .position(|h| *h == name)
                .ok_or_else(|| format!("{}: no column '{name}'", path.display()))
        };
        let find_opt = |name: &str| header.iter().position(|h| *h == name);
        let t_col = find("t")?;
        let cols = |prefix: &str| -> Result<Vec<usize>, String> {
            joints
                .names
                .iter()
                .map(|n| find(&format!("{prefix}_{n}")))
                .collect()
        };
        let (qc, qdc, uc, qddc) = (cols("q")?, cols("qd")?, cols("u")?, cols("qdd")?);
        let opt_cols = |prefix: &str| -> Option<Vec<usize>> {
            joints
                .names
                .iter()
                .map(|n| find_opt(&format!("{prefix}_{n}")))
                .collect()
        };
        let (desc, errc) = (opt_cols("qdd_des"), opt_cols("qdd_err_hold"));
        // Files written before the margins have none of these columns.
        let marginc: Option<Vec<usize>> = MARGIN_COLUMNS.iter().map(|c| find_opt(c)).collect();
        let n = joints.len();
        let mut tr = Trajectory {
            q: vec![Vec::new(); n],
            qd: vec![Vec::new(); n],
            u: vec![Vec::new(); n],
            qdd: vec![Vec::new(); n],
            qdd_des: if desc.is_some() {
                vec![Vec::new(); n]
            } else {
                Vec::new()
            },
            qdd_err_hold: if errc.is_some() {
                vec![Vec::new(); n]
            } else {
                Vec::new()
            },
            q_ref,
            ..Default::default()
        };
        for (k, line) in lines.enumerate() {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != header.len() {
                return Err(format!(
                    "{}: line {}: {} fields, the header has {}",
                    path.display(),
                    k + 2,
                    fields.len(),
                    header.len()
                ));
            }
            let num = |c: usize| -> Result<f64, String> {
                fields[c].parse::<f64>().map_err(|_| {
                    format!(
                        "{}: line {}: column '{}' = '{}' is not a number",
                        path.display(),
                        k + 2,
                        header[c],
                        fields[c]
                    )
                })
            };
            tr.t.push(num(t_col)?);
            for j in 0..n {
                tr.q[j].push(num(qc[j])?);
                tr.qd[j].push(num(qdc[j])?);
                tr.u[j].push(num(uc[j])?);
                tr.qdd[j].push(num(qddc[j])?);
                if let Some(d) = &desc {
                    tr.qdd_des[j].push(num(d[j])?);
                }
                if let Some(e) = &errc {
                    tr.qdd_err_hold[j].push(num(e[j])?);
                }
            }
            if let Some(mc) = &marginc {
                tr.margins.push_fields(mc, &fields, num)?;
            }
        }
        Ok(tr)
    }
}

/// Column names of `trajectory.csv`.
pub fn csv_header(joints: &Joints, open_loop: bool) -> Vec<String> {
    let mut h = vec!["t".to_string()];
    let mut prefixes = vec!["q", "qd", "u", "qdd"];
    if open_loop {
        prefixes.extend(["qdd_des", "qdd_err_hold"]);
    }
    for p in prefixes {
        h.extend(joints.names.iter().map(|n| format!("{p}_{n}")));
    }
    h.extend(
        [
            "mode",
            "care_path",
            "care_fallback",
            "care_residual_plus",
            "care_residual_minus",
            "care_iterations_plus",
            "care_iterations_minus",
            "lyapunov_residual",
            "error",
            "gain_source",
            "gain_age_ticks",
            "gain_period_ticks",
            "gain_latency_ticks",
            "step_us",
        ]
        .map(String::from),
    );
    h.extend(MARGIN_COLUMNS.map(String::from));
    h
}

/// The regulator's health of one step; then the gain behind the command (its source and age,
/// empty for the safe command) and the schedule that solved it (P and L; 1 and 0 for the
/// per-tick law); all empty for the open-loop test.
fn health_fields(h: &Option<Health>, schedule: GainSchedule, out: &mut String) {
    regulator_fields(h, out);
    if let Some(h) = h {
        let (p, l) = schedule_ticks(schedule);
        let _ = write!(
            out,
            ",{},{},{p},{l}",
            h.source.map_or("", source_name),
            Opt(h.gain_age.map(|a| a.ticks))
        );
    } else {
        // The four gain columns, empty (one comma each: they follow the regulator's fields).
        out.push_str(",,,,");
    }
}

fn regulator_fields(h: &Option<Health>, out: &mut String) {
    match h {
        None => out.push_str("open_loop,,,,,,,,"),
        Some(h) => {
            let _ = write!(out, "{},", mode_name(h.mode));
            match &h.care {
                Some(c) => {
                    let path = match c.path {
                        CarePath::Warm => "warm",
                        CarePath::Cold => "cold",
                    };
                    // A solution the step did not compute leaves its two fields empty.
                    let residual = |r: Option<SolutionReport>| Opt(r.map(|r| Num(r.residual)));
                    let iterations = |r: Option<SolutionReport>| Opt(r.map(|r| r.iterations));
                    let _ = write!(
                        out,
                        "{path},{},{},{},{},{},",
                        u8::from(c.fallback.is_some()),
                        residual(c.stabilizing),
                        residual(c.antistabilizing),
                        iterations(c.stabilizing),
                        iterations(c.antistabilizing)
                    );
                }
                None => out.push_str(",,,,,,"),
            }
            let _ = write!(out, "{},", Opt(h.lyapunov_residual.map(Num)));
            if let Some(e) = &h.error {
                // One field: no commas or quotes inside.
                out.push_str(&format!("{e:?}").replace([',', '"'], ";"));
            }
        }
    }
}

/// An optional CSV field: empty when there is no value.
struct Opt<T>(Option<T>);

impl<T: std::fmt::Display> std::fmt::Display for Opt<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            Some(v) => v.fmt(f),
            None => Ok(()),
        }
    }
}

/// A number for the CSV: shortest round-trip text, in exponent form when very small or large.
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// Write `trajectory.csv`: one row per control period, SI units.
pub fn write_csv<const N: usize>(
    path: &Path,
    joints: &Joints,
    r: &RunResult<N>,
    tr: &Trajectory,
) -> std::io::Result<()> {
    let open_loop = !tr.qdd_des.is_empty();
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "{}", csv_header(joints, open_loop).join(","))?;
    let mut line = String::with_capacity(4096);
    for (k, s) in r.samples.iter().enumerate() {
        line.clear();
        let _ = write!(line, "{}", Num(s.t));
        for v in [&s.q, &s.qd, &s.u, &s.qdd] {
            for x in v.iter() {
                let _ = write!(line, ",{}", Num(*x));
            }
        }
        if open_loop {
            for series in [&tr.qdd_des, &tr.qdd_err_hold] {
                for col in series.iter() {
                    let _ = write!(line, ",{}", Num(col[k]));
                }
            }
        }
        line.push(',');
        health_fields(&s.health, r.gain_schedule, &mut line);
        let _ = write!(line, ",{}", Num(s.step_us));
        for v in margin_values(s) {
            let _ = write!(line, ",{}", Opt(v.map(Num)));
        }
        writeln!(w, "{line}")?;
    }
    w.flush()
}
