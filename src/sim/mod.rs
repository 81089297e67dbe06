//! Simulation: the true system, the closed loop, run records (SPEC §5–6).

pub mod faults;
pub mod record;
mod run;
mod step;

pub use faults::{FaultSettings, Faults};
pub use record::{FaultCounts, RunRecord, RunSummary, StepPlan, StepRecord, StopReason, TimeStats};
pub use run::{initial_particles, run, sense, true_step};
pub use step::{LoopState, StepOutcome};
