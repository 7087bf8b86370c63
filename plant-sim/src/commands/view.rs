//! `sms-sim view RUN_DIR [--compare DIR2]`: one self-contained `index.html` of a finished run
//! (its `summary.json` and `trajectory.csv`, read by column name): the robot in 3D at the poses
//! of the controller's forward kinematics, the target as a ghost, the tools' trails, and the
//! run's tables and charts; a second run overlaid as a translucent robot and dashed series.
//! `sms-sim view CAMPAIGN_DIR` writes a merged campaign's page ([`super::view_campaign`]).

use super::CmdError;
use crate::output::csv::Trajectory;
use crate::output::page::run::{run_sections, RunData, StepColumns};
use crate::output::page::scene::{frame_rows, still, track, SceneModel, Track};
use crate::output::page::Page;
use crate::output::summary::{read_summary, Summary};
use controller::Model;
use nalgebra::SVector;
use std::path::{Path, PathBuf};

/// What `sms-sim view` was asked for.
#[derive(Clone, Debug)]
pub struct ViewArgs {
    pub dir: PathBuf,
    pub compare: Option<PathBuf>,
    /// Names of the runs (an empty one: the directory's name).
    pub labels: Option<(String, String)>,
    /// Output file (default: DIR/index.html).
    pub out: Option<PathBuf>,
    /// URDF of the robot (default: the built-in models/sms20.urdf).
    pub model: Option<PathBuf>,
    /// Displayed frames per second of simulated time (the 3D view; the charts have their own).
    pub fps: f64,
}

/// Default displayed frame rate: every 20th row of a 1 kHz run.
pub const DEFAULT_FPS: f64 = 50.0;

/// A run read back from its directory.
struct LoadedRun {
    label: String,
    summary: Summary,
    trajectory: Trajectory,
    steps: StepColumns,
}

fn dir_name(p: &Path) -> String {
    p.file_name()
        .map(|x| x.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// Refuse a directory that is not an `sms-sim run` output, naming what it is.
fn check_run_dir(dir: &Path) -> Result<(), CmdError> {
    if dir.join("hil-report.json").exists() {
        return Err(CmdError::Input(format!(
            "{}: a HIL rehearsal (hil-report.json): its page is written by `sms-hil --view-only --out {}`",
            dir.display(),
            dir.display()
        )));
    }
    if !dir.join("summary.json").exists() {
        return Err(CmdError::Input(format!(
            "{}: no summary.json: not the output directory of `sms-sim run`",
            dir.display()
        )));
    }
    Ok(())
}

fn load_run(dir: &Path, label: String) -> Result<LoadedRun, CmdError> {
    check_run_dir(dir)?;
    let summary = read_summary(dir).map_err(CmdError::Input)?;
    let joints = summary.joints();
    let q_ref = summary
        .joints
        .iter()
        .map(|n| *summary.target.get(n).unwrap_or(&f64::NAN))
        .collect();
    let csv = dir.join("trajectory.csv");
    let trajectory = Trajectory::read_csv(&csv, &joints, q_ref).map_err(CmdError::Input)?;
    if trajectory.is_empty() {
        return Err(CmdError::Input(format!("{}: no rows", csv.display())));
    }
    let steps = StepColumns::read(&csv).map_err(CmdError::Input)?;
    Ok(LoadedRun {
        label,
        summary,
        trajectory,
        steps,
    })
}

/// The robot the runs flew: the built-in one, or `--model`; its coordinates must be the run's.
pub(super) fn robot(
    model: &Option<PathBuf>,
    joints: &[String],
) -> Result<(Model<20>, String), CmdError> {
    let (m, text) = match model {
        None => (
            controller::models::SMS20,
            crate::model_loader::DEFAULT_URDF.to_string(),
        ),
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                CmdError::Input(format!("--model {}: cannot read: {e}", path.display()))
            })?;
            let desc = urdf_import::parse_urdf(&text)
                .map_err(|e| CmdError::Input(format!("--model {}: {e}", path.display())))?;
            let m = crate::model_loader::to_model::<20>(&desc)
                .map_err(|e| CmdError::Input(format!("--model {}: {e}", path.display())))?;
            (m, text)
        }
    };
    let names: Vec<&str> = m.joints.iter().map(|j| j.name).collect();
    if !names.iter().copied().eq(joints.iter().map(String::as_str)) {
        return Err(CmdError::Input(format!(
            "the run's coordinates ({}) are not those of model '{}' ({}): pass the run's URDF with --model",
            joints.join(", "),
            m.name,
            names.join(", ")
        )));
    }
    Ok((m, text))
}

