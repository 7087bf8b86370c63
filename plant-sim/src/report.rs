//! What a run leaves behind and what a person reads: `trajectory.csv`, `summary.json`, the
//! final-error table beside the paper's (terminal text and markdown), and the reading of a
//! finished run's directory back for `sms-sim compare`.
//!
//! Conventions: the CSV and the JSON are in SI units (m, rad, N, N m); the tables print base
//! position in m and every revolute coordinate in deg, as the paper's Tables B.4 to B.6 do. The
//! final error of coordinate i is `q_i(t_end) - q_ref_i`.

use crate::paper::PaperTable;
use crate::run::RunResult;
use crate::scenario::{LawChoice, Scenario};
use controller::linalg::CarePath;
use controller::regulator::{Health, Mode};
use controller::{JointKind, Model};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Names and kinds of the generalized coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Joints {
    pub names: Vec<String>,
    pub revolute: Vec<bool>,
}

impl Joints {
    pub fn from_model<const N: usize>(m: &Model<N>) -> Self {
        Joints {
            names: m.joints.iter().map(|j| j.name.to_string()).collect(),
            revolute: m
                .joints
                .iter()
                .map(|j| j.kind == JointKind::Revolute)
                .collect(),
        }
    }
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// SI unit of coordinate i: "m" or "rad".
    pub fn si_unit(&self, i: usize) -> &'static str {
        if self.revolute[i] {
            "rad"
        } else {
            "m"
        }
    }
    /// Unit the tables and figures show: "m" or "deg".
    pub fn shown_unit(&self, i: usize) -> &'static str {
        if self.revolute[i] {
            "deg"
        } else {
            "m"
        }
    }
    /// An SI value of coordinate i (or of its rate, its acceleration) in the shown unit.
    pub fn shown(&self, i: usize, v: f64) -> f64 {
        if self.revolute[i] {
            v.to_degrees()
        } else {
            v
        }
    }
    /// Whether these are the paper's 20 coordinates in the paper's order (so its tables apply).
    pub fn is_paper_robot(&self) -> bool {
        let names: Vec<&str> = controller::models::SMS20
            .joints
            .iter()
            .map(|j| j.name)
            .collect();
        self.names
            .iter()
            .map(String::as_str)
            .eq(names.iter().copied())
    }
}

/// A set of coordinates shown together (one panel of a figure, one block of a table).
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// "base position", "base attitude", "right arm", "left arm", ...
    pub title: &'static str,
    /// File-name friendly key: "base_position", ...
    pub key: &'static str,
    pub indices: Vec<usize>,
}

/// The paper's joint groups, by name: `base_p*` base position, `base_r*` base attitude, `r_*`
/// right arm, `l_*` left arm; any other coordinate goes to "other joints". Empty groups dropped.
pub fn groups(j: &Joints) -> Vec<Group> {
    type Rule = (&'static str, &'static str, fn(&str, bool) -> bool);
    let kinds: [Rule; 5] = [
        ("base position", "base_position", |n, rev| {
            n.starts_with("base") && !rev
        }),
        ("base attitude", "base_attitude", |n, rev| {
            n.starts_with("base") && rev
        }),
        ("right arm", "right_arm", |n, _| n.starts_with("r_")),
        ("left arm", "left_arm", |n, _| n.starts_with("l_")),
        ("other joints", "other", |_, _| true),
    ];
    let mut out: Vec<Group> = kinds
        .iter()
        .map(|(t, k, _)| Group {
            title: t,
            key: k,
            indices: Vec::new(),
        })
        .collect();
    for (i, name) in j.names.iter().enumerate() {
        let g = kinds
            .iter()
            .position(|(_, _, f)| f(name, j.revolute[i]))
            .unwrap_or(kinds.len() - 1);
        out[g].indices.push(i);
    }
    out.retain(|g| !g.indices.is_empty());
    out
}

/// A per-joint map that keeps the joints' order in JSON.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointMap<T>(pub Vec<(String, T)>);

impl<T> JointMap<T> {
    pub fn get(&self, name: &str) -> Option<&T> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

impl<T: Serialize> Serialize for JointMap<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for JointMap<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = JointMap<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map from joint name to value")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<String, T>()? {
                    v.push((k, x));
                }
                Ok(JointMap(v))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

