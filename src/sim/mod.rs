//! Simulation: the true system, the closed loop, run records (SPEC §5–6).

pub mod baseline;
pub mod record;
mod run;

pub use baseline::{BeliefKind, ControllerKind, LoopVariant};
pub use record::{RunRecord, RunSummary, StepPlan, StepRecord, StopReason, TimeStats};
pub use run::{initial_particles, run, run_variant, sense, true_step};
