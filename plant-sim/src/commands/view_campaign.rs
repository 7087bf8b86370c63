//! `sms-sim view CAMPAIGN_DIR`: the page of a merged campaign (a directory with
//! `manifest.jsonl`, after `sms-sim mc merge`). It re-runs nothing: the statistics and charts
//! come from the merged files, and a worst run whose directory holds a `trajectory.csv` (left by
//! `sms-sim mc run DIR --only N --trajectory-every T`) is replayed in the 3D view with the run
//! page's robot; the others show the command that makes that trajectory.

use super::mc::campaign::Campaign;
use super::view::{robot, ViewArgs};
use super::CmdError;
use crate::output::campaign::manifest::run_dir_name;
use crate::output::campaign::read::CampaignFiles;
use crate::output::csv_table::CsvTable;
use crate::output::page::campaign::{campaign_sections, worst_runs};
use crate::output::page::scene::{frame_rows, still, track, SceneModel, Track};
use crate::output::page::Page;
use controller::Model;
use nalgebra::SVector;
use std::path::Path;

/// A worst run's decimated trajectory: its times and q per coordinate (named by its header).
struct Replay {
    joints: Vec<String>,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
}

/// Read `run_dir/trajectory.csv`: `t`, then the `q_NAME` columns up to the first `qd_` one.
fn read_replay(run_dir: &Path) -> Result<Replay, String> {
    let table = CsvTable::read(&run_dir.join("trajectory.csv"))?;
    let t = table.required_numbers(table.column("t")?)?;
    let mut joints = Vec::new();
    let mut q = Vec::new();
    for (c, h) in table.header.iter().enumerate() {
        if h.starts_with("qd_") {
            break;
        }
        if let Some(name) = h.strip_prefix("q_") {
            joints.push(name.to_string());
            q.push(table.required_numbers(c)?);
        }
    }
    if t.is_empty() {
        return Err(format!("{}: no rows", table.path.display()));
    }
    Ok(Replay { joints, t, q })
}

/// The target of run `index` as it flew (the scenario's, with the run's dispersions applied),
/// when the scenario the campaign was planned from is still there unchanged; otherwise the
/// page shows no ghost (the merged files do not hold the target).
fn run_target(campaign: Option<&Campaign>, index: u64) -> Option<SVector<f64, 20>> {
    let setup = campaign?.run_setup(index).ok()?;
    let q = &setup.scenario.q_ref;
    (q.len() == 20).then(|| SVector::<f64, 20>::from_column_slice(q))
}

/// Rows of the 3D view: one per 1/fps s of the trajectory's own sampling.
fn replay_rows(r: &Replay, fps: f64) -> Vec<usize> {
    let dt = if r.t.len() > 1 { r.t[1] - r.t[0] } else { 1.0 };
    let stride = if dt > 0.0 {
        ((1.0 / fps / dt).floor() as usize).max(1)
    } else {
        1
    };
    frame_rows(r.t.len(), stride)
}

/// The robot, the replays and the target of the first one, for the worst runs with a
/// trajectory; `replays[k]` is the track of worst run `k`, if any.
type Replays = (Option<(Model<20>, String)>, Vec<Track>, Option<Track>);

fn replays(
    args: &ViewArgs,
    indices: &[u64],
    replay_of: &mut [Option<usize>],
) -> Result<Replays, CmdError> {
    let (mut model, mut tracks, mut target) = (None, Vec::new(), None);
    let campaign = Campaign::open(&args.dir).ok();
    for (k, &index) in indices.iter().enumerate() {
        let run_dir = args.dir.join(run_dir_name(index));
        if !run_dir.join("trajectory.csv").exists() {
            continue;
        }
        let r = read_replay(&run_dir).map_err(CmdError::Input)?;
        if model.is_none() {
            model = Some(robot(&args.model, &r.joints)?);
        }
        let (m, _) = model.as_ref().expect("set above");
        let label = format!("run {index}");
        let rows = replay_rows(&r, args.fps);
        let tr = track(m, &label, &r.t, &rows, |row| {
            SVector::<f64, 20>::from_fn(|i, _| r.q[i][row])
        })
        .map_err(CmdError::Input)?;
        if target.is_none() {
            if let Some(q) = run_target(campaign.as_ref(), index) {
                target =
                    Some(still(m, &format!("target of run {index}"), &q).map_err(CmdError::Input)?);
            }
        }
        replay_of[k] = Some(tracks.len());
        tracks.push(tr);
    }
    Ok((model, tracks, target))
}

/// Build the page of the campaign in `args.dir` (nothing written).
pub fn campaign_page(args: &ViewArgs) -> Result<Page, CmdError> {
    if let Some(c) = &args.compare {
        return Err(CmdError::Input(format!(
            "--compare {}: a campaign's page compares its runs itself; --compare is for two runs of `sms-sim run`",
            c.display()
        )));
    }
    let files = CampaignFiles::read(&args.dir).map_err(CmdError::Input)?;
    let mut worst = worst_runs(&files.stats, &args.dir.display().to_string());
    let indices: Vec<u64> = worst.iter().map(|w| w.index).collect();
    let mut replay_of = vec![None; indices.len()];
    let (model, tracks, target) = replays(args, &indices, &mut replay_of)?;
    for (w, r) in worst.iter_mut().zip(replay_of) {
        w.replay = r;
    }
    let scene = match &model {
        Some((m, urdf)) => Some(
            SceneModel::new(m, urdf)
                .map_err(|e| CmdError::Input(format!("model '{}': {e}", m.name)))?,
        ),
        None => None,
    };
    let (sections, facts) = campaign_sections(&files, worst).map_err(CmdError::Input)?;
    let s = &files.stats;
    Ok(Page {
        title: format!("Campaign: {}", s.scenario_name),
        subtitle: format!(
            "{} runs, master seed {} · pass {} of {} ({:.2} %), lower bound {:.2} % at 95 %",
            s.runs_planned,
            s.master_seed,
            s.pass.passes,
            s.pass.runs,
            100.0 * s.pass.rate,
            100.0 * s.pass.lower_95
        ),
        kind: "campaign".into(),
        scene,
        tracks,
        target,
        sections,
        campaign: Some(facts),
    })
}