/// Wall time of the control computation per step, us.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepTimes {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub mean: f64,
}

/// Counts and worst figures of the controller's health over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HealthSummary {
    /// Steps that reported health (every step of a regulator; none for open-loop FL).
    pub steps: usize,
    /// Steps whose Riccati solve took the cold path (sign function).
    pub cold_steps: usize,
    /// Steps where the warm path was tried and abandoned for the cold one.
    pub fallbacks: usize,
    /// Steps that output the safe command (the step failed).
    pub safe_steps: usize,
    /// Largest relative CARE residual (stabilizing or anti-stabilizing).
    pub max_care_residual: f64,
    /// Largest relative residual of the finite-time Lyapunov equation.
    pub max_lyapunov_residual: f64,
    /// Most Newton / chord iterations of one CARE solution.
    pub max_care_iterations: usize,
    /// First step error, with its time.
    pub first_error: Option<String>,
}

/// The open-loop feedback-linearisation check (section 5.1): plant acceleration against the
/// desired one, SI units.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopSummary {
    /// Peak |qdd_des| of each coordinate.
    pub peak_abs_qdd_des: JointMap<f64>,
    /// Largest |qdd - qdd_des| at the control instants (where the torque is fresh).
    pub max_abs_error_at_update: JointMap<f64>,
    /// Largest |qdd - qdd_des| just before each update (end of the hold, where the held torque
    /// is oldest); equals the previous one when the torque is recomputed at every stage.
    pub max_abs_error_end_of_hold: JointMap<f64>,
    /// max over joints of max |error| (end of hold) / max over joints of peak |qdd_des|.
    pub relative_error: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario's name.
    pub scenario: String,
    pub scenario_file: String,
    pub law: String,
    pub paper_table: Option<String>,
    pub duration: f64,
    pub control_rate_hz: f64,
    pub steps_planned: usize,
    pub steps_run: usize,
    /// Time of the final state.
    pub t_end: f64,
    pub completed: bool,
    pub failure: Option<String>,
    pub joints: Vec<String>,
    /// SI unit of each coordinate ("m" or "rad"); rates per s, forces N or N m.
    pub units: JointMap<String>,
    pub target: JointMap<f64>,
    /// q(t_end) - q_ref, m or rad.
    pub final_error: JointMap<f64>,
    /// qd(t_end), m/s or rad/s.
    pub final_rate: JointMap<f64>,
    /// Largest |u| over the run, N or N m.
    pub max_abs_u: JointMap<f64>,
    pub step_time_us: StepTimes,
    pub health: HealthSummary,
    pub open_loop: Option<OpenLoopSummary>,
}

impl Summary {
    /// The joint names and kinds this summary describes.
    pub fn joints(&self) -> Joints {
        Joints {
            names: self.joints.clone(),
            revolute: self
                .joints
                .iter()
                .map(|n| self.units.get(n).map(|u| u == "rad").unwrap_or(false))
                .collect(),
        }
    }
    /// Final errors in the joints' order, SI.
    pub fn final_errors(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|n| self.final_error.get(n).copied().unwrap_or(f64::NAN))
            .collect()
    }
}

/// Name of a law as written in scenario files.
pub fn law_name(l: LawChoice) -> &'static str {
    match l {
        LawChoice::FiniteTimeSdre => "finite_time_sdre",
        LawChoice::InfiniteSdre => "infinite_sdre",
        LawChoice::Lqr => "lqr",
        LawChoice::OpenLoopFl => "open_loop_fl",
    }
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::FiniteTime => "finite_time",
        Mode::StationKeeping => "station_keeping",
        Mode::InfiniteHorizon => "infinite_horizon",
        Mode::Lqr => "lqr",
        Mode::Safe => "safe",
    }
}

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
        let desc: Option<Vec<usize>> = joints
            .names
            .iter()
            .map(|n| find_opt(&format!("qdd_des_{n}")))
            .collect();
        let errc: Option<Vec<usize>> = joints
            .names
            .iter()
            .map(|n| find_opt(&format!("qdd_err_hold_{n}")))
            .collect();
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
            "step_us",
        ]
        .map(String::from),
    );
    h
}

