//! `slap` command-line interface: parse, dispatch, map errors to exit codes.
//!
//! Exit codes: 0 success, 1 runtime failure, 2 invalid input (scenario file, arguments).

#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use clap::{Parser, Subcommand};
use slap::eval::{PlannerChoice, Shard};
use slap::scenario::generate::Family;
use slap::Error;

mod app;
mod bench;
mod serve;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "slap",
    version,
    about = "Non-Gaussian SLAP: localization and planning under non-Gaussian uncertainty"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Treat the scenario's warnings (suspicious units, degenerate settings) as errors
    /// (exit 2), for scripted use.
    #[arg(long, global = true)]
    deny_warnings: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run the closed loop of a scenario; writes DIR/run.json, run.svg/png and
    /// uncertainty.svg/png.
    Run {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write DIR/run.html, a self-contained animation of the run.
        #[arg(long)]
        html: bool,
        /// Also write the run as an MCAP log (Foxglove schemas; docs/mcap.md) to this file.
        #[arg(long, value_name = "FILE")]
        mcap: Option<PathBuf>,
        /// Overwrite the files of an earlier run in the output directory (refused
        /// without it).
        #[arg(long)]
        force: bool,
    },
    /// Monte Carlo: N closed-loop runs with seeds derived from the scenario seed; streams
    /// DIR/runs.jsonl and writes summary.json, summary.md and mc.svg/png.
    Mc {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Number of runs (over all shards).
        #[arg(long)]
        runs: usize,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Planner: `slap` (as the scenario says), `no-info` (information cost off),
        /// `shortest-path` (visibility path, tracking controller), `gaussian` (EKF belief) or
        /// `mode-aware` (per-mode information and disambiguation, `[modes]`).
        #[arg(long, default_value = "slap")]
        planner: PlannerChoice,
        /// Output directory (default: out/<scenario name>/mc-<planner>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only slice I of M (0-based): the run indices i with i % M == I.
        #[arg(long, value_name = "I/M")]
        shard: Option<Shard>,
        /// Overwrite the files of an earlier Monte Carlo in the output directory (refused
        /// without it).
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Continue an interrupted Monte Carlo: keep the runs in DIR/runs.jsonl (same
        /// scenario file, planner, --runs and slice) and run only the missing ones.
        #[arg(long)]
        resume: bool,
    },
    /// Compare planners: `mc` for each with the same seeds, then one table and plots
    /// (DIR/compare.md, compare.json, compare.svg/png; DIR/<planner>/ as `mc` writes it).
    Compare {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Planners, comma-separated; the first is the reference of the paired comparisons.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "slap,no-info,shortest-path,gaussian"
        )]
        planners: Vec<PlannerChoice>,
        /// Runs per planner.
        #[arg(long)]
        runs: usize,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output directory (default: out/<scenario name>/compare).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite the files of an earlier comparison in the output directory (refused
        /// without it).
        #[arg(long)]
        force: bool,
    },
    /// Merge Monte Carlo shard directories (their runs.jsonl) into one summary.
    McMerge {
        /// Shard directories (each with a runs.jsonl).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite the files of an earlier merge in the output directory (refused
        /// without it).
        #[arg(long)]
        force: bool,
    },
    /// Make one plan from the initial belief; writes DIR/plan.json and DIR/plan.svg.
    Plan {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Seed of the initial particles (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite the files of an earlier plan in the output directory (refused
        /// without it).
        #[arg(long)]
        force: bool,
    },
    /// Time a fixed suite (cost+gradient, solves, plans, a closed-loop step, filter updates,
    /// MAP estimates) and print a table with provenance; see docs/performance.md.
    Bench {
        /// Print JSON: provenance and `results: [{name, median_ms, p95_ms, iterations}]`.
        #[arg(long)]
        json: bool,
        /// Two repetitions per row (and short sweeps): a smoke test, not a measurement.
        #[arg(long)]
        quick: bool,
        /// Run the scaling experiments instead; writes DIR/scaling.json and scaling.svg/png.
        #[arg(long, value_name = "DIR", conflicts_with = "instance")]
        scaling: Option<PathBuf>,
        /// Replay one candidate of the first plan of this scenario (the instance in
        /// plan.json) instead: repeated solves, and our cost at `--controls`; prints JSON.
        #[arg(long, value_name = "SCENARIO")]
        instance: Option<PathBuf>,
        /// With --instance: seed of the initial particles (default: the scenario's).
        #[arg(long, requires = "instance")]
        seed: Option<u64>,
        /// With --instance: candidate index (as in plan.json's `candidates`).
        #[arg(long, default_value_t = 0, requires = "instance")]
        candidate: usize,
        /// With --instance: a JSON file of K controls (an array, or an object with a
        /// `controls` key) to evaluate with our cost function.
        #[arg(long, requires = "instance")]
        controls: Option<PathBuf>,
        /// With --instance: number of timed solves.
        #[arg(long, default_value_t = 51, requires = "instance")]
        repeats: usize,
    },
    /// Generate N scenarios of a family for the robustness suite (docs/robustness.md):
    /// DIR/<family>-s<seed>-<index>.toml and DIR/manifest.json, the same on every machine
    /// for a family, seed and index.
    Gen {
        /// Family: convex, convex-far-landmarks, static, walls, clutter, dynamic, two-mode,
        /// lu-shapes or near-obstacles.
        family: Family,
        /// Number of scenarios (indices 0..N).
        #[arg(long)]
        count: usize,
        /// Seed of the family's draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite the files of an earlier generation in the directory (refused without
        /// it).
        #[arg(long)]
        force: bool,
    },
    /// Serve the scenario's controller over a JSON-lines protocol on stdin/stdout
    /// (docs/protocol.md): one request per line, one response per line.
    Serve {
        /// Scenario file (TOML).
        file: PathBuf,
    },
    /// Write a complete scenario file around a Gazebo world or a ROS occupancy-grid map
    /// (see docs/scenario-format.md, `[world]`).
    Import {
        #[command(subcommand)]
        source: ImportCommand,
    },
    /// Validate a scenario file only.
    Check {
        /// Scenario file (TOML).
        file: PathBuf,
    },
    /// Run every scenario shipped under scenarios/ and write results under DIR.
    Demo {
        /// Directory of scenarios.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Overwrite the files of an earlier demo in the output directory (refused
        /// without it).
        #[arg(long)]
        force: bool,
    },
}

/// `slap import gazebo|map`.
#[derive(Subcommand)]
enum ImportCommand {
    /// A Gazebo world (SDF): each model's collision footprint becomes an obstacle.
    Gazebo {
        /// World file (.world / .sdf).
        file: PathBuf,
        #[command(flatten)]
        args: ImportArgs,
    },
    /// A ROS map_server YAML file and its image: the scenario names the map in `[world]`.
    Map {
        /// Map YAML file.
        file: PathBuf,
        #[command(flatten)]
        args: ImportArgs,
        /// What unknown cells count as: `occupied` or `free`.
        #[arg(long, default_value = "occupied", value_parser = ["occupied", "free"])]
        unknown: String,
    },
}

#[derive(clap::Args)]
struct ImportArgs {
    /// Start position (m).
    #[arg(long, num_args = 2, value_names = ["X", "Y"], allow_negative_numbers = true, required = true)]
    start: Vec<f64>,
    /// Goal position (m).
    #[arg(long, num_args = 2, value_names = ["X", "Y"], allow_negative_numbers = true, required = true)]
    goal: Vec<f64>,
    /// A landmark position (m); repeat for more.
    #[arg(long, num_args = 2, value_names = ["X", "Y"], allow_negative_numbers = true, action = clap::ArgAction::Append)]
    landmark: Vec<f64>,
    /// Body radius of the point robot (m).
    #[arg(long, default_value_t = slap::scenario::DEFAULT_BODY_RADIUS)]
    body_radius: f64,
    /// Goal region radius (m): the goal tolerance (default: the scenario default, 0.15 m).
    #[arg(long)]
    goal_radius: Option<f64>,
    /// Scenario name (default: the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// Scenario file to write.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
}

fn import_options(
    source: slap::scenario::ImportSource,
    a: &ImportArgs,
    unknown: &str,
) -> slap::scenario::ImportOptions {
    slap::scenario::ImportOptions {
        source,
        start: [a.start[0], a.start[1]],
        goal: [a.goal[0], a.goal[1]],
        landmarks: a.landmark.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
        body_radius: a.body_radius,
        goal_radius: a.goal_radius,
        unknown: if unknown == "free" {
            slap::import::UnknownCells::Free
        } else {
            slap::import::UnknownCells::Occupied
        },
        name: a.name.clone(),
    }
}

fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Scenario { .. }
        | Error::InvalidInput(_)
        | Error::GoalUnreachable { .. }
        | Error::Geometry(_)
        | Error::Import(slap::import::ImportError::Invalid { .. })
        | Error::OutputExists { .. }
        | Error::OutputPath { .. } => 2,
        _ => 1,
    }
}

