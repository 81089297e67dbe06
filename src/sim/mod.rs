//! Simulation: the simulated world ([`Environment`]: true state, sensor simulation, faults,
//! collisions), the one closed loop between it and an agent ([`simulate`], [`Simulation`]),
//! and the run records (SPEC §5–6). The agent is a [`crate::controller::Agent`]; this
//! module is the only one that sees both the truth and the belief.

mod environment;
pub mod faults;
pub mod record;
mod simulate;

pub use environment::{sense, true_start, true_step, Environment, Motion};
pub use faults::{FaultSettings, Faults};
pub use record::{
    BudgetCounts, FaultCounts, RunRecord, RunSummary, StepPlan, StepRecord, StopReason, TimeStats,
    DISAMBIGUATED_WEIGHT,
};
pub use simulate::{
    record, run, run_observed, run_variant, simulate, world_record, Observer, Recorder, Simulation,
};