fn health_fields(h: &Option<Health>, out: &mut String) {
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
                    let _ = write!(
                        out,
                        "{path},{},{},{},{},{},",
                        u8::from(c.fallback.is_some()),
                        Num(c.stabilizing.map_or(f64::NAN, |s| s.residual)),
                        Num(c.antistabilizing.map_or(f64::NAN, |s| s.residual)),
                        c.stabilizing.map_or(0, |s| s.iterations),
                        c.antistabilizing.map_or(0, |s| s.iterations)
                    );
                }
                None => out.push_str(",,,,,,"),
            }
            let _ = write!(out, "{},", Num(h.lyapunov_residual.unwrap_or(0.0)));
            if let Some(e) = &h.error {
                // One field: no commas or quotes inside.
                out.push_str(&format!("{e:?}").replace([',', '"'], ";"));
            }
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
        health_fields(&s.health, &mut line);
        let _ = write!(line, ",{}", Num(s.step_us));
        writeln!(w, "{line}")?;
    }
    w.flush()
}

/// Nearest-rank percentile of sorted data.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn per_joint<T>(joints: &Joints, f: impl Fn(usize) -> T) -> JointMap<T> {
    JointMap(
        joints
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), f(i)))
            .collect(),
    )
}

/// The summary of a finished (or stopped) run.
pub fn summarize<const N: usize>(
    s: &Scenario,
    file: &Path,
    joints: &Joints,
    r: &RunResult<N>,
    tr: &Trajectory,
) -> Summary {
    let dt = 1.0 / s.control_rate_hz;
    let steps_planned = (s.duration * s.control_rate_hz).round() as usize;
    let steps_run = r.samples.len();
    // The final state is at the end of the last completed period (the start of the failed one
    // when the run stopped early).
    let completed = r.failure.is_none() && steps_run == steps_planned;
    let t_end = if completed {
        steps_planned as f64 * dt
    } else {
        r.samples.last().map(|x| x.t).unwrap_or(0.0)
    };

    let mut times: Vec<f64> = r.samples.iter().map(|x| x.step_us).collect();
    times.sort_by(f64::total_cmp);
    let step_time_us = StepTimes {
        p50: percentile(&times, 50.0),
        p99: percentile(&times, 99.0),
        max: times.last().copied().unwrap_or(f64::NAN),
        mean: if times.is_empty() {
            f64::NAN
        } else {
            times.iter().sum::<f64>() / times.len() as f64
        },
    };

    let mut health = HealthSummary::default();
    for x in &r.samples {
        let Some(h) = &x.health else { continue };
        health.steps += 1;
        if h.mode == Mode::Safe {
            health.safe_steps += 1;
        }
        if let Some(c) = &h.care {
            health.cold_steps += usize::from(c.path == CarePath::Cold);
            health.fallbacks += usize::from(c.fallback.is_some());
            health.max_care_residual = health.max_care_residual.max(c.max_residual());
            health.max_care_iterations = health
                .max_care_iterations
                .max(c.stabilizing.map_or(0, |s| s.iterations))
                .max(c.antistabilizing.map_or(0, |s| s.iterations));
        }
        if let Some(r) = h.lyapunov_residual.filter(|r| r.is_finite()) {
            health.max_lyapunov_residual = health.max_lyapunov_residual.max(r);
        }
        if health.first_error.is_none() {
            if let Some(e) = &h.error {
                health.first_error = Some(format!("t = {:.3} s: {e:?}", x.t));
            }
        }
    }

    let open_loop = (!tr.qdd_des.is_empty()).then(|| {
        let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let peak = per_joint(joints, |i| max_abs(&tr.qdd_des[i]));
        let at_update = per_joint(joints, |i| {
            tr.qdd[i]
                .iter()
                .zip(&tr.qdd_des[i])
                .fold(0.0f64, |m, (a, d)| m.max((a - d).abs()))
        });
        let hold = per_joint(joints, |i| max_abs(&tr.qdd_err_hold[i]));
        let peak_all = peak.0.iter().fold(0.0f64, |m, (_, v)| m.max(*v));
        let err_all = hold
            .0
            .iter()
            .chain(&at_update.0)
            .fold(0.0f64, |m, (_, v)| m.max(*v));
        OpenLoopSummary {
            peak_abs_qdd_des: peak,
            max_abs_error_at_update: at_update,
            max_abs_error_end_of_hold: hold,
            relative_error: if peak_all > 0.0 {
                err_all / peak_all
            } else {
                f64::NAN
            },
        }
    });

    Summary {
        scenario: s.name.clone(),
        scenario_file: file.display().to_string(),
        law: law_name(s.law).to_string(),
        paper_table: s.paper_table.clone(),
        duration: s.duration,
        control_rate_hz: s.control_rate_hz,
        steps_planned,
        steps_run,
        t_end,
        completed,
        failure: r.failure.clone(),
        joints: joints.names.clone(),
        units: per_joint(joints, |i| joints.si_unit(i).to_string()),
        target: per_joint(joints, |i| r.q_ref[i]),
        final_error: per_joint(joints, |i| r.final_q[i] - r.q_ref[i]),
        final_rate: per_joint(joints, |i| r.final_qd[i]),
        max_abs_u: per_joint(joints, |i| {
            r.samples.iter().fold(0.0f64, |m, x| m.max(x.u[i].abs()))
        }),
        step_time_us,
        health,
        open_loop,
    }
}