/// Rows of the 3D view: one per 1/fps s of the run's control rate (every row when slower).
fn view_stride(summary: &Summary, fps: f64) -> usize {
    ((summary.control_rate_hz / fps).floor() as usize).max(1)
}

fn run_track(model: &Model<20>, r: &LoadedRun, fps: f64) -> Result<Track, CmdError> {
    let tr = &r.trajectory;
    let rows = frame_rows(tr.len(), view_stride(&r.summary, fps));
    track(model, &r.label, &tr.t, &rows, |k| {
        SVector::<f64, 20>::from_fn(|i, _| tr.q[i][k])
    })
    .map_err(CmdError::Input)
}

/// Build the page of `args` (nothing written): a run's, two runs', or a campaign's (a directory
/// with `manifest.jsonl`: [`super::view_campaign`]).
pub fn view_page(args: &ViewArgs) -> Result<Page, CmdError> {
    if crate::output::campaign::read::is_campaign(&args.dir) {
        return super::view_campaign::campaign_page(args);
    }
    if !(args.fps > 0.0 && args.fps.is_finite()) {
        return Err(CmdError::Input(format!(
            "--fps {}: must be a positive number",
            args.fps
        )));
    }
    let (la, lb) = args.labels.clone().unwrap_or_default();
    let la = if la.is_empty() {
        dir_name(&args.dir)
    } else {
        la
    };
    let lb = match (&args.compare, lb.is_empty()) {
        (Some(c), true) => dir_name(c),
        _ => lb,
    };
    let mut runs = vec![load_run(&args.dir, la)?];
    if let Some(c) = &args.compare {
        runs.push(load_run(c, lb)?);
    }
    let (model, urdf) = robot(&args.model, &runs[0].summary.joints)?;
    if runs.len() == 2 && runs[1].summary.joints != runs[0].summary.joints {
        return Err(CmdError::Input(format!(
            "{} and {}: the runs have different coordinates",
            args.dir.display(),
            args.compare.as_deref().unwrap_or(Path::new("")).display()
        )));
    }
    let scene = SceneModel::new(&model, &urdf)
        .map_err(|e| CmdError::Input(format!("model '{}': {e}", model.name)))?;
    let tracks = runs
        .iter()
        .map(|r| run_track(&model, r, args.fps))
        .collect::<Result<Vec<_>, _>>()?;
    let q_ref = SVector::<f64, 20>::from_iterator(runs[0].trajectory.q_ref.iter().copied());
    let target = still(&model, "target", &q_ref).map_err(CmdError::Input)?;
    let data: Vec<RunData> = runs
        .iter()
        .map(|r| RunData {
            label: &r.label,
            summary: &r.summary,
            trajectory: &r.trajectory,
            steps: &r.steps,
        })
        .collect();
    let sections = run_sections(&data).map_err(CmdError::Input)?;
    let s = &runs[0].summary;
    let (title, subtitle, kind) = match runs.get(1) {
        None => (
            s.scenario.clone(),
            format!(
                "{} · law {} · {} Hz · {:.3} s",
                s.scenario_file, s.law, s.control_rate_hz, s.t_end
            ),
            "run",
        ),
        Some(b) => (
            format!("{} vs {}", runs[0].label, b.label),
            format!(
                "{}: {} · {}: {}",
                runs[0].label, s.scenario, b.label, b.summary.scenario
            ),
            "compare",
        ),
    };
    Ok(Page {
        title,
        subtitle,
        kind: kind.to_string(),
        scene: Some(scene),
        tracks,
        target: Some(target),
        sections,
        campaign: None,
    })
}

/// `sms-sim view`: write the page; returns its path and size in bytes.
pub fn view_command(args: &ViewArgs) -> Result<(PathBuf, usize), CmdError> {
    let page = view_page(args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dir.join("index.html"));
    let bytes = page.write(&out).map_err(CmdError::Failed)?;
    Ok((out, bytes))
}
