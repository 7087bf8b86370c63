//! `sms-sim run SCENARIO --out DIR`: load the scenario and its model, run the closed loop
//! (`crate::run`), write `trajectory.csv`, `summary.json`, `report.md` and the figures, print
//! the final-error table. Exit status 0 healthy, 1 stopped early or a safe step, 2 bad input.

use super::{one_line, CmdError};
use crate::output::csv::{write_csv, OpenLoopSeries, Trajectory};
use crate::output::joints::Joints;
use crate::output::summary::{summarize, Summary};
use crate::output::tables::{health_line, run_markdown, run_table};
use crate::output::write_atomic;
use crate::run::RunResult;
use crate::scenario::{LawChoice, Scenario};
use controller::Model;
use std::path::Path;

/// The robot model of a scenario: the built-in SMS20, or the scenario's `model` URDF (a path
/// relative to the scenario file), which must have 20 joints for `sms-sim run`.
pub fn scenario_model(file: &Path) -> Result<(Model<20>, Scenario), CmdError> {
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
    check_memory(file, &s)?;
    let bar = progress_bar(file, &s, progress);
    let check = crate::run::MarginCheck::EveryStep;
    let result = crate::run::run_with::<20, 40, 80>(&model, &s, check, |k, _| {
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
    let table = write_files(out, &joints, &r, &tr, &summary)?;
    if let Err(e) = crate::output::figures::run_figures(out, &s.name, &joints, &tr) {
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

/// Most memory `sms-sim run` may hold for its samples and trajectory, bytes.
pub const RUN_MEMORY_LIMIT: u64 = 4 << 30;

/// `sms-sim run` keeps every sample for its figures and tables: refuse, before the first step,
/// a run whose samples would not fit [`RUN_MEMORY_LIMIT`] (a campaign run streams instead).
fn check_memory(file: &Path, s: &Scenario) -> Result<(), CmdError> {
    let steps = (s.duration * s.control_rate_hz).round() as u64;
    // A sample, then its trajectory columns: t, q, qd, u, qdd (and the open-loop pair), the
    // six margins.
    let per_step = std::mem::size_of::<crate::run::Sample<20>>() as u64 + 8 * (1 + 6 * 20) + 6 * 16;
    let bytes = steps.saturating_mul(per_step);
    if bytes > RUN_MEMORY_LIMIT {
        return Err(CmdError::Input(format!(
            "{}: duration = {} s at control_rate_hz = {}: {steps} steps would hold {:.1} GB in memory ({per_step} B a step), over sms-sim run's {:.1} GB: shorten the run, or fly it as a campaign (sms-sim mc streams to disk)",
            file.display(),
            s.duration,
            s.control_rate_hz,
            bytes as f64 / 1e9,
            RUN_MEMORY_LIMIT as f64 / 1e9
        )));
    }
    Ok(())
}

/// The run's progress bar (hidden with `--quiet`), named for the scenario file.
fn progress_bar(file: &Path, s: &Scenario, progress: bool) -> indicatif::ProgressBar {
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
    bar
}

/// Write `trajectory.csv`, `summary.json` and `report.md` into `out` (created), each through a
/// temporary name; returns the final-error table.
fn write_files(
    out: &Path,
    joints: &Joints,
    r: &RunResult<20>,
    tr: &Trajectory,
    summary: &Summary,
) -> Result<crate::output::tables::ErrorTable, CmdError> {
    std::fs::create_dir_all(out)
        .map_err(|e| CmdError::Failed(format!("--out {}: cannot create: {e}", out.display())))?;
    let io = |what: &str, e: std::io::Error| {
        CmdError::Failed(format!("{}: {e}", out.join(what).display()))
    };
    let tmp = out.join("trajectory.csv.partial");
    write_csv(&tmp, joints, r, tr)
        .and_then(|_| std::fs::rename(&tmp, out.join("trajectory.csv")))
        .map_err(|e| io("trajectory.csv", e))?;
    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| CmdError::Failed(format!("summary.json: {e}")))?;
    write_atomic(&out.join("summary.json"), json.as_bytes()).map_err(|e| io("summary.json", e))?;
    let table = run_table(summary);
    write_atomic(
        &out.join("report.md"),
        run_markdown(summary, &table).as_bytes(),
    )
    .map_err(|e| io("report.md", e))?;
    Ok(table)
}