/// One column of a final-error table.
#[derive(Clone, Debug)]
pub struct Column {
    pub header: String,
    /// SI values, one per joint (NaN: not available).
    pub values: Vec<f64>,
}

impl Column {
    pub fn paper(t: &PaperTable, n: usize) -> Column {
        Column {
            header: format!("paper {}", t.id),
            values: (0..n)
                .map(|i| if i < 20 { t.si(i) } else { f64::NAN })
                .collect(),
        }
    }
}

/// A final-error table: joints down, runs (and published tables) across.
#[derive(Clone, Debug)]
pub struct ErrorTable {
    pub title: String,
    pub joints: Joints,
    pub columns: Vec<Column>,
    /// Lines printed under the table.
    pub notes: Vec<String>,
}

fn cell(v: f64) -> String {
    if v.is_nan() {
        "-".to_string()
    } else {
        format!("{v:+.4}")
    }
}

impl ErrorTable {
    /// Rows of cells: joint, unit, one per column; group rows carry the group maxima.
    fn rows(&self) -> (Vec<Vec<String>>, Vec<Vec<String>>) {
        let j = &self.joints;
        let mut joint_rows = Vec::new();
        for i in 0..j.len() {
            let mut row = vec![j.names[i].clone(), j.shown_unit(i).to_string()];
            row.extend(self.columns.iter().map(|c| cell(j.shown(i, c.values[i]))));
            joint_rows.push(row);
        }
        let mut group_rows = Vec::new();
        for g in groups(j) {
            let unit = j.shown_unit(g.indices[0]);
            let mut row = vec![format!("max |error| {}", g.title), unit.to_string()];
            for c in &self.columns {
                let m = g
                    .indices
                    .iter()
                    .map(|&i| j.shown(i, c.values[i]).abs())
                    .fold(f64::NAN, f64::max);
                row.push(if m.is_nan() {
                    "-".into()
                } else {
                    format!("{m:.4}")
                });
            }
            group_rows.push(row);
        }
        (joint_rows, group_rows)
    }

    fn headers(&self) -> Vec<String> {
        let mut h = vec!["joint".to_string(), "unit".to_string()];
        h.extend(self.columns.iter().map(|c| c.header.clone()));
        h
    }

    /// Plain text for the terminal.
    pub fn text(&self) -> String {
        let headers = self.headers();
        let (rows, group_rows) = self.rows();
        let mut width: Vec<usize> = headers.iter().map(|h| h.len()).collect();
        for r in rows.iter().chain(&group_rows) {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.len());
            }
        }
        let line = |cells: &[String]| -> String {
            let mut s = String::new();
            for (k, (c, w)) in cells.iter().zip(&width).enumerate() {
                if k < 2 {
                    let _ = write!(s, "{c:<w$}  ");
                } else {
                    let _ = write!(s, "{c:>w$}  ");
                }
            }
            s.trim_end().to_string() + "\n"
        };
        let rule =
            "-".repeat(width.iter().sum::<usize>() + 2 * width.len().saturating_sub(1)) + "\n";
        let mut out = format!("{}\n", self.title);
        out += &line(&headers);
        out += &rule;
        let gs = groups(&self.joints);
        for g in &gs {
            for &i in &g.indices {
                out += &line(&rows[i]);
            }
        }
        out += &rule;
        for r in &group_rows {
            out += &line(r);
        }
        for n in &self.notes {
            out += n;
            out.push('\n');
        }
        out
    }

    /// GitHub markdown.
    pub fn markdown(&self) -> String {
        let headers = self.headers();
        let (rows, group_rows) = self.rows();
        let row = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut out = row(&headers);
        let mut align = vec!["---".to_string(), "---".to_string()];
        align.extend(self.columns.iter().map(|_| "---:".to_string()));
        out += &row(&align);
        for g in groups(&self.joints) {
            for &i in &g.indices {
                out += &row(&rows[i]);
            }
        }
        for r in &group_rows {
            let mut r = r.clone();
            r[0] = format!("**{}**", r[0].replace('|', "\\|"));
            out += &row(&r);
        }
        out
    }
}

