//! The `quadnav` command line: a thin layer that parses arguments and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use quadnav::cli;
use quadnav_control::ControllerKind;

/// Plan and fly a quadrotor through indoor spaces with static and moving obstacles.
#[derive(Parser)]
#[command(name = "quadnav", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scenario and print a short summary of the resolved world.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Print the resolved world as JSON (every obstacle's name, shape, size, pose and motion
    /// law; the mission, reference and vehicle), on stdout or into a file.
    World {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Accepted for compatibility: JSON is the only format, written with or without it.
        #[arg(long)]
        json: bool,
        /// Write to this file instead of stdout (an existing file needs --force).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing --out file.
        #[arg(long)]
        force: bool,
    },
    /// Plan N times per planner and report success, time, length and clearance (no flight).
    Plan {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Planner(s), comma separated: rrt, rrt_connect, rrt_star, prm, astar, or `all`
        /// (default: the scenario's).
        #[arg(long)]
        planner: Option<String>,
        /// Plans per planner, with seeds derived from the scenario seed.
        #[arg(long, default_value_t = 1)]
        runs: u64,
        /// Output folder (default runs/<scenario>-plan).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing output folder.
        #[arg(long)]
        force: bool,
        /// Override a scenario key, e.g. `planner.rrt_connect.step=1.0` (repeatable).
        #[arg(long = "set")]
        set: Vec<String>,
    },
    /// Plan once and fly the closed loop; write the run folder and print a summary.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Controller: mpc, pid (DSLPIDControl, target position only) or pid-vel (with target velocity).
        #[arg(long, default_value = "mpc")]
        controller: ControllerKind,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Run folder (default runs/<scenario>-<controller>; a new `-N` suffix if it exists).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing run folder.
        #[arg(long)]
        force: bool,
        /// Override a scenario key, e.g. `controller.mpc.horizon=30` (repeatable).
        #[arg(long = "set")]
        set: Vec<String>,
        /// Also write a rerun recording of the run to this .rrd file (build with `--features rerun`).
        #[arg(long)]
        rrd: Option<PathBuf>,
    },
    /// Fly several controllers on one scenario: the paper's Table I and the XY plot (Fig. 7).
    Compare {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Controllers, comma separated.
        #[arg(long, default_value = "mpc,pid,pid-vel", value_delimiter = ',')]
        controllers: Vec<ControllerKind>,
        /// Output folder (default runs/<scenario>-compare).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing output folder.
        #[arg(long)]
        force: bool,
    },
    /// Run many episodes in parallel over seeds (planner randomness and moving obstacles' phases)
    /// and parameter values.
    Sweep {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Episodes per parameter combination.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
        /// Vary a scenario key, e.g. `planner.rrt.step=0.2,0.4,0.8` (repeatable; combinations are crossed).
        #[arg(long = "vary")]
        vary: Vec<String>,
        /// Controller.
        #[arg(long, default_value = "mpc")]
        controller: ControllerKind,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Run only shard I of K (`I/K`, 0-based): a contiguous block of the sweep's episodes,
        /// written with a manifest for `quadnav sweep-merge`. Episode ids, seeds and parameters
        /// do not depend on K.
        #[arg(long)]
        shard: Option<String>,
        /// Output folder (default runs/<scenario>-sweep).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing output folder.
        #[arg(long)]
        force: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Fly the worst episode again and write its rerun recording to this .rrd file (build
        /// with `--features rerun`).
        #[arg(long)]
        rrd: Option<PathBuf>,
    },
    /// Merge the shard folders of one sweep (`quadnav sweep … --shard I/K`) into the folder a
    /// single `quadnav sweep` writes; refuses shards of other definitions or binaries, and
    /// missing or repeated episodes.
    SweepMerge {
        /// The shard folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite an existing output folder.
        #[arg(long)]
        force: bool,
    },
    /// Serve the planner and controller to another simulator over JSON Lines (stdin/stdout).
    Serve {
        /// Scenario file (TOML): world, reference, controller settings.
        scenario: PathBuf,
        /// Controller: mpc, pid or pid-vel.
        #[arg(long, default_value = "mpc")]
        controller: ControllerKind,
        /// Controller updates per request, spread over the interval since the previous request
        /// (default 1: the attitude loop runs at the request rate; send requests at 240 Hz).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=quadnav_core::limits::MAX_ATTITUDE_SUBSTEPS as u64))]
        attitude_substeps: u64,
        /// Seed of the plan, the people and the perception (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
    },
}

fn default_out(scenario: &Path, suffix: &str) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("runs").join(format!("{stem}-{suffix}"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::error_text(&e));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check { scenario } => {
            let scn = cli::load(&scenario)?;
            quadnav::say!("{}", cli::check_summary(&scn));
            Ok(())
        }
        Command::World {
            scenario,
            json: _,
            out,
            force,
        } => {
            let scn = cli::load(&scenario)?;
            let text =
                serde_json::to_string_pretty(&quadnav::report::world_json(&scn, &scn.world))?;
            match out {
                Some(p) => cli::write_new_file(&p, &(text + "\n"), force)?,
                None => quadnav::sayln!("{text}"),
            }
            Ok(())
        }
        Command::Plan {
            scenario,
            planner,
            runs,
            out,
            force,
            set,
        } => {
            let scn = cli::load_with(&scenario, &set)?;
            let out = out.unwrap_or_else(|| default_out(&scenario, "plan"));
            cli::plan_command(&scn, planner.as_deref(), runs, &out, force)
        }
        Command::Run {
            scenario,
            controller,
            seed,
            out,
            force,
            set,
            rrd,
        } => {
            cli::check_rrd_supported(rrd.as_deref())?;
            let scn = cli::load_with(&scenario, &set)?;
            let out = out.unwrap_or_else(|| default_out(&scenario, controller.as_str()));
            cli::run_command(
                &scn,
                controller,
                seed.unwrap_or(scn.file.seed),
                &out,
                force,
                rrd.as_deref(),
            )
        }
        Command::Compare {
            scenario,
            controllers,
            out,
            force,
        } => {
            let scn = cli::load(&scenario)?;
            let out = out.unwrap_or_else(|| default_out(&scenario, "compare"));
            cli::compare_command(&scn, &controllers, &out, force)
        }
        Command::Sweep {
            scenario,
            seeds,
            vary,
            controller,
            threads,
            shard,
            out,
            force,
            quiet,
            rrd,
        } => {
            let out = out.unwrap_or_else(|| default_out(&scenario, "sweep"));
            cli::sweep_command(
                &scenario,
                seeds,
                &vary,
                controller,
                threads,
                shard.as_deref(),
                &out,
                force,
                quiet,
                rrd.as_deref(),
            )
        }
        Command::SweepMerge { shards, out, force } => {
            cli::merge_command(&shards, &out, force, false).map(|_| ())
        }
        Command::Serve {
            scenario,
            controller,
            attitude_substeps,
            seed,
        } => {
            let scn = cli::load(&scenario)?;
            let mut server = quadnav::serve::Server::new(
                &scn,
                controller,
                attitude_substeps as usize,
                seed.unwrap_or(scn.file.seed),
                &mut std::io::stderr(),
            )?;
            quadnav::serve::serve(
                &mut server,
                std::io::stdin().lock(),
                std::io::stdout().lock(),
                &mut std::io::stderr(),
            )
            .context("serving")
        }
    }
}
