//! `slap` command-line interface: parse, dispatch, map errors to exit codes.
//!
//! Exit codes: 0 success, 1 runtime failure, 2 invalid input (scenario file, arguments).

use clap::{Parser, Subcommand};
use slap::{app, Error};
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
}

#[derive(Subcommand)]
enum Command {
    /// Run the closed loop of a scenario; writes DIR/run.json and DIR/run.svg.
    Run {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory (default: out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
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
    },
}

fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Scenario { .. }
        | Error::InvalidInput(_)
        | Error::GoalUnreachable { .. }
        | Error::Geometry(_) => 2,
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
    let result = match cli.command {
        Command::Run { file, seed, out } => {
            app::run_command(&file, seed, out.as_deref()).map(|s| say(&s))
        }
        Command::Plan { file, seed, out } => {
            app::plan_command(&file, seed, out.as_deref()).map(|s| say(&s))
        }
        Command::Check { file } => app::check_command(&file).map(|s| say(&s)),
        Command::Demo { scenarios, out } => app::demo_command(&scenarios, &out).map(|s| say(&s)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}