/// The final-error table of one run, beside the paper's table when the scenario names one.
pub fn run_table(summary: &Summary) -> ErrorTable {
    let joints = summary.joints();
    let n = joints.len();
    let mut columns = vec![Column {
        header: "this run".into(),
        values: summary.final_errors(),
    }];
    let mut notes = Vec::new();
    if let Some(id) = &summary.paper_table {
        match crate::paper::table(id) {
            Some(t) if joints.is_paper_robot() => {
                columns.push(Column::paper(t, n));
                notes.push(format!("paper Table {}: {}", t.id, t.title));
            }
            Some(t) => notes.push(format!(
                "paper Table {} not shown: this model's coordinates are not the paper's",
                t.id
            )),
            None => notes.push(format!("paper table '{id}' is not one of B.4, B.5, B.6")),
        }
    }
    ErrorTable {
        title: table_title(summary),
        joints,
        columns,
        notes,
    }
}

fn table_title(s: &Summary) -> String {
    let state = if s.completed {
        String::new()
    } else {
        " (run stopped early)".to_string()
    };
    format!(
        "Final error q(t) - q_ref at t = {:.3} s{state}: {}",
        s.t_end, s.scenario
    )
}

/// The final errors of two runs side by side, each beside its paper table when it names one.
pub fn compare_table(a: (&str, &Summary), b: (&str, &Summary)) -> Result<ErrorTable, String> {
    let joints = a.1.joints();
    if b.1.joints != a.1.joints {
        return Err(format!(
            "the runs '{}' and '{}' have different joints",
            a.0, b.0
        ));
    }
    let n = joints.len();
    let mut columns = vec![
        Column {
            header: a.0.to_string(),
            values: a.1.final_errors(),
        },
        Column {
            header: b.0.to_string(),
            values: b.1.final_errors(),
        },
    ];
    let mut notes = vec![
        format!("{}: {}", a.0, a.1.scenario),
        format!("{}: {}", b.0, b.1.scenario),
    ];
    if joints.is_paper_robot() {
        let mut seen = Vec::new();
        for s in [a.1, b.1] {
            if let Some(t) = s.paper_table.as_deref().and_then(crate::paper::table) {
                if !seen.contains(&t.id) {
                    seen.push(t.id);
                    columns.push(Column::paper(t, n));
                    notes.push(format!("paper Table {}: {}", t.id, t.title));
                }
            }
        }
    }
    let title = if a.1.t_end == b.1.t_end {
        format!("Final error q(t) - q_ref at t = {:.3} s", a.1.t_end)
    } else {
        format!(
            "Final error q(t) - q_ref at t = {:.3} s ({}) / {:.3} s ({})",
            a.1.t_end, a.0, b.1.t_end, b.0
        )
    };
    Ok(ErrorTable {
        title,
        joints,
        columns,
        notes,
    })
}

/// One line about the controller's health and timing, for the terminal.
pub fn health_line(s: &Summary) -> String {
    let h = &s.health;
    let t = &s.step_time_us;
    let mut out = format!(
        "control step: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        t.p50, t.p99, t.max
    );
    if h.steps > 0 {
        let _ = write!(
            out,
            "\nhealth: {} steps, {} cold, {} fallbacks, {} safe; max CARE residual {:.1e}, max Lyapunov residual {:.1e}",
            h.steps, h.cold_steps, h.fallbacks, h.safe_steps, h.max_care_residual, h.max_lyapunov_residual
        );
    }
    if let Some(e) = &h.first_error {
        let _ = write!(out, "\nfirst step error: {e}");
    }
    if let Some(o) = &s.open_loop {
        let _ = write!(
            out,
            "\nopen loop: acceleration error {:.3} % of the peak desired acceleration",
            100.0 * o.relative_error
        );
    }
    out
}

