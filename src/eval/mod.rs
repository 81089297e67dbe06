//! Evaluation: Monte Carlo over closed-loop runs with deterministic per-run seeds, sharding
//! and merging, and the statistics of the results (`docs/evaluation.md`).
//!
//! ```no_run
//! use slap::eval::{monte_carlo, Experiment, McOptions, PlannerChoice};
//! let path = std::path::Path::new("scenarios/convex.toml");
//! let sc = slap::scenario::load(path)?;
//! let experiment = Experiment {
//!     scenario: sc.name.clone(),
//!     scenario_hash: slap::eval::scenario_hash(&std::fs::read(path).unwrap_or_default()),
//!     scenario_seed: sc.seed,
//!     planner: PlannerChoice::Slap,
//!     runs_requested: 20,
//! };
//! let opts = McOptions { jobs: Some(2), shard: None, progress: true };
//! let mc = monte_carlo(&sc, &experiment, &opts, "out/mc".as_ref())?;
//! println!("success rate {:?}", mc.summary.success_rate.wilson95);
//! # Ok::<(), slap::Error>(())
//! ```

mod compare;
mod montecarlo;
mod provenance;
mod seed;
pub mod stats;

pub use compare::{compare, mcnemar_exact, CompareOptions, Comparison, Paired, PlannerRow};
pub use montecarlo::{
    merge_runs, monte_carlo, monte_carlo_resuming, read_resumable, read_runs, scenario_hash,
    summarize, Experiment, McOptions, McProvenance, McResult, McSettings, McSummary, McTiming,
    PlannerChoice, Resumed, RunLine, RunOutcome, Shard, StopCounts, StopKind, RUNS_FILE,
};
pub use provenance::Provenance;
pub use seed::run_seed;
