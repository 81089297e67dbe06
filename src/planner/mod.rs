//! The planner.

pub mod homotopy;