/// `report.md` of a run: a heading, one line on the run, the final-error table.
pub fn run_markdown(s: &Summary, table: &ErrorTable) -> String {
    let mut out = format!("### {}\n\n", s.scenario);
    let status = match (&s.failure, s.health.safe_steps) {
        (Some(f), _) => format!("stopped early: {f}"),
        (None, 0) => format!("completed, t = {:.3} s", s.t_end),
        (None, k) => format!("completed with {k} safe-command steps"),
    };
    let _ = write!(out, "`{}`, law `{}`, {status}", s.scenario_file, s.law);
    let t = &s.step_time_us;
    let _ = write!(
        out,
        "; control step p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        t.p50, t.p99, t.max
    );
    let h = &s.health;
    if h.steps > 0 {
        let _ = write!(
            out,
            "; CARE: cold steps {}, fallbacks {}, max residual {:.1e}",
            h.cold_steps, h.fallbacks, h.max_care_residual
        );
    }
    if let Some(o) = &s.open_loop {
        let _ = write!(
            out,
            "; acceleration error (end of hold) {:.2} % of the peak desired acceleration",
            100.0 * o.relative_error
        );
    }
    let _ = write!(
        out,
        ".\n\nFinal error q(t) - q_ref at t = {:.3} s:\n\n",
        s.t_end
    );
    out += &table.markdown();
    for n in &table.notes {
        let _ = write!(out, "\n{n}\n");
    }
    out
}

/// Read `summary.json` of a run directory.
pub fn read_summary(dir: &Path) -> Result<Summary, String> {
    let p = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&p).map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

/// Write a file through a temporary name in the same directory, so no half-written file is left
/// under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_of_the_paper_robot() {
        let j = Joints::from_model(&controller::models::SMS20);
        let g = groups(&j);
        let sizes: Vec<(&str, usize)> = g.iter().map(|g| (g.key, g.indices.len())).collect();
        assert_eq!(
            sizes,
            vec![
                ("base_position", 3),
                ("base_attitude", 3),
                ("right_arm", 7),
                ("left_arm", 7)
            ]
        );
        assert!(j.is_paper_robot());
    }

    #[test]
    fn joint_map_keeps_order() {
        let m = JointMap(vec![("z".to_string(), 1.0), ("a".to_string(), 2.0)]);
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"z":1.0,"a":2.0}"#);
        let back: JointMap<f64> = serde_json::from_str(&s).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn toml_messages_become_one_line() {
        let m = "f.toml: TOML parse error at line 20, column 1\n   |\n20 | t_final = 10.0\n   | ^^^^^^^\nunknown field `t_final`\n";
        assert_eq!(
            one_line(m),
            "f.toml: TOML parse error at line 20, column 1: unknown field `t_final`"
        );
        assert_eq!(one_line("a: b"), "a: b");
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 50.0);
        assert_eq!(percentile(&v, 99.0), 99.0);
        assert_eq!(percentile(&v[..1], 99.0), 1.0);
    }
}

/// Why a command did not finish: bad input (nothing written, exit status 2) or a failure after
/// the run started (what was computed is written, exit status 1).
#[derive(Clone, Debug, PartialEq)]
pub enum CmdError {
    Input(String),
    Failed(String),
}

impl CmdError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CmdError::Input(_) => 2,
            CmdError::Failed(_) => 1,
        }
    }
    pub fn message(&self) -> &str {
        match self {
            CmdError::Input(m) | CmdError::Failed(m) => m,
        }
    }
}

/// A multi-line parser message (TOML's caret diagram) as one line: the diagram's lines dropped,
/// the others joined.
fn one_line(msg: &str) -> String {
    let diagram = |l: &str| {
        let t = l.trim_start();
        t.starts_with('|')
            || t.split_once('|').is_some_and(|(n, _)| {
                !n.trim().is_empty() && n.trim().chars().all(|c| c.is_ascii_digit())
            })
    };
    msg.lines()
        .filter(|l| !l.trim().is_empty() && !diagram(l))
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(": ")
}

