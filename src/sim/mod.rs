//! Simulation: the true system, the closed loop, run records (SPEC §5–6).

pub mod baseline;
pub mod faults;
pub mod record;
mod run;
mod step;

pub use baseline::{BeliefKind, ControllerKind, LoopVariant};
pub use faults::{FaultSettings, Faults};
pub use record::{
    FaultCounts, RunRecord, RunSummary, StepPlan, StepRecord, StopReason, TimeStats,
    DISAMBIGUATED_WEIGHT,
};
pub use run::{initial_particles, run, run_variant, sense, true_start, true_step};
pub use step::{LoopState, StepOutcome};