/// Prints to stdout; a closed pipe (`slap run … | head`) is not an error worth a panic.
fn say(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}");
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let deny = cli.deny_warnings;
    let result = match cli.command {
        Command::Run {
            file,
            seed,
            out,
            html,
            mcap,
            force,
        } => app::run_command(
            &file,
            seed,
            out.as_deref(),
            html,
            mcap.as_deref(),
            force,
            deny,
        )
        .map(|s| say(&s)),
        Command::Mc {
            file,
            runs,
            jobs,
            planner,
            out,
            shard,
            force,
            resume,
        } => {
            let args = app::McArgs {
                runs,
                jobs,
                planner,
                out,
                shard,
                progress: true,
                force,
                resume,
                deny_warnings: deny,
            };
            app::mc_command(&file, &args).map(|s| say(&s))
        }
        Command::Compare {
            file,
            planners,
            runs,
            jobs,
            out,
            force,
        } => {
            let args = app::CompareArgs {
                planners,
                runs,
                jobs,
                out,
                progress: true,
                force,
                deny_warnings: deny,
            };
            app::compare_command(&file, &args).map(|s| say(&s))
        }
        Command::McMerge { dirs, out, force } => {
            app::mc_merge_command(&dirs, &out, force).map(|s| say(&s))
        }
        Command::Plan {
            file,
            seed,
            out,
            force,
        } => app::plan_command(&file, seed, out.as_deref(), force, deny).map(|s| say(&s)),
        Command::Bench {
            json,
            quick,
            scaling,
            instance,
            seed,
            candidate,
            controls,
            repeats,
        } => {
            let mode = match (scaling, instance) {
                (Some(dir), _) => bench::BenchMode::Scaling(dir),
                (None, Some(file)) => bench::BenchMode::Instance {
                    file,
                    seed,
                    candidate,
                    controls,
                    repeats,
                },
                (None, None) => bench::BenchMode::Suite,
            };
            bench::bench_command(&mode, json, quick).map(|s| say(&s))
        }
        Command::Gen {
            family,
            count,
            seed,
            out,
            force,
        } => app::gen_command(family, count, seed, &out, force).map(|s| say(&s)),
        Command::Serve { file } => serve::serve_command(&file),
        Command::Import { source } => {
            let (opts, args) = match &source {
                ImportCommand::Gazebo { file, args } => (
                    import_options(
                        slap::scenario::ImportSource::Gazebo(file.clone()),
                        args,
                        "occupied",
                    ),
                    args,
                ),
                ImportCommand::Map {
                    file,
                    args,
                    unknown,
                } => (
                    import_options(
                        slap::scenario::ImportSource::Map(file.clone()),
                        args,
                        unknown,
                    ),
                    args,
                ),
            };
            app::import_command(&opts, &args.out, args.force).map(|s| say(&s))
        }
        Command::Check { file } => app::check_command(&file, deny).map(|s| say(&s)),
        Command::Demo {
            scenarios,
            out,
            force,
        } => app::demo_command(&scenarios, &out, force, deny).map(|s| say(&s)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}