/// The robot model of a scenario: the built-in SMS20, or the scenario's `model` URDF (a path
/// relative to the scenario file), which must have 20 joints for `sms-sim run`.
fn scenario_model(file: &Path) -> Result<(Model<20>, Scenario), CmdError> {
    let base = controller::models::SMS20;
    let flags = Joints::from_model(&base).revolute;
    let s = Scenario::load(file, &flags).map_err(|e| CmdError::Input(one_line(&e.to_string())))?;
    let Some(model) = s.model.clone() else {
        return Ok((base, s));
    };
    let urdf = file.parent().unwrap_or(Path::new(".")).join(&model);
    let desc = urdf_import::load_urdf(&urdf)
        .map_err(|e| CmdError::Input(format!("{}: model = \"{model}\": {e}", file.display())))?;
    let m = crate::model_loader::to_model::<20>(&desc).map_err(|e| {
        CmdError::Input(format!(
            "{}: model = \"{model}\": {e} (sms-sim run flies 20-joint models)",
            file.display()
        ))
    })?;
    let s = Scenario::load(file, &Joints::from_model(&m).revolute)
        .map_err(|e| CmdError::Input(one_line(&e.to_string())))?;
    Ok((m, s))
}

/// The open-loop test's desired accelerations and the acceleration error at the end of each
/// hold period (the plant's acceleration at the next sample's state under the held torque).
fn open_loop_series<const N: usize>(
    base: &Model<N>,
    s: &Scenario,
    r: &RunResult<N>,
) -> Result<OpenLoopSeries, String> {
    use crate::integrate::State;
    use nalgebra::SVector;
    let theta = r.q_ref - SVector::<f64, N>::from_column_slice(&s.q0);
    let horizon = s.open_loop_horizon;
    let dt = 1.0 / s.control_rate_hz;
    let mut plant = crate::plant::Plant::new(
        crate::run::build_models(base, s)?.0,
        crate::plant::IntegratorChoice::Rk4 { substeps: 1 },
    )
    .map_err(|e| format!("plant: {e}"))?;
    let n = r.samples.len();
    let mut des = vec![Vec::with_capacity(n); N];
    let mut err = vec![Vec::with_capacity(n); N];
    for (k, smp) in r.samples.iter().enumerate() {
        let d = crate::run::open_loop_qdd(&theta, horizon, smp.t);
        for i in 0..N {
            des[i].push(d[i]);
        }
        let e = if s.open_loop_recompute {
            smp.qdd - d
        } else {
            // End of this hold: the next sample's state (or the final state) under this torque,
            // against the profile at the period's end (its left limit at t = T).
            let next = match r.samples.get(k + 1) {
                Some(x) => State::new(x.q, x.qd),
                None => State::new(r.final_q, r.final_qd),
            };
            let t1 = smp.t + dt;
            let d1 = if smp.t < horizon {
                theta * (6.0 * (horizon - 2.0 * t1) / horizon.powi(3))
            } else {
                SVector::zeros()
            };
            match plant.acceleration(&next, &smp.u) {
                Ok(a) => a - d1,
                Err(_) => SVector::from_element(f64::NAN),
            }
        };
        for i in 0..N {
            err[i].push(e[i]);
        }
    }
    Ok(OpenLoopSeries {
        qdd_des: des,
        qdd_err_hold: err,
    })
}

