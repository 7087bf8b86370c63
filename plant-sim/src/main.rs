//! `sms-sim`: the project's host command line.

use clap::{Parser, Subcommand};
use plant_sim::commands::dynamics as dynamics_cmd;
use plant_sim::model_loader::{to_joint_model, DEFAULT_URDF, MAX_HOST_DOF};
use plant_sim::with_dof;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "sms-sim",
    version,
    about = "Finite-time SDRE space manipulator: dynamics, solvers, simulation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Read JSON Lines states {"q": [...], "qd": [...]} (optionally "tau": [...]) on stdin;
    /// write M, c, C and the Christoffel C of each (and "qdd" from the articulated-body
    /// algorithm when "tau" is given) as one JSON line on stdout. Every line names the
    /// coordinate order, "joints" (depth-first from the root link, siblings in document order).
    Dynamics {
        /// URDF of the robot (default: the built-in models/sms20.urdf), up to 64 joints.
        #[arg(long)]
        model: Option<PathBuf>,
        /// Keep only this link on a fixed joint as a tool frame (repeatable; default: all).
        /// The inertia of every link on a fixed joint is merged into its carrier either way.
        #[arg(long = "tool", value_name = "LINK")]
        tools: Vec<String>,
        /// Accept an inertia no rigid body has (not positive semi-definite, or breaking the
        /// triangle inequality), as Pinocchio does, with a warning on stderr. Default: reject.
        #[arg(long)]
        allow_non_physical_inertia: bool,
        /// Gravity vector in N for "qdd", m/s^2, e.g. 0,0,-9.81 for ground tests (default:
        /// 0,0,0, orbit).
        #[arg(
            long,
            value_delimiter = ',',
            value_name = "GX,GY,GZ",
            allow_negative_numbers = true
        )]
        gravity: Option<Vec<f64>>,
    },
    /// Read one CARE problem {"A", "B", "Q", "R"} (row-major, n <= 64, m <= n) on stdin; write
    /// the stabilising and anti-stabilising solutions and their relative residuals.
    Care,
    /// Run a scenario: progress bar, DIR/trajectory.csv, DIR/summary.json, DIR/report.md and
    /// PNG figures; prints the final-error table beside the paper's. Exit status 0 when the run
    /// completed healthy, 1 when it stopped early or a step failed, 2 on bad input.
    Run {
        /// Scenario file (TOML), e.g. scenarios/paper_regulation.toml.
        scenario: PathBuf,
        /// Output directory (created; files in it are replaced).
        #[arg(long)]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// How fast must the SDRE be re-solved? Run SCENARIO with the per-tick law, then with the
    /// two-rate law for each gain period P (latency L = P, and L = 0 for the --zero-latency
    /// periods); write DIR/gain_period.md, DIR/gain_period.png, DIR/gain_sweep.json and each
    /// run's DIR/<run>/summary.json.
    GainSweep {
        scenario: PathBuf,
        /// Gain periods, control ticks, comma separated (latency = period).
        #[arg(long, default_value = "1,2,5,10,20,50")]
        periods: String,
        /// Gain periods also run with zero latency, comma separated.
        #[arg(long, default_value = "")]
        zero_latency: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Dispersion campaigns: plan a manifest of runs, run shards of it, merge the results.
    #[command(subcommand)]
    Mc(McCommand),
    /// Overlay two finished runs (their DIR/trajectory.csv) in one figure per quantity and print
    /// both final errors side by side.
    Compare {
        dir1: PathBuf,
        dir2: PathBuf,
        /// Output directory (default: compare_<DIR1>_vs_<DIR2> beside DIR1).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Names of the two runs in the table and legends, "A,B" (default: the directory names).
        #[arg(long)]
        labels: Option<String>,
    },
    /// Write one self-contained HTML page of a finished run (DIR/index.html; opens offline from
    /// the file): the robot in 3D animated from DIR/trajectory.csv at the poses of the
    /// controller's forward kinematics, the target as a ghost, the tools' trails, the final
    /// errors beside the paper's table, the modes, gain and margins over time. With --compare,
    /// a second run overlaid (translucent robot, dashed series).
    View {
        dir: PathBuf,
        /// A second run to overlay (e.g. the LQR run beside the SDRE one).
        #[arg(long)]
        compare: Option<PathBuf>,
        /// Names of the two runs, "A,B" (default: the directory names).
        #[arg(long)]
        labels: Option<String>,
        /// Output file (default: DIR/index.html).
        #[arg(long)]
        out: Option<PathBuf>,
        /// URDF of the robot the run flew (default: the built-in models/sms20.urdf).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Frames per second of simulated time in the 3D view (the trajectory is decimated to
        /// this; every frame is an exact row of the run).
        #[arg(long, default_value_t = plant_sim::commands::view::DEFAULT_FPS)]
        fps: f64,
    },
}

/// "A,B" as two names; "A" names the first run only (the second keeps its directory name).
fn split_labels(l: &str) -> (String, String) {
    match l.split_once(',') {
        Some((a, b)) => (a.trim().to_string(), b.trim().to_string()),
        None => (l.trim().to_string(), String::new()),
    }
}

#[derive(Subcommand)]
enum McCommand {
    /// Draw every run's dispersions from SCENARIO's [dispersions]; write DIR/manifest.jsonl.
    Plan {
        scenario: PathBuf,
        #[arg(long)]
        runs: u64,
        /// Master seed (decimal or 0x hex).
        #[arg(long, default_value = "1")]
        seed: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run shard I of K of the campaign in DIR (the runs i with i mod K = I), J at a time;
    /// finished runs are skipped, unfinished ones redone. Exit status 0 when every run of the
    /// shard is finished.
    Run {
        dir: PathBuf,
        #[arg(long, default_value = "0/1")]
        shard: String,
        /// Threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Re-run these runs (comma separated), even when finished.
        #[arg(long)]
        only: Option<String>,
        /// Write a trajectory.csv row every this many control ticks.
        #[arg(long)]
        trajectory_every: Option<u64>,
        /// One line per finished run on stderr.
        #[arg(long)]
        verbose: bool,
    },
    /// List the missing runs (or with --shards K, the shards that have some).
    Status {
        dir: PathBuf,
        #[arg(long)]
        shards: Option<u64>,
    },
    /// Merge the finished runs: DIR/runs.csv, stats.json, envelopes.csv, figures/. Exit status
    /// 1 while runs are missing (listed).
    Merge {
        dir: PathBuf,
        /// No PNG figures.
        #[arg(long)]
        no_figures: bool,
    },
}

fn mc(cmd: &McCommand) -> Result<u8, plant_sim::commands::CmdError> {
    use plant_sim::commands::mc::{
        self,
        run::{parse_only, RunRequest, Shard},
    };
    use plant_sim::commands::CmdError;
    match cmd {
        McCommand::Plan {
            scenario,
            runs,
            seed,
            out,
        } => {
            let seed = plant_sim::output::campaign::manifest::parse_seed(seed)
                .map_err(|e| CmdError::Input(format!("--seed: {e}")))?;
            mc::plan::plan_command(scenario, *runs, seed, out)
        }
        McCommand::Run {
            dir,
            shard,
            jobs,
            only,
            trajectory_every,
            verbose,
        } => {
            let req = RunRequest {
                shard: Shard::parse(shard).map_err(CmdError::Input)?,
                jobs: jobs
                    .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                only: only
                    .as_deref()
                    .map(parse_only)
                    .transpose()
                    .map_err(CmdError::Input)?,
                trajectory_every: *trajectory_every,
                verbose: *verbose,
            };
            mc::run::run_command(dir, &req)
        }
        McCommand::Status { dir, shards } => mc::status_command(dir, *shards),
        McCommand::Merge { dir, no_figures } => mc::merge::merge_command(dir, !no_figures),
    }
}

fn load(
    model: &Option<PathBuf>,
    options: &urdf_import::ImportOptions,
) -> Result<urdf_import::Description, String> {
    let desc = match model {
        Some(path) => urdf_import::load_urdf_with(path, options)?,
        None => urdf_import::parse_urdf_with(DEFAULT_URDF, options)
            .map_err(|e| format!("built-in model: {e}"))?,
    };
    for w in &desc.warnings {
        eprintln!("sms-sim: warning: {w}");
    }
    Ok(desc)
}

fn dynamics<const N: usize>(
    desc: &urdf_import::Description,
    gravity: &nalgebra::Vector3<f64>,
) -> Result<usize, String> {
    let model = to_joint_model::<N>(desc)?;
    let stdin = std::io::stdin().lock();
    let stdout = std::io::stdout().lock();
    dynamics_cmd::run_with_gravity(&model, gravity, stdin, stdout)
        .map_err(|e| format!("i/o error: {e}"))
}

fn dynamics_command(
    model: &Option<PathBuf>,
    tools: &[String],
    allow_non_physical_inertia: bool,
    gravity: &Option<Vec<f64>>,
) -> Result<usize, String> {
    let options = urdf_import::ImportOptions {
        tools: if tools.is_empty() {
            urdf_import::ToolSelection::All
        } else {
            urdf_import::ToolSelection::Named(tools.to_vec())
        },
        max_tools: None,
        inertia: if allow_non_physical_inertia {
            urdf_import::InertiaCheck::Warn
        } else {
            urdf_import::InertiaCheck::Reject
        },
    };
    let g = match gravity.as_deref() {
        None => nalgebra::Vector3::zeros(),
        Some([x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => {
            nalgebra::Vector3::new(*x, *y, *z)
        }
        Some(v) => return Err(format!("--gravity {v:?}: expected 3 finite numbers")),
    };
    let desc = load(model, &options)?;
    let n = desc.joints.len();
    with_dof!(
        n,
        dynamics(&desc, &g),
        Err(format!(
            "model '{}' has {n} joints; sms-sim supports 0 to {MAX_HOST_DOF}",
            desc.name
        ))
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match &cli.command {
        Command::Dynamics {
            model,
            tools,
            allow_non_physical_inertia,
            gravity,
        } => exit_status(dynamics_command(
            model,
            tools,
            *allow_non_physical_inertia,
            gravity,
        )),
        Command::Care => care(),
        Command::Run {
            scenario,
            out,
            quiet,
        } => command_status(plant_sim::commands::run::run_command(scenario, out, !quiet)),
        Command::GainSweep {
            scenario,
            periods,
            zero_latency,
            out,
        } => {
            use plant_sim::commands::gain_sweep::{gain_sweep_command, parse_periods};
            command_status(
                parse_periods("--periods", periods)
                    .and_then(|p| Ok((p, parse_periods("--zero-latency", zero_latency)?)))
                    .and_then(|(p, z)| gain_sweep_command(scenario, &p, &z, out)),
            )
        }
        Command::Mc(cmd) => command_status(mc(cmd)),
        Command::Compare {
            dir1,
            dir2,
            out,
            labels,
        } => {
            let labels = labels.as_deref().map(|l| match l.split_once(',') {
                Some((a, b)) => (a.trim().to_string(), b.trim().to_string()),
                None => (l.to_string(), dir2.display().to_string()),
            });
            command_status(
                plant_sim::commands::compare::compare_command(dir1, dir2, out.as_deref(), labels)
                    .map(|_| 0),
            )
        }
        Command::View {
            dir,
            compare,
            labels,
            out,
            model,
            fps,
        } => {
            use plant_sim::commands::view::{view_command, ViewArgs};
            let args = ViewArgs {
                dir: dir.clone(),
                compare: compare.clone(),
                labels: labels.as_deref().map(split_labels),
                out: out.clone(),
                model: model.clone(),
                fps: *fps,
            };
            command_status(view_command(&args).map(|(path, bytes)| {
                println!("wrote {} ({:.2} MB)", path.display(), bytes as f64 / 1e6);
                0
            }))
        }
    }
}

/// The status of `run` / `compare`: 2 for bad input (nothing written), 1 for a failure after the
/// run started (what was computed is written).
fn command_status(result: Result<u8, plant_sim::commands::CmdError>) -> ExitCode {
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("sms-sim: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}

/// 0 when every line was answered, 1 when some lines got an error line, 2 when nothing could run.
fn exit_status(result: Result<usize, String>) -> ExitCode {
    match result {
        Ok(0) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => {
            eprintln!("sms-sim: {e}");
            ExitCode::from(2)
        }
    }
}

fn care() -> ExitCode {
    let mut input = String::new();
    if let Err(e) = std::io::Read::read_to_string(&mut std::io::stdin(), &mut input) {
        println!(
            "{}",
            serde_json::json!({"error": format!("cannot read stdin: {e}")})
        );
        return ExitCode::from(2);
    }
    match plant_sim::commands::care::solve(&input) {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            println!("{}", serde_json::json!({ "error": e }));
            ExitCode::from(1)
        }
    }
}