/// `sms-sim run SCENARIO --out DIR`. Prints the final-error table; returns the exit status
/// (0: completed and healthy, 1: stopped early or some step fell back to the safe command).
pub fn run_command(file: &Path, out: &Path, progress: bool) -> Result<u8, CmdError> {
    let (model, s) = scenario_model(file)?;
    if out.exists() && !out.is_dir() {
        return Err(CmdError::Input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    let steps = (s.duration * s.control_rate_hz).round() as u64;
    let bar = if progress {
        indicatif::ProgressBar::new(steps)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} steps, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(
        file.file_stem()
            .map(|x| x.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    let result = crate::run::run::<20, 40, 80>(&model, &s, |k, _| {
        if k % 20 == 0 {
            bar.set_position(k as u64);
        }
    });
    bar.finish_and_clear();
    // Errors before the first step are configuration errors: nothing is written.
    let r = result.map_err(|e| CmdError::Input(format!("{}: {e}", file.display())))?;

    let joints = Joints::from_model(&model);
    let mut problems = Vec::new();
    let ol = if s.law == LawChoice::OpenLoopFl {
        match open_loop_series(&model, &s, &r) {
            Ok(v) => Some(v),
            Err(e) => {
                problems.push(format!("open-loop series: {e}"));
                None
            }
        }
    } else {
        None
    };
    let tr = Trajectory::from_run(&r, ol);
    let summary = summarize(&s, file, &joints, &r, &tr);
    std::fs::create_dir_all(out)
        .map_err(|e| CmdError::Failed(format!("--out {}: cannot create: {e}", out.display())))?;
    let io = |what: &str, e: std::io::Error| {
        CmdError::Failed(format!("{}: {e}", out.join(what).display()))
    };
    let tmp = out.join("trajectory.csv.partial");
    write_csv(&tmp, &joints, &r, &tr)
        .and_then(|_| std::fs::rename(&tmp, out.join("trajectory.csv")))
        .map_err(|e| io("trajectory.csv", e))?;
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| CmdError::Failed(format!("summary.json: {e}")))?;
    write_atomic(&out.join("summary.json"), json.as_bytes()).map_err(|e| io("summary.json", e))?;
    let table = run_table(&summary);
    write_atomic(
        &out.join("report.md"),
        run_markdown(&summary, &table).as_bytes(),
    )
    .map_err(|e| io("report.md", e))?;
    if let Err(e) = crate::figures::run_figures(out, &s.name, &joints, &tr) {
        problems.push(format!("figures: {e}"));
    }

    println!("{}", table.text());
    println!("{}", health_line(&summary));
    println!("wrote {}", out.display());
    if let Some(f) = &summary.failure {
        problems.push(format!("the run stopped early: {f}"));
    }
    if summary.health.safe_steps > 0 {
        problems.push(format!(
            "{} control steps output the safe command (first: {})",
            summary.health.safe_steps,
            summary.health.first_error.as_deref().unwrap_or("?")
        ));
    }
    if problems.is_empty() {
        Ok(0)
    } else {
        Err(CmdError::Failed(problems.join("; ")))
    }
}

/// `sms-sim compare DIR1 DIR2 [--out DIR]`: figures of both runs overlaid and one table.
/// `labels` name the runs (default: the directory names). Returns the output directory.
pub fn compare_command(
    a: &Path,
    b: &Path,
    out: Option<&Path>,
    labels: Option<(String, String)>,
) -> Result<std::path::PathBuf, CmdError> {
    let input = CmdError::Input;
    let sa = read_summary(a).map_err(input)?;
    let sb = read_summary(b).map_err(input)?;
    let name = |p: &Path| {
        p.file_name()
            .map(|x| x.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string())
    };
    let (la, lb) = labels.unwrap_or_else(|| (name(a), name(b)));
    let table = compare_table((&la, &sa), (&lb, &sb)).map_err(input)?;
    let ja = sa.joints();
    let ta = Trajectory::read_csv(
        &a.join("trajectory.csv"),
        &ja,
        sa.joints
            .iter()
            .map(|n| *sa.target.get(n).unwrap_or(&f64::NAN))
            .collect(),
    )
    .map_err(input)?;
    let tb = Trajectory::read_csv(
        &b.join("trajectory.csv"),
        &ja,
        sb.joints
            .iter()
            .map(|n| *sb.target.get(n).unwrap_or(&f64::NAN))
            .collect(),
    )
    .map_err(input)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => {
            a.parent()
                .unwrap_or(Path::new("."))
                .join(format!("compare_{}_vs_{}", name(a), name(b)))
        }
    };
    if out.exists() && !out.is_dir() {
        return Err(CmdError::Input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| CmdError::Failed(format!("--out {}: cannot create: {e}", out.display())))?;
    let md = format!(
        "{}\n\n{}\n{}\n",
        table.title,
        table.markdown(),
        table.notes.join("  \n")
    );
    write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| CmdError::Failed(format!("{}: {e}", out.join("report.md").display())))?;
    println!("{}", table.text());
    crate::figures::compare_figures(&out, &ja, (&la, &ta), (&lb, &tb)).map_err(CmdError::Failed)?;
    println!("wrote {}", out.display());
    Ok(out)
}
